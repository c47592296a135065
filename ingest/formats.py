"""The input formats: ``tracks/1`` (raw 3D tracks) and ``segments/1`` (segmented demonstrations).

Pydantic models are the single source of truth for both: the HTTP API, the CLI and the JSON Schema
files in ``schemas/`` all come from them. The spec is ``../shared/examples/README.md``.

Validation is complete before anything is written: a model that constructs is safe to ingest.
Errors name the field (a JSON path like ``hands.h1.left.positions[12]``) and the reason.

``tracks/1`` arrays are kept as numpy arrays on the model (``TrackArrays``), NaN where the tracker
lost a hand (``null`` in JSON). ``.npz`` files hold the same keys: a 0-d string array ``header``
with the JSON of everything but the arrays, plus ``time``, ``hands/<id>`` and ``objects/<id>``.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal, overload

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    WrapValidator,
    model_validator,
)

import ingest.input_limits as limits
from ingest.format_error import FormatError
from ingest.numeric_json import nested_array
from ingest.segment_columns import SegmentColumns, decode_rows
from ingest.track_arrays import TrackArrays, checked_arrays
from ontology.ids import ID_PATTERN
from ontology.ids import MAX_LENGTH as MAX_ID_LENGTH

#: The motions of the default (LACK) rule table; another rule table may add its own.
MOTIONS: tuple[str, ...] = ("idle", "grasp", "move", "handover", "screw", "hold")
ROLES: tuple[str, ...] = ("main", "assistant")
OBJECT_ROLES: tuple[str, ...] = ("part", "base", "support")
DEFAULT_MAX_BYTES = limits.MAX_BYTES

Id = Annotated[str, Field(min_length=1, max_length=MAX_ID_LENGTH, pattern=ID_PATTERN)]  # the one rule: ontology/ids.py


def _keep_array(value: Any, handler: Any) -> Any:
    # A numpy array (from the fast JSON path or an .npz) is checked by _build_arrays, shape and all;
    # anything else goes through the list schema, whose errors name the element.
    return value if isinstance(value, np.ndarray) else handler(value)


def _nested(value: Any) -> Any:
    """An array field as JSON: nested lists, null for NaN (the tracker lost the point)."""
    if not isinstance(value, np.ndarray):
        return value
    if not np.isnan(value).any():
        return value.tolist()
    return np.where(np.isnan(value), None, value.astype(object)).tolist()


#: A numeric array field: nested JSON lists in the schema, a numpy array or nested lists in Python.
def _array_field(list_type: Any) -> Any:
    return Annotated[list_type, WrapValidator(_keep_array), PlainSerializer(_nested, when_used="always")]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class AgentInfo(_Model):
    """An agent of the demonstration: its role in the task (the paper's main operator or assistant)."""

    role: Literal["main", "assistant"] = Field(description="main operator or assistant")
    kind: Literal["human", "robot"] = Field("human", description="what the agent is")


class HandTrack(_Model):
    """One tracked hand of ``tracks/1``: whose it is, its keypoints and their positions per frame."""

    agent: Id
    side: Literal["left", "right"]
    keypoints: list[Annotated[str, Field(min_length=1)]] = Field(
        min_length=1, description="keypoint names; the first is the wrist"
    )
    positions: _array_field(list[list[list[float | None] | None] | None]) = Field(  # type: ignore[valid-type]
        description="N x K x 3 metres; null for a frame (or a keypoint) the tracker lost"
    )


class ObjectTrack(_Model):
    """One tracked object of ``tracks/1``: its type, its role in the rule table, its shape and pose per frame."""

    type: Id = Field(description="object type, e.g. table_leg")
    role: Literal["part", "base", "support"]
    shape: Literal["segment", "rectangle"]
    static: bool = Field(False, description="positions is one pose (P x 3) for all frames")
    positions: _array_field(list[Any]) = Field(  # type: ignore[valid-type]
        description="N x P x 3, or P x 3 when static; P = 2 or 4")


class ObjectInfo(_Model):
    """An object a ``segments/1`` document refers to: its type and role."""

    type: Id
    role: Literal["part", "base", "support"]


class HandInfo(_Model):
    """A hand a ``segments/1`` document refers to: whose it is and which side."""

    agent: Id
    side: Literal["left", "right"]


class Tracks(_Model):
    """``tracks/1``: 3D tracks of both people's hands and of the objects.

    Positions are in ``length_unit`` and times in ``time_unit`` (metres and seconds by default); a
    document in other units is converted to metres and seconds when it is validated, and checked for
    plausibility (:mod:`ingest.plausibility`: millimetres read as metres, a hand never tracked, ...).
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    format: Literal["tracks/1"]
    demo_id: Id
    task: Id
    fps: float = Field(gt=0, le=10000)
    units: Literal["m", "cm", "mm"] = Field("m", description="older name of length_unit")
    length_unit: Literal["m", "cm", "mm"] = Field("m", description="unit of every position (converted to m)")
    time_unit: Literal["s", "ms"] = Field("s", description="unit of time (converted to s)")
    source: dict[str, str] | None = Field(
        None, description="set by taskkb convert: the importer, the files it read, their sha256 and the mapping's")
    agents: dict[Id, AgentInfo] = Field(min_length=1)
    time: _array_field(list[float]) = Field(min_length=2, description="seconds, strictly increasing")  # type: ignore[valid-type]
    hands: dict[Id, HandTrack] = Field(min_length=1)
    objects: dict[Id, ObjectTrack] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> Tracks:
        given = self.model_fields_set
        if "units" in given and "length_unit" in given and self.units != self.length_unit:
            raise FormatError("units", f"units {self.units!r} and length_unit {self.length_unit!r} disagree; "
                              "give length_unit only")
        unit = self.units if "units" in given and "length_unit" not in given else self.length_unit
        self._arrays = checked_arrays(self, unit, self.time_unit)
        if unit != "m" or self.time_unit != "s":
            self._to_si()
        return self

    def _to_si(self) -> None:
        """Store the converted arrays as the document's own (metres, seconds): what is kept is SI."""
        a = self._arrays
        self.time = a.time
        for hid, h in self.hands.items():
            h.positions = a.hands[hid]
        for oid, o in self.objects.items():
            o.positions = a.objects[oid][0] if o.static else a.objects[oid]
        self.units, self.length_unit, self.time_unit = "m", "m", "s"

    @property
    def arrays(self) -> TrackArrays:
        """The numeric content, checked and converted once at validation."""
        return self._arrays

    @property
    def object_info(self) -> dict[str, ObjectInfo]:
        """Object id -> its type and role (what ``segments/1`` keeps of an object)."""
        return {k: ObjectInfo(type=o.type, role=o.role) for k, o in self.objects.items()}

    @property
    def hand_info(self) -> dict[str, HandInfo]:
        """Hand id -> its agent and side (what ``segments/1`` keeps of a hand)."""
        return {k: HandInfo(agent=h.agent, side=h.side) for k, h in self.hands.items()}


class Segment(_Model):
    """One segment of ``segments/1``: one hand doing one motion on one object from start to end."""

    agent: Id
    hand: Id
    motion: Id = Field(description="a motion of the rule table: idle, grasp, move, handover, screw, hold")
    object: Id | None = Field(None, description="the object acted on; null for idle")
    start: float = Field(ge=0, description="seconds from the start of the demonstration")
    end: float = Field(description="seconds; a frame at t belongs to the segment when start <= t < end")
    target: Id | None = Field(None, description="for a screw: the base it is screwed into")
    touching: list[Id] | None = Field(
        None,
        description="optional, set by the parser: the objects measured in touch with `object` (Table I "
        "intouch) on most of the segment's frames; pairing reads them")


class SegmentList(Sequence[Segment]):
    """The segments of a :class:`Segments` document: always as columns, as objects when asked for.

    A document decoded on the fast path (:func:`parse_bytes`) holds its segments' JSON text and
    their :class:`~ingest.segment_columns.SegmentColumns`; the ``Segment`` objects are validated
    from that text, in one compiled call, the first time one is read (the learning path reads only
    the columns). A document built from objects (the parser, ``model_validate``) holds them and
    makes its columns when first asked. Either way it reads as a list of ``Segment``: iteration,
    ``len``, indexing, ``+`` and ``==`` with lists.

    Examples
    --------
    >>> segs = SegmentList(raw=b'[{"agent": "m", "hand": "m_r", "motion": "idle", "start": 0, "end": 1}]')
    >>> len(segs), segs.columns.strings[1:], segs[0].motion
    (1, ('m', 'm_r', 'idle'), 'idle')
    """

    __slots__ = ("_columns", "_items", "_raw")

    def __init__(self, items: list[Segment] | None = None, *, raw: bytes | None = None,
                 columns: SegmentColumns | None = None):
        if items is None and raw is None:
            raise ValueError("SegmentList needs its segments or their JSON")
        self._items, self._raw = items, raw
        self._columns = columns if columns is not None else (decode_rows(raw) if items is None and raw else None)

    @property
    def columns(self) -> SegmentColumns:
        """The segments as columns (made once)."""
        if self._columns is None:
            self._columns = SegmentColumns.from_segments(self.items)
        return self._columns

    @property
    def items(self) -> list[Segment]:
        """The segments as ``Segment`` objects (validated from the JSON once, on first use)."""
        if self._items is None:
            self._items = _SEGMENT_OBJECTS.validate_json(self._raw)
        return self._items

    def __len__(self) -> int:
        return len(self._items) if self._items is not None else len(self.columns)

    @overload
    def __getitem__(self, i: int) -> Segment: ...
    @overload
    def __getitem__(self, i: slice) -> list[Segment]: ...
    def __getitem__(self, i: int | slice) -> Segment | list[Segment]:
        return self.items[i]

    def __iter__(self) -> Iterator[Segment]:
        return iter(self.items)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, SegmentList):
            return self.items == other.items
        return self.items == other if isinstance(other, list) else NotImplemented

    __hash__ = None  # type: ignore[assignment]  # as a list

    def __add__(self, other: Sequence[Segment]) -> list[Segment]:
        return self.items + list(other)

    def __radd__(self, other: Sequence[Segment]) -> list[Segment]:
        return list(other) + self.items

    def __repr__(self) -> str:
        return repr(self.items)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # across processes as the JSON (the objects are made again on the other side when read)
        if self._raw is not None:
            return (_segment_list_from_json, (self._raw,))
        return (SegmentList, (self._items,))


