"""An importer upload as one job payload: a recording in one of the importers' formats (its file or
files), the ``mapping/1`` file that says which stream is which hand or object, and the format name,
packed into one uncompressed zip (``<demo_id>.import.zip``) so that the job table, the payload spool
and the parser processes carry it like any other upload.

The web process packs it (:func:`pack`, no decoding: the parts are copied into the archive) and reads
its header (:func:`header`: the mapping, a few KB, is parsed and validated there, which gives the demo
id and task and names a bad mapping field at once). The parser process converts it
(:func:`convert_bundle`: the files are written to a scratch folder and read by the importer,
:func:`ingest.parser.importers.convert`), so a stream the mapping names but the recording lacks is
the job's 422, naming the mapping field and the recording's streams.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ingest.formats import FormatError, Tracks
from ingest.parser.importers.mapping import Mapping, parse_mapping

__all__ = ["SUFFIX", "ImportHeader", "is_bundle", "pack", "header", "convert_bundle"]

#: The file name ending of a packed importer upload (the job's ``filename``).
SUFFIX = ".import.zip"
_MANIFEST = "import.json"
_MAPPING = "mapping"  # member prefix: mapping.yaml / mapping.json
_FILES = "files/"


@dataclass(frozen=True)
class ImportHeader:
    """What the web process knows of a packed importer upload.

    Attributes
    ----------
    format : str
        The importer (a key of :data:`ingest.parser.importers.IMPORTERS`).
    mapping : Mapping
        The validated mapping (demo id, task, hands, objects).
    files : list of str
        The recording's file names.
    """

    format: str
    mapping: Mapping
    files: list[str]


def is_bundle(filename: str) -> bool:
    """Whether a job's file name is a packed importer upload.

    >>> is_bundle("kth-01.import.zip"), is_bundle("demo.npz")
    (True, False)
    """
    return filename.endswith(SUFFIX)


def pack(fmt: str, mapping: bytes, mapping_name: str, files: list[tuple[str, bytes]]) -> tuple[bytes, str]:
    """One payload of a recording in an importer's format and its mapping (checked: :func:`header`).

    Parameters
    ----------
    fmt : str
        The importer.
    mapping : bytes
        The mapping file's content (YAML or JSON).
    mapping_name : str
        Its file name (``.yaml`` / ``.yml`` is YAML, anything else JSON).
    files : list of (str, bytes)
        The recording's files: name and content (several for per-rigid-body CSVs or a ROS 2 bag's
        ``metadata.yaml`` and ``.db3``; their base names are kept).

    Returns
    -------
    (bytes, str)
        The payload and its file name (``<demo_id>.import.zip``).

    Raises
    ------
    ingest.formats.FormatError
        An unknown format, no recording file, two files of one name, or a bad mapping.

    Examples
    --------
    >>> m = b'{"format": "mapping/1", "demo_id": "d1", "task": "t", "agents": {"h1": {"role": "main"}}, '\\
    ...     b'"hands": {"h1.right": {"agent": "h1", "side": "right", "keypoints": {"wrist": "w"}}}, '\\
    ...     b'"objects": {"o": {"type": "o", "role": "base", "shape": "rectangle", "positions": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]}}}'
    >>> payload, name = pack("c3d", m, "m.json", [("take.c3d", b"...")])
    >>> name, header(payload).files
    ('d1.import.zip', ['take.c3d'])
    """
    from ingest.parser.importers import IMPORTERS

    if fmt not in IMPORTERS:
        raise FormatError("format", f"unknown format {fmt!r}; importers: {', '.join(IMPORTERS)}")
    if not files:
        raise FormatError("file", f"no recording: send the {fmt} file(s) as `file` parts beside the `mapping`")
    names = [os.path.basename(n.replace("\\", "/")) or "recording" for n, _ in files]
    if len(set(names)) != len(names):
        raise FormatError("file", f"two recording files are both called {next(n for n in names if names.count(n) > 1)!r}")
    m = parse_mapping(mapping, mapping_name)
    ext = ".yaml" if mapping_name.endswith((".yaml", ".yml")) else ".json"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:  # stored: a copy, no compression work here
        def put(member: str, data: bytes | str) -> None:
            z.writestr(zipfile.ZipInfo(member, date_time=(1980, 1, 1, 0, 0, 0)), data)  # same parts, same bytes

        put(_MANIFEST, json.dumps({"format": fmt, "mapping": _MAPPING + ext, "files": names}))
        put(_MAPPING + ext, mapping)
        for name, (_, data) in zip(names, files, strict=True):
            put(_FILES + name, data)
    return buf.getvalue(), f"{m.demo_id}{SUFFIX}"


def header(payload: bytes, max_inflated: int | None = None) -> ImportHeader:
    """The format, mapping and file names of a packed upload, without reading the recording.

    Parameters
    ----------
    payload : bytes
        What :func:`pack` made.
    max_inflated : int, optional
        Most bytes its members may hold together.

    Returns
    -------
    ImportHeader

    Raises
    ------
    ingest.formats.FormatError
        Not such a payload, too large once inflated, or a bad mapping.
    """
    try:
        with zipfile.ZipFile(io.BytesIO(payload)) as z:
            infos = z.infolist()
            inflated = sum(i.file_size for i in infos)
            if max_inflated is not None and inflated > max_inflated:
                raise FormatError("", f"the upload inflates to {inflated} bytes; one upload may inflate to at most "
                                      f"{max_inflated}")
            manifest = json.loads(z.read(_MANIFEST))
            mapping_name = str(manifest["mapping"])
            mapping = z.read(mapping_name)
    except FormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - not what pack() wrote
        raise FormatError("", f"not an importer upload: {exc}") from None
    return ImportHeader(str(manifest["format"]), parse_mapping(mapping, mapping_name), list(manifest["files"]))


def convert_bundle(payload: bytes, max_inflated: int | None = None) -> Tracks:
    """The packed recording as validated ``tracks/1`` (the importer reads it from a scratch folder).

    Parameters
    ----------
    payload : bytes
        What :func:`pack` made.
    max_inflated : int, optional
        Most bytes its members may hold together.

    Returns
    -------
    ingest.formats.Tracks
        As ``taskkb convert`` makes it: the ``source`` names the importer, the files and their hashes.

    Raises
    ------
    ingest.formats.FormatError
        A bad payload or mapping, a file the importer cannot read, or a stream the mapping names
        that the recording lacks (``where`` is the mapping field).
    """
    from ingest.parser.importers import convert

    head = header(payload, max_inflated)
    with tempfile.TemporaryDirectory(prefix="taskkb-import-") as tmp, zipfile.ZipFile(io.BytesIO(payload)) as z:
        folder = Path(tmp) / "recording"
        folder.mkdir()
        for name in head.files:
            (folder / os.path.basename(name)).write_bytes(z.read(_FILES + name))
        inputs: list[str | Path] = [folder / head.files[0]] if len(head.files) == 1 else [folder]
        try:
            return convert(head.format, inputs, head.mapping)
        except FormatError as exc:  # the scratch folder is nobody's business
            raise FormatError(exc.where, exc.reason.replace(str(folder) + os.sep, "").replace(str(folder), "recording")) from None
