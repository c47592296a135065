"""Steps 1 and 2 of the ingest flow (:mod:`ingest.pipeline`): validate an upload and parse it into
what the writer needs, :class:`Prepared`. This is what a parser process runs, so it imports only
the input formats, the parser and the per-occurrence paths, not the store, the RDF or the task
learning, which a new parser process would otherwise import before its first parse.

Examples
--------
>>> from ingest.formats import parse_document
>>> doc = parse_document({"format": "segments/1", "demo_id": "d1", "task": "t",
...                       "agents": {"a": {"role": "main"}},
...                       "segments": [{"agent": "a", "hand": "a.right", "motion": "move",
...                                     "object": "leg", "start": 0.0, "end": 1.0}]})
>>> p = prepare(doc)
>>> p.demo_id, p.source_format, p.trajectories
('d1', 'segments/1', {})
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from ingest.formats import DEFAULT_MAX_BYTES, Segments, Tracks, content_hash, parse_bytes
from ingest.input_limits import InputLimits
from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.trajectories import RawTrajectory, occurrence_trajectories
from ontology.processes import trim_freed_memory

__all__ = ["Prepared", "prepare", "prepare_bytes", "prepare_in_parser", "warm"]


@dataclass
class Prepared:
    """A validated demonstration ready to be written (picklable: crosses the process pool).

    Attributes
    ----------
    segments : Segments
        The demonstration as segments (given, or segmented from its tracks).
    source_format : str
        ``"segments/1"`` or ``"tracks/1"``: what was uploaded.
    content_hash : str
        :func:`ingest.formats.content_hash` of the upload.
    trajectories : dict of str to RawTrajectory
        Occurrence id -> raw wrist path in the object's frame (empty for ``segments/1``).
    rate : float or None
        Frame rate of the tracks (None for ``segments/1``).
    reparse : bool
        A re-parse of what the store holds: written even when the content hash is the same.
    seconds : float
        How long :func:`prepare_bytes` took (what a worker pool sizes its claims by).
    recording : bytes or None
        What to keep for a later re-parse when it is not the upload itself: the ``.npz`` of the
        tracks an importer upload was converted to (None: keep the upload).
    """

    segments: Segments
    source_format: str
    content_hash: str
    trajectories: dict[str, RawTrajectory] = field(default_factory=dict)
    rate: float | None = None
    reparse: bool = False
    seconds: float = 0.0
    recording: bytes | None = None

    @property
    def demo_id(self) -> str:
        """The demonstration's id."""
        return self.segments.demo_id

    @property
    def task(self) -> str:
        """The demonstration's task."""
        return self.segments.task



def prepare(doc: Tracks | Segments, parser: dict | None = None) -> Prepared:
    """Turn a validated demonstration into what the writer needs.

    Parameters
    ----------
    doc : Tracks or Segments
        A validated upload.
    parser : dict, optional
        The parser's ``settings`` (``ParserConfig`` fields) and ``rules`` (a ``rules/1`` table, or
        None for the default) for tracks; the defaults when None.

    Returns
    -------
    Prepared
        Its segments (segmented from tracks if need be) and, for tracks, each occurrence's raw
        wrist path in its object's frame.

    Notes
    -----
    O(frames) for tracks; O(1) beyond hashing for segments.
    """
    digest = content_hash(doc)
    if isinstance(doc, Segments):
        return Prepared(doc, "segments/1", digest)
    from ingest.parser.segmentation import segment  # the parser's step: only tracks need it

    config = rules = None
    if parser:
        from ingest.parser.rules import RuleTable
        from ingest.parser.state_variables import ParserConfig

        config = ParserConfig.from_dict(parser.get("settings") or {})
        rules = RuleTable.model_validate(parser["rules"]) if parser.get("rules") else None
    segs = segment(doc, config, rules)
    return Prepared(segs, "tracks/1", digest, occurrence_trajectories(doc, extract_occurrences(segs)), doc.fps)


def prepare_bytes(payload: bytes, filename: str = "", max_bytes: int = DEFAULT_MAX_BYTES,
                  parser: dict | None = None, caps: InputLimits | None = None) -> Prepared:
    """Validate and :func:`prepare` raw upload bytes (the process-pool entry point).

    Parameters
    ----------
    payload : bytes
        The upload: JSON, ``.npz`` tracks, or a recording in an importer's format with its mapping
        (:mod:`ingest.parser.importers.import_bundle`).
    filename : str, optional
        The upload's file name (``.npz`` selects the npz reader, ``.import.zip`` the importer).
    max_bytes : int, optional
        Largest upload accepted.
    parser : dict, optional
        See :func:`prepare`.
    caps : InputLimits, optional
        What one upload may hold (default: the settings' defaults).

    Returns
    -------
    Prepared
        See :func:`prepare`.

    Raises
    ------
    ingest.formats.FormatError
        The upload is not a valid demonstration.
    """
    from ingest.parser.importers.import_bundle import convert_bundle, is_bundle

    t0 = time.monotonic()
    if is_bundle(filename):  # a recording in an importer's format: converted here, once
        from ingest.formats import check_caps, to_npz

        caps = caps or InputLimits()
        tracks = check_caps(convert_bundle(payload, caps.inflated), caps)
        p = dataclasses.replace(prepare(tracks, parser), recording=to_npz(tracks))
    else:
        p = prepare(parse_bytes(payload, filename=filename, max_bytes=max_bytes, caps=caps), parser)
    p.seconds = time.monotonic() - t0
    return p


def prepare_in_parser(payload: bytes, filename: str = "", max_bytes: int = DEFAULT_MAX_BYTES,
                      parser: dict | None = None, caps: InputLimits | None = None) -> Prepared:
    """:func:`prepare_bytes` as a parser process runs it (``WorkerPool``): the memory a big upload's
    parse freed goes back to the OS afterwards (:func:`ontology.processes.trim_freed_memory`; the
    process keeps glibc's dynamic thresholds, :func:`ontology.processes.writer_helper_start`).

    Parameters and returns as :func:`prepare_bytes`.
    """
    try:
        return prepare_bytes(payload, filename, max_bytes, parser, caps)
    finally:
        trim_freed_memory()


def warm() -> None:
    """Import what a parse needs: submitted once to a new parser process, so that it does so before
    the first upload arrives, not while that upload waits."""
    import ingest.parser.segmentation  # noqa: F401 - prepare imports it lazily (segments/1 needs none)