def _segment_list_from_json(raw: bytes) -> SegmentList:
    return SegmentList(raw=raw)


_SEGMENT_OBJECTS: TypeAdapter[list[Segment]] = TypeAdapter(list[Segment])


def _keep_segments(value: Any, handler: Any) -> SegmentList:
    # A SegmentList (the fast path's, or another document's) is taken as it is; anything else (and
    # an empty one, for the length rule's message) is validated as a list of Segment, whose errors
    # name the element.
    if isinstance(value, SegmentList):
        if len(value):
            return value
        value = value.items
    return SegmentList(handler(value))


def _segment_objects(value: SegmentList) -> list[Segment]:
    return value.items


class Segments(_Model):
    """``segments/1``: one segment per hand and action. Unknown top-level fields are an error (as in
    ``tracks/1``): a misspelt field is refused with a hint, not silently dropped."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    format: Literal["segments/1"]
    demo_id: Id
    task: Id
    agents: dict[Id, AgentInfo] = Field(min_length=1)
    segments: Annotated[list[Segment], WrapValidator(_keep_segments),
                        PlainSerializer(_segment_objects, return_type=list[Segment])] = Field(min_length=1)
    hands: dict[Id, HandInfo] | None = Field(None, description="optional; hand ids are checked against it")
    objects: dict[Id, ObjectInfo] | None = Field(None, description="optional; types and roles of objects")
    parser: dict[str, Any] | None = Field(
        None, description="set by the parser: its version, the settings and rule table used, and the per-hand "
        "contact distances it calibrated from the recording")
    leg_order: list[Id] | None = Field(
        None, max_length=limits.MAX_OBJECTS,
        description="optional ground truth of a labelled or simulated demonstration: the part ids in the order "
        "they were mounted (the bundled and example truth files carry it); the pipeline does not read it")

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> Segments:
        # A task with its own rule table validates against its motions (context={"motions": [...]}).
        known = tuple((info.context or {}).get("motions") or MOTIONS)
        motions = set(known)
        if not self._segments_wrong(motions):  # all fine, seen in C-level passes; else find the first fault
            return self._check_leg_order()
        for i, s in enumerate(self.segments):
            where = f"segments[{i}]"
            if s.agent not in self.agents:
                raise FormatError(f"{where}.agent", f"unknown agent {s.agent!r}; agents are {sorted(self.agents)}")
            if self.hands is not None:
                if s.hand not in self.hands:
                    raise FormatError(f"{where}.hand", f"unknown hand {s.hand!r}")
                if self.hands[s.hand].agent != s.agent:
                    raise FormatError(f"{where}.hand", f"hand {s.hand!r} belongs to {self.hands[s.hand].agent!r}")
            if s.motion not in motions:
                raise FormatError(f"{where}.motion", f"unknown motion {s.motion!r}; known: {', '.join(known)}")
            if not s.end > s.start:
                raise FormatError(f"{where}.end", f"end {s.end} must be after start {s.start}")
            if (s.object is None) != (s.motion == "idle"):
                raise FormatError(f"{where}.object", "idle has no object; every other motion needs one")
            if self.objects is not None:
                for key in ("object", "target"):
                    ref = getattr(s, key)
                    if ref is not None and ref not in self.objects:
                        raise FormatError(f"{where}.{key}", f"unknown object {ref!r}; objects are {sorted(self.objects)}")
        return self._check_leg_order()

    def _segments_wrong(self, motions: set[str]) -> bool:
        """Whether some segment breaks a rule of :meth:`_check` (one array or set operation per rule,
        on :attr:`columns`: no Python loop per segment)."""
        c = self.columns
        names = c.strings
        if not self.agents.keys() >= c.values(c.agent) or not motions >= c.values(c.motion):
            return True
        if self.hands is not None:
            code = {v: k for k, v in enumerate(names)}
            owners = {h: code.get(info.agent, -1) for h, info in self.hands.items()}
            owner = np.array([owners.get(v, -1) for v in names])  # per string code: the code of the hand's agent
            if not (owner[c.hand] == c.agent).all():
                return True
        if not (c.end > c.start).all():
            return True
        idle = c.code("idle")
        if not ((c.object == 0) == (c.motion == idle)).all():
            return True
        if self.objects is not None:
            refs = c.values(c.object) | c.values(c.target)
            refs.discard(None)
            return not self.objects.keys() >= refs
        return False

    def _check_leg_order(self) -> Segments:
        for i, ref in enumerate(self.leg_order or []):
            if ref in (self.leg_order or [])[:i]:
                raise FormatError(f"leg_order[{i}]", f"{ref!r} is listed twice; each part is mounted once")
            if self.objects is not None and ref not in self.objects:
                raise FormatError(f"leg_order[{i}]", f"unknown object {ref!r}; objects are {sorted(self.objects)}")
        return self

    @property
    def columns(self) -> SegmentColumns:
        """The segments as columns (:class:`~ingest.segment_columns.SegmentColumns`): what the
        learning path reads, without a ``Segment`` object per segment."""
        return self.segments.columns

    def object_catalogue(self) -> dict[str, ObjectInfo]:
        """Objects with type and role: given, or inferred from the id (``table_leg1`` -> ``table_leg``).

        Returns
        -------
        dict of str to ObjectInfo
            Every object the segments act on or target (all of ``objects`` when it is given).
        """
        if self.objects is not None:
            return dict(self.objects)
        # ids in order of first mention (object, then target, segment by segment), from the columns
        c = self.columns
        ids = dict.fromkeys(map(c.strings.__getitem__, np.column_stack((c.object, c.target)).ravel().tolist()))
        ids.pop(None, None)
        return dict(zip(ids, map(_inferred, ids), strict=True))


#: Object types of the LACK task and their roles in the rule table (part l, base b, support f).
DEFAULT_OBJECT_ROLES: dict[str, str] = {"table_leg": "part", "table_top": "base", "platform": "support"}


def infer_object(object_id: str) -> ObjectInfo:
    """Type and role of an object known only by its id, for segments/1 without an ``objects`` map.

    Parameters
    ----------
    object_id : str
        The id; a trailing number (with ``_`` or ``-``) is dropped to get the type.

    Returns
    -------
    ObjectInfo
        The type, and its role in the LACK rule table (``part`` for a type it does not know).
    """
    return _inferred(object_id)


@functools.lru_cache(maxsize=1 << 14)  # one shared (never modified) ObjectInfo per id: catalogues are per demo
def _inferred(object_id: str) -> ObjectInfo:
    otype = re.sub(r"[_\-]?\d+$", "", object_id) or object_id
    return ObjectInfo(type=otype, role=DEFAULT_OBJECT_ROLES.get(otype, "part"))  # type: ignore[arg-type]


Demonstration = Tracks | Segments


def _first_error(exc: ValidationError) -> FormatError:
    err = exc.errors()[0]
    loc = err.get("loc", ())
    where = ""
    for part in loc:
        where += f"[{part}]" if isinstance(part, int) else (f".{part}" if where else str(part))
    ctx_err = (err.get("ctx") or {}).get("error")
    if isinstance(ctx_err, FormatError):
        return ctx_err
    if err.get("type") == "extra_forbidden" and len(loc) == 1 and exc.title in ("Tracks", "Segments"):
        model = Tracks if exc.title == "Tracks" else Segments
        return FormatError(where, f"unknown field; a {model.model_fields['format'].annotation.__args__[0]} document "
                           f"has only {', '.join(model.model_fields)} (check its spelling, or drop it)")
    return FormatError(where, err.get("msg", "invalid"))


def parse_document(doc: Any, motions: tuple[str, ...] | None = None,
                   caps: limits.InputLimits | None = None) -> Demonstration:
    """Validate a decoded JSON document as tracks/1 or segments/1 (by its ``format`` tag).

    Parameters
    ----------
    doc : Any
        The decoded JSON.
    motions : tuple of str, optional
        The motion names of the task's rule table (default: the LACK table's).
    caps : InputLimits, optional
        What one upload may hold (default: :class:`ingest.input_limits.InputLimits`'s defaults).

    Returns
    -------
    Tracks or Segments
        The validated model.

    Raises
    ------
    FormatError
        The first thing wrong with the document, with its JSON path.
    """
    if not isinstance(doc, dict):
        raise FormatError("", "a demonstration is a JSON object")
    fmt = doc.get("format")
    model: type[Tracks] | type[Segments]
    if fmt == "tracks/1":
        model = Tracks
    elif fmt == "segments/1":
        model = Segments
    else:
        raise FormatError("format", f"unknown format tag {fmt!r}; expected 'tracks/1' or 'segments/1'")
    _check_sizes(doc, caps or limits.InputLimits())
    try:
        out = model.model_validate(doc, context={"motions": motions} if motions else None)
    except FormatError:
        raise
    except ValidationError as exc:
        raise _first_error(exc) from None
    except ValueError as exc:  # numpy conversion of pathological input
        raise FormatError("", str(exc)) from None
    if isinstance(out, Segments):
        _check_touching(out, caps or limits.InputLimits())
    return out


def _check_sizes(doc: dict[str, Any], caps: limits.InputLimits) -> None:
    """FormatError if the document holds more frames, hands, objects or segments than one upload may
    (``caps``), before the model validates (and copies) any of it."""
    sizes = {"time": (caps.frames, "frames"), "hands": (caps.hands, "hands"),
             "objects": (caps.objects, "objects"), "segments": (caps.segments, "segments")}
    for key, (cap, what) in sizes.items():
        value = doc.get(key)
        size = len(value) if isinstance(value, list | dict | np.ndarray | SegmentList) else 0
        if size > cap:
            raise FormatError(key, f"{size} {what}; one upload may hold at most {cap}: split the recording")


def check_caps(doc: Tracks, caps: limits.InputLimits) -> Tracks:
    """``doc`` if it holds no more frames, hands and objects than ``caps`` allow, else FormatError
    (for tracks built by an importer rather than decoded from an upload)."""
    _check_sizes({"time": doc.time, "hands": doc.hands, "objects": doc.objects}, caps)
    return doc


def _check_touching(doc: Segments, caps: limits.InputLimits) -> None:
    """FormatError if a segment lists more objects in touch than one upload may hold objects."""
    if all(len(t) <= caps.objects for t in doc.columns.touching.values()):
        return
    for i, seg in enumerate(doc.segments):
        if seg.touching is not None and len(seg.touching) > caps.objects:
            raise FormatError(f"segments[{i}].touching", f"{len(seg.touching)} objects; one upload may hold at "
                              f"most {caps.objects}")


def _reject_constant(name: str) -> float:
    raise FormatError("", f"{name} is not a number JSON allows; use null where the tracker lost a hand")


def parse_bytes(data: bytes, filename: str = "", max_bytes: int = DEFAULT_MAX_BYTES,
                caps: limits.InputLimits | None = None) -> Demonstration:
    """Decode and validate raw upload bytes: JSON, or ``.npz`` (by name or by its zip magic).

    Parameters
    ----------
    data : bytes
        The upload.
    filename : str, optional
        Its name; ``.npz`` selects the npz reader.
    max_bytes : int, optional
        Largest upload accepted.
    caps : InputLimits, optional
        What one upload may hold (default: the settings' defaults).

    Returns
    -------
    Tracks or Segments
        The validated model.

    Raises
    ------
    FormatError
        Empty, too large, malformed, or invalid (see :func:`parse_document`).
    """
    if len(data) == 0:
        raise FormatError("", "empty demonstration: the upload has no content")
    if len(data) > max_bytes:
        raise FormatError("", f"demonstration is {len(data)} bytes; the limit is {max_bytes}")
    caps = caps or limits.InputLimits()
    if filename.endswith(".npz") or data[:4] == b"PK\x03\x04":
        return parse_npz(data, caps)
    doc = decode_json(data, as_dict=False, max_depth=caps.depth)  # its nesting depth checked on the way
    if isinstance(doc, _SegmentsJson):  # into columns when plainly valid, else one compiled parse + validation
        try:
            out = _segments_fast(doc) or _segments_whole(doc)
        except FormatError:
            raise
        except ValidationError as exc:
            raise _first_error(exc) from None
        # counted once validated: pydantic built the lists in compiled code, a count is cheap
        _check_sizes({"segments": out.segments, "hands": out.hands, "objects": out.objects}, caps)
        _check_touching(out, caps)
        return out
    return parse_document(doc, caps=caps)


@dataclass
class _SegmentsJson:
    """A segments/1 upload whose JSON msgspec has checked: its text and its top-level fields' texts."""

    data: bytes
    top: dict[str, Any]
    max_depth: int = limits.MAX_DEPTH


def _segments_whole(doc: _SegmentsJson) -> Segments:
    """The document validated by pydantic's JSON parser in one call (its segments' nesting checked
    first: the parser recurses)."""
    if "segments" in doc.top:
        _check_depth(doc.top["segments"], 1, doc.max_depth)
    return Segments.model_validate_json(doc.data)


def _segments_fast(doc: _SegmentsJson) -> Segments | None:
    """The document with its segments as columns (:func:`~ingest.segment_columns.decode_rows`), or
    None when it is not plainly valid that way: then :func:`parse_bytes` validates the whole text
    with pydantic, whose first error is the one reported. The other top-level fields (a few) are
    validated by the model as usual, and its rules (:meth:`Segments._check`) run on the columns."""
    import msgspec

    if "segments" not in doc.top:
        return None
    raw = bytes(doc.top["segments"])
    columns = decode_rows(raw)
    if columns is None:
        return None
    generic = msgspec.json.decode
    fields: dict[str, Any] = {k: generic(v) for k, v in doc.top.items() if k != "segments"}
    fields["segments"] = SegmentList(raw=raw, columns=columns)
    try:
        return Segments.model_validate(fields)
    except ValueError:  # ValidationError and FormatError: the whole text's validation says what and where
        return None


def _decode_slow(data: bytes, cap: int = limits.MAX_DEPTH) -> Any:
    # The standard decoder: its messages say where the JSON is broken, and NaN/Infinity get ours.
    # It recurses, so the depth is checked first.
    _check_depth(data, 0, cap)
    try:
        return json.loads(data, parse_constant=_reject_constant)
    except FormatError:
        raise
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError("", f"malformed JSON: {exc}") from None


def _check_depth(raw: Any, above: int, cap: int = limits.MAX_DEPTH) -> None:
    """FormatError if the JSON text ``raw``, found ``above`` levels down in the document, takes it past
    ``cap`` levels (the ``max_json_depth`` setting; a text too short to hold that many brackets is
    not scanned)."""
    room = cap - above
    if len(raw) > 2 * room and (depth := limits.json_depth(bytes(raw))) > room:
        raise FormatError("", f"JSON nested {depth + above}+ levels deep; a demonstration needs at most {cap}")


#: The array fields of tracks/1 and their nesting depth (an object's static pose is one level less).
_ARRAY_DEPTH = {"time": 1, "hands": 3, "objects": 3}


def decode_json(data: bytes, as_dict: bool = True, max_depth: int = limits.MAX_DEPTH) -> Any:
    """Decode an upload's JSON; tracks/1's numeric arrays straight into numpy.

    The document is split by msgspec (compiled; every value checked to be JSON, the arrays kept as
    raw text), the arrays of ``time`` and of each hand's and object's ``positions`` are decoded by
    :func:`ingest.numeric_json.nested_array` (no Python float per number), everything else as usual.
    An array that is not a plain numeric array of the expected depth is decoded as usual, so the
    validation names what is wrong with it; a document msgspec refuses goes to the standard decoder
    for its message. The nesting depth (``input_limits.MAX_DEPTH``) is checked before anything
    recursive decodes a piece: msgspec's split is bounded by the interpreter's recursion limit, a
    numeric array decoded whole has the depth expected, every other piece is scanned.

    Parameters
    ----------
    data : bytes
        The JSON text.
    as_dict : bool, default True
        False: a segments/1 document is not decoded but handed back for pydantic's JSON parser
        (what :func:`parse_bytes` does).
    max_depth : int, optional
        Deepest nesting accepted (the ``max_json_depth`` setting).

    Returns
    -------
    Any
        The decoded document: dicts and lists, numpy arrays in place of tracks/1's numeric arrays.

    Raises
    ------
    FormatError
        Malformed JSON, nested too deep, or a number JSON does not allow (NaN, Infinity).

    Examples
    --------
    >>> doc = decode_json(b'{"format": "tracks/1", "time": [0, 0.5]}')
    >>> doc["time"]
    array([0. , 0.5])
    """
    import msgspec

    try:
        top = msgspec.json.decode(data, type=dict[str, msgspec.Raw])
    except RecursionError:
        _check_depth(data, 0, max_depth)
        raise FormatError("", "JSON nested too deep") from None  # not reached: the scan says how deep
    except (msgspec.DecodeError, msgspec.ValidationError):  # broken JSON, NaN, not an object: the exact message
        return _decode_slow(data, max_depth)
    try:
        return _decode_split(data, top, as_dict, max_depth)
    except msgspec.ValidationError:  # a number past float range (JSON allows 1e400): the standard decoder's inf
        return _decode_slow(data, max_depth)


def _decode_split(data: bytes, top: dict[str, Any], as_dict: bool, cap: int = limits.MAX_DEPTH) -> Any:
    import msgspec

    generic = msgspec.json.Decoder()

    def value(raw: Any, above: int) -> Any:
        _check_depth(raw, above, cap)
        return generic.decode(raw)

    def array(raw: Any, depth: int, above: int) -> Any:
        arr = nested_array(raw, depth)
        return arr if arr is not None else value(raw, above)

    tag = bytes(top.get("format", b""))
    if tag == b'"segments/1"' and not as_dict:
        for key, raw in top.items():
            if key != "segments":  # checked by parse_bytes unless decoded into columns (3 levels at most)
                _check_depth(raw, 1, cap)
        return _SegmentsJson(data, top, cap)
    if tag != b'"tracks/1"':
        return {k: value(v, 1) for k, v in top.items()}
    entries = msgspec.json.Decoder(dict[str, dict[str, msgspec.Raw]])
    doc: dict[str, Any] = {}
    for key, raw in top.items():
        if key == "time":
            doc[key] = array(raw, 1, 1)
        elif key in ("hands", "objects"):
            try:
                group = entries.decode(raw)
            except msgspec.ValidationError:  # not a map of objects: the model says what it should be
                doc[key] = value(raw, 1)
                continue
            doc[key] = {}
            for eid, fields in group.items():
                entry = {k: value(v, 3) for k, v in fields.items() if k != "positions"}
                if "positions" in fields:
                    depth = _ARRAY_DEPTH[key] - (1 if key == "objects" and entry.get("static") is True else 0)
                    entry["positions"] = array(fields["positions"], depth, 3)
                doc[key][eid] = entry
        else:
            doc[key] = value(raw, 1)
    return doc


def parse_file(path: str, max_bytes: int = DEFAULT_MAX_BYTES, caps: limits.InputLimits | None = None) -> Demonstration:
    """:func:`parse_bytes` of a file, checking its size before reading it.

    Parameters
    ----------
    path : str
        The file (``.json`` or ``.npz``).
    max_bytes : int, optional
        Largest file accepted.
    caps : InputLimits, optional
        What one upload may hold (default: the settings' defaults).

    Returns
    -------
    Tracks or Segments
        The validated model.

    Raises
    ------
    FormatError
        Too large or invalid.
    OSError
        The file cannot be read.
    """
    import os

    size = os.path.getsize(path)
    if size > max_bytes:
        raise FormatError("", f"{path} is {size} bytes; the limit is {max_bytes}")
    with open(path, "rb") as f:
        return parse_bytes(f.read(), filename=path, max_bytes=max_bytes, caps=caps)


def parse_npz(data: bytes, caps: limits.InputLimits | None = None) -> Tracks:
    """Decode and validate ``.npz`` tracks: header JSON + arrays; NaN in hand arrays means lost.

    Parameters
    ----------
    data : bytes
        The npz file's bytes.
    caps : InputLimits, optional
        What one upload may hold (default: the settings' defaults).

    Returns
    -------
    Tracks
        The validated model.

    Raises
    ------
    FormatError
        Unreadable, an array missing, an infinite coordinate, not tracks/1, or invalid.
    """
    caps = caps or limits.InputLimits()
    _check_inflated(data, caps.inflated)
    try:
        z = np.load(io.BytesIO(data), allow_pickle=False)
        header = json.loads(str(z["header"]))
        arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # noqa: BLE001 - any decoding failure is a bad upload
        raise FormatError("", f"unreadable .npz: {exc}") from None
    if not isinstance(header, dict):
        raise FormatError("header", "the npz header must be a JSON object")
    doc = dict(header)
    doc["time"] = np.asarray(arrays.get("time", np.zeros(0)), dtype=float)
    for group in ("hands", "objects"):
        entries = doc.get(group)
        if not isinstance(entries, dict):
            raise FormatError(group, "missing from the npz header")
        for key, entry in entries.items():
            name = f"{group}/{key}"
            if name not in arrays:
                raise FormatError(f"{group}.{key}.positions", f"array {name!r} is missing from the npz")
            try:
                entry["positions"] = np.asarray(arrays[name], dtype=float)  # no copy when already float64
            except (TypeError, ValueError):
                raise FormatError(f"{group}.{key}.positions", f"array {name!r} is not numeric") from None
    result = parse_document(doc, caps=caps)
    if not isinstance(result, Tracks):
        raise FormatError("format", "an .npz upload must be tracks/1")
    return result


def _check_inflated(data: bytes, cap: int = limits.MAX_DECOMPRESSED) -> None:
    """FormatError if the zip's members inflate past ``cap`` bytes (read from its directory, before
    any member is inflated)."""
    import zipfile

    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            inflated = sum(i.file_size for i in z.infolist())
    except (zipfile.BadZipFile, ValueError, OSError) as exc:
        raise FormatError("", f"unreadable .npz: {exc}") from None
    if inflated > cap:
        raise FormatError("", f"the .npz inflates to {inflated} bytes; one upload may inflate to at most {cap}")


def to_npz(doc: Tracks) -> bytes:
    """Encode tracks as ``.npz`` (inverse of :func:`parse_npz`).

    Parameters
    ----------
    doc : Tracks
        The tracks.

    Returns
    -------
    bytes
        A compressed npz: ``header`` (JSON of everything but the arrays), ``time``, ``hands/<id>``,
        ``objects/<id>``.
    """
    header = _header(doc)
    out = dict(_named_arrays(doc))
    buf = io.BytesIO()
    np.savez_compressed(buf, header=np.array(json.dumps(header)), **out)
    return buf.getvalue()


def content_hash(doc: Demonstration) -> str:
    """Hash of the canonical JSON of a demonstration (same content -> same hash, whatever the layout).

    Parameters
    ----------
    doc : Tracks or Segments
        The demonstration.

    Returns
    -------
    str
        The sha256 hex digest of its JSON with sorted keys and no whitespace. O(size).
    """
    if isinstance(doc, Segments):
        canon = json.dumps(doc.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()
    # tracks/1: the header's canonical JSON, then each array's shape and float64 bytes (the same
    # numbers from JSON or .npz hash the same; no Python float per number)
    h = hashlib.sha256(json.dumps(_header(doc), sort_keys=True, separators=(",", ":")).encode())
    for name, arr in _named_arrays(doc):
        a = np.ascontiguousarray(arr, dtype="<f8")
        h.update(f"\n{name}{list(a.shape)}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


_ARRAYS_EXCLUDED = {"time": True, "hands": {"__all__": {"positions"}}, "objects": {"__all__": {"positions"}}}


def _header(doc: Tracks) -> dict[str, Any]:
    """Everything of a tracks/1 document but its arrays, as JSON."""
    return doc.model_dump(mode="json", exclude=_ARRAYS_EXCLUDED)  # type: ignore[arg-type]


def _named_arrays(doc: Tracks) -> list[tuple[str, np.ndarray]]:
    """``time``, ``hands/<id>``, ``objects/<id>`` (an object's positions as given: P x 3 when static)."""
    a = doc.arrays
    return [("time", a.time), *((f"hands/{k}", a.hands[k]) for k in doc.hands),
            *((f"objects/{k}", np.asarray(o.positions, dtype=float)) for k, o in doc.objects.items())]


def json_schemas() -> dict[str, dict]:
    """The JSON Schema of each format, for ``schemas/*.schema.json``.

    Returns
    -------
    dict of str to dict
        ``"tracks-1"`` and ``"segments-1"`` -> the pydantic models' JSON Schemas.
    """
    return {"tracks-1": Tracks.model_json_schema(), "segments-1": Segments.model_json_schema()}
