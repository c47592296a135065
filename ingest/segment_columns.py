"""The segments of a ``segments/1`` document as columns: what the learning path reads.

A document of s segments is s pydantic objects when it is validated the usual way, and making them
costs more than everything the task graph does with them. Here the segments are decoded by msgspec
(compiled, no per-string pattern check) into one code array per string field and one float array
per time, the ids are checked once per distinct string, and nothing is made per segment in Python.
:mod:`ingest.formats` builds the ``Segment`` objects from the same JSON only when something asks
for them (the RDF writer, the timeline), and takes the usual, precise path whenever a document is
not plainly valid here, so the error messages are pydantic's and the rules' as before.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from operator import attrgetter
from typing import Any

import msgspec
import numpy as np

from ontology.ids import ID_PATTERN, MAX_LENGTH

__all__ = ["SegmentColumns", "decode_rows"]

#: The id rule as a whole-string match (``$`` of the pattern also matches before a final newline in
#: Python; pydantic's regex engine does not, so the fast path must not either).
_ID = re.compile(ID_PATTERN.removeprefix("^").removesuffix("$"))


def _is_id(value: str) -> bool:
    return 0 < len(value) <= MAX_LENGTH and _ID.fullmatch(value) is not None


class _Row(msgspec.Struct, forbid_unknown_fields=True, gc=False):
    """One segment as msgspec decodes it: the fields of ``ingest.formats.Segment``, types only."""

    agent: str
    hand: str
    motion: str
    start: float
    end: float
    object: str | None = None
    target: str | None = None
    touching: list[str] | None = None


_ROWS = msgspec.json.Decoder(list[_Row])
_FIELDS = attrgetter("agent", "hand", "motion", "object", "target", "start", "end")


@dataclass(frozen=True, eq=False)
class SegmentColumns:
    """s segments as arrays: string fields as codes into ``strings`` (code 0 is ``None``).

    Attributes
    ----------
    strings : tuple
        Code -> value: ``None`` first, then every string of the five code columns in order of
        first mention (agent, hand, motion, object, target of each segment in turn).
    agent, hand, motion, object, target : numpy.ndarray
        int64 (s,) codes; 0 where the field is ``None`` (object of an idle, no target).
    start, end : numpy.ndarray
        float64 (s,), seconds.
    touching : dict of int to list of str
        Segment index -> its ``touching`` list, for the segments that give one.

    Examples
    --------
    >>> c = SegmentColumns.from_fields(["m", "m"], ["m_r", "m_r"], ["idle", "move"], [None, "leg1"],
    ...                                [None, None], [0.0, 1.0], [1.0, 2.0], {})
    >>> c.strings, c.motion.tolist(), c.object.tolist(), len(c)
    ((None, 'm', 'm_r', 'idle', 'move', 'leg1'), [3, 4], [0, 5], 2)
    >>> c.code("move"), c.code("screw")
    (4, -1)
    """

    strings: tuple[str | None, ...]
    agent: np.ndarray
    hand: np.ndarray
    motion: np.ndarray
    object: np.ndarray
    target: np.ndarray
    start: np.ndarray
    end: np.ndarray
    touching: dict[int, list[str]]

    @classmethod
    def from_fields(cls, agent: Any, hand: Any, motion: Any, obj: Any, target: Any, start: Any, end: Any,
                    touching: dict[int, list[str]]) -> SegmentColumns:
        """Columns from one sequence per field (strings, ``None`` where absent; floats).

        O(s): one dict of the distinct strings, filled in one pass that gives each value its code.
        """
        index: dict[str | None, int] = {None: 0}
        new = index.setdefault  # a value seen before keeps its code, a new one gets the next
        n = len(start)
        codes = np.fromiter([new(v, len(index)) for v in itertools.chain(agent, hand, motion, obj, target)],
                            dtype=np.int64, count=5 * n).reshape(5, n)
        return cls(tuple(index), *codes, np.fromiter(start, dtype=float, count=n), np.fromiter(end, dtype=float, count=n),
                   touching)

    @classmethod
    def from_segments(cls, segments: Any) -> SegmentColumns:
        """Columns of validated ``Segment`` objects (anything with the same attributes). O(s)."""
        segments = list(segments)
        fields = list(zip(*map(_FIELDS, segments), strict=True)) if segments else [()] * 7
        touching = {i: list(s.touching) for i, s in enumerate(segments) if s.touching is not None}
        return cls.from_fields(*fields, touching)

    def __len__(self) -> int:
        return int(self.start.size)

    def code(self, value: str) -> int:
        """The code of ``value``, -1 when no segment mentions it. O(distinct strings)."""
        try:
            return self.strings.index(value)
        except ValueError:
            return -1

    def values(self, codes: np.ndarray) -> set[str | None]:
        """The strings of ``codes`` (``None`` for code 0), as a set. O(s + distinct)."""
        return set(map(self.strings.__getitem__, set(codes.tolist())))


def decode_rows(raw: bytes) -> SegmentColumns | None:
    """The ``segments`` array of a segments/1 document as columns, or None unless plainly valid.

    Plainly valid: a non-empty JSON array of segment objects with the fields and JSON types of
    ``ingest.formats.Segment`` and nothing else, every id a valid id (``ontology.ids``, checked once
    per distinct string), every start and end finite, every start >= 0. Whatever is not is left
    to the caller's full validation, which names the field and the reason; so anything accepted
    here is accepted there, with the same values.

    Parameters
    ----------
    raw : bytes
        The JSON text of the array.

    Returns
    -------
    SegmentColumns or None

    Notes
    -----
    O(s) compiled decoding plus C-level passes; one regex match per distinct id.

    Examples
    --------
    >>> c = decode_rows(b'[{"agent": "m", "hand": "m_r", "motion": "move", "object": "leg1", "start": 0, "end": 1}]')
    >>> c.strings, c.start.tolist()
    ((None, 'm', 'm_r', 'move', 'leg1'), [0.0])
    >>> decode_rows(b'[{"agent": "m", "hand": "m_r", "motion": "move", "start": -1, "end": 1}]') is None
    True
    >>> decode_rows(b'[{"agent": "m\\\\n", "hand": "m_r", "motion": "idle", "start": 0, "end": 1}]') is None
    True
    """
    try:
        rows = _ROWS.decode(raw)
    except msgspec.DecodeError:  # ValidationError included: a wrong type, an unknown field, 1e400
        return None
    if not rows:
        return None
    agent, hand, motion, obj, target, start, end, given = zip(*map(_ROW_FIELDS, rows), strict=True)
    touching = {} if given.count(None) == len(given) else {i: t for i, t in enumerate(given) if t is not None}
    cols = SegmentColumns.from_fields(agent, hand, motion, obj, target, start, end, touching)
    if not (cols.start >= 0).all():  # all finite: msgspec refuses a number out of float range (1e400)
        return None
    ids = set(cols.strings[1:]).union(*touching.values())
    if not _VALID.issuperset(ids):  # a string not seen before: checked once, then remembered
        if not all(map(_is_id, ids - _VALID)):
            return None
        if len(_VALID) < 1 << 16:
            _VALID.update(ids)
    return cols


_ROW_FIELDS = attrgetter("agent", "hand", "motion", "object", "target", "start", "end", "touching")
#: Strings already found to be valid ids (the ids of a task repeat from one document to the next).
_VALID: set[str] = set()
