"""``tracks/1`` without pydantic: the checks of its arrays, and a msgspec reader for plainly valid files.

The pydantic model :class:`ingest.formats.Tracks` is the single source of truth of the format (the
API's input model, the JSON Schema in ``schemas/``, every error message). Building its classes costs
more than a whole segmentation of a 3-minute recording, so ``taskkb segment`` reads its file here:
msgspec Structs that mirror the model field for field (types, patterns, bounds) decode the document
in one compiled pass, the arrays are decoded by :func:`ingest.numeric_json.nested_array`, and the
same array and plausibility checks run as in the model (:func:`checked_arrays`, which the model's
validator calls too). Whatever is not plainly valid this way (a misspelt field, a string for a
number, a null where an object belongs, an implausible unit, ...) gives None, and the caller takes
the model's path, whose first error (with its JSON path) is the one reported: this reader never
decides that a document is wrong, so it cannot word an error differently, and it accepts nothing the
model refuses (``tests/test_track_arrays.py`` checks both on valid and broken documents).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import msgspec
import numpy as np

import ingest.input_limits as limits
import ingest.plausibility as plausibility
from ingest.format_error import FormatError
from ingest.numeric_json import nested_array
from ontology.ids import ID_PATTERN, MAX_LENGTH

__all__ = ["LENGTH_UNITS", "TIME_UNITS", "TrackArrays", "PlainTracks", "build_arrays", "checked_arrays",
           "decode_tracks", "read_tracks"]

#: Metres per length unit and seconds per time unit of ``tracks/1``.
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 0.001}


@dataclass
class TrackArrays:
    """The numeric content of a ``tracks/1`` document."""

    time: np.ndarray  # (N,)
    hands: dict[str, np.ndarray]  # id -> (N, K, 3), NaN where lost
    objects: dict[str, np.ndarray]  # id -> (N, P, 3); static objects broadcast
    keypoints: dict[str, list[str]] = field(default_factory=dict)


def _shape_of(positions: Any, where: str, inner: int) -> np.ndarray:
    """Nested lists -> float array (NaN for null); raise a FormatError on ragged or bad values."""
    try:
        arr = np.array(positions, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.dtype == object:
        raise FormatError(where, "ragged array: every frame must have the same number of points, each x, y, z")
    if arr.ndim != inner or arr.shape[-1] != 3:
        raise FormatError(where, f"expected {inner}-d array ending in 3 coordinates, got shape {list(arr.shape)}")
    return arr


def _hand_array(positions: Any, n_kp: int, where: str) -> np.ndarray:
    if isinstance(positions, np.ndarray):  # decoded in one piece: only the shape is left to check
        if positions.ndim != 3 or positions.shape[2] != 3:
            raise FormatError(where, "each keypoint must be [x, y, z] or null")
        if positions.shape[1] != n_kp:
            raise FormatError(f"{where}[0]", f"{positions.shape[1]} points but {n_kp} keypoints are named")
        if np.isinf(positions).any():
            raise FormatError(where, "infinite coordinate")
        return np.asarray(positions, dtype=float)
    # Whole-frame nulls are common (tracker lost the hand): fill them before the fast conversion.
    nan_frame = [[None, None, None]] * n_kp
    filled = [nan_frame if p is None else [nan_frame[0] if k is None else k for k in p] for p in positions]
    for i, p in enumerate(filled):
        if len(p) != n_kp:
            raise FormatError(f"{where}[{i}]", f"{len(p)} points but {n_kp} keypoints are named")
    arr = np.array(filled, dtype=float) if filled else np.zeros((0, n_kp, 3))
    if arr.dtype == object or arr.ndim != 3 or arr.shape[2] != 3:
        raise FormatError(where, "each keypoint must be [x, y, z] or null")
    return arr


def build_arrays(doc: Any, metres: float = 1.0, seconds: float = 1.0) -> TrackArrays:
    """The arrays of a ``tracks/1`` document whose fields are validated, checked and in SI units.

    Parameters
    ----------
    doc : ingest.formats.Tracks or PlainTracks
        Read by attribute: ``time``, ``agents``, ``hands`` (``agent``, ``keypoints``,
        ``positions``) and ``objects`` (``shape``, ``static``, ``positions``); positions as numpy
        arrays or nested lists.
    metres, seconds : float
        Metres per length unit and seconds per time unit of the document.

    Returns
    -------
    TrackArrays
        float64 arrays, NaN where a hand was lost; static objects broadcast over the frames.

    Raises
    ------
    FormatError
        Times not finite or not increasing, an unknown agent, frame or point counts that disagree,
        ragged arrays, non-finite object positions.

    Notes
    -----
    O(N * (K + P)) for N frames: one pass per array.

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> doc = S(time=[0.0, 1.0], agents={"a": None}, objects={},
    ...         hands={"a.r": S(agent="a", keypoints=["wrist"], positions=[[[0, 0, 1]], None])})
    >>> build_arrays(doc, metres=0.001).hands["a.r"][:, 0, 2].tolist()
    [0.001, nan]
    >>> build_arrays(S(time=[1.0, 1.0], agents={}, hands={}, objects={}))
    Traceback (most recent call last):
    ...
    ingest.format_error.FormatError: time[1]: times must be strictly increasing: 1.0 follows 1.0
    """
    t = np.asarray(doc.time, dtype=float) * seconds
    if t.ndim != 1 or t.size < 2:
        raise FormatError("time", "at least 2 frame times (seconds) are needed")
    if not np.isfinite(t).all():
        raise FormatError("time", "not a number JSON allows; times must be finite")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise FormatError(f"time[{i}]", f"times must be strictly increasing: {t[i]} follows {t[i - 1]}")
    n = t.size
    hands: dict[str, np.ndarray] = {}
    for hid, h in doc.hands.items():
        where = f"hands.{hid}"
        if h.agent not in doc.agents:
            raise FormatError(f"{where}.agent", f"unknown agent {h.agent!r}; agents are {sorted(doc.agents)}")
        if len(h.positions) != n:
            raise FormatError(f"{where}.positions", f"{len(h.positions)} frames but time has {n}")
        hands[hid] = _hand_array(h.positions, len(h.keypoints), f"{where}.positions")
        if metres != 1.0:
            hands[hid] = hands[hid] * metres
    objects: dict[str, np.ndarray] = {}
    for oid, o in doc.objects.items():
        where = f"objects.{oid}.positions"
        p = 2 if o.shape == "segment" else 4
        arr = _shape_of(o.positions, where, 2 if o.static else 3)
        if arr.shape[-2] != p:
            raise FormatError(where, f"a {o.shape} has {p} points, got {arr.shape[-2]}")
        if not o.static and arr.shape[0] != n:
            raise FormatError(where, f"{arr.shape[0]} frames but time has {n}")
        if not np.isfinite(arr).all():
            raise FormatError(where, "object positions must be finite numbers (no null, NaN or infinity)")
        if metres != 1.0:
            arr = arr * metres
        objects[oid] = np.broadcast_to(arr, (n, p, 3)) if o.static else arr
    return TrackArrays(time=t, hands=hands, objects=objects, keypoints={k: h.keypoints for k, h in doc.hands.items()})


def checked_arrays(doc: Any, length_unit: str, time_unit: str) -> TrackArrays:
    """:func:`build_arrays` in the document's units, then the plausibility checks
    (:func:`ingest.plausibility.check`): what a valid ``tracks/1`` document's numbers must pass.

    Parameters
    ----------
    doc : ingest.formats.Tracks or PlainTracks
        As for :func:`build_arrays`, with ``fps`` and each agent's ``role``.
    length_unit, time_unit : str
        Keys of :data:`LENGTH_UNITS` and :data:`TIME_UNITS`.

    Returns
    -------
    TrackArrays
        In metres and seconds.

    Raises
    ------
    FormatError
        As :func:`build_arrays`, or the most telling implausibility (millimetres read as metres, ...).

    Notes
    -----
    O(N * (K + P)) for N frames.

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> doc = S(time=[0.0, 1.0], fps=1.0, agents={"a": S(role="main")}, objects={},
    ...         hands={"a.r": S(agent="a", keypoints=["wrist"], positions=[[[0, 0, 1]], [[0, 0, 1.1]]])})
    >>> checked_arrays(doc, "m", "s").time.tolist()
    [0.0, 1.0]
    """
    a = build_arrays(doc, LENGTH_UNITS[length_unit], TIME_UNITS[time_unit])
    problems = plausibility.check(a.time, doc.fps, a.hands, a.objects, {k: v.role for k, v in doc.agents.items()})
    if problems:
        raise FormatError(*problems[0])
    return a


# --- the msgspec mirror of ingest.formats.Tracks (types and bounds only: the rules run in checked_arrays)

#: The id rule as msgspec checks a pattern (``re.search``): ``\Z`` for ``$``, which in Python also
#: matches before a final newline and in pydantic's engine does not.
_ID_PATTERN = ID_PATTERN.removesuffix("$") + r"\Z"
_Id = Annotated[str, msgspec.Meta(min_length=1, max_length=MAX_LENGTH, pattern=_ID_PATTERN)]
_Units = Literal["m", "cm", "mm"]


class _Agent(msgspec.Struct, forbid_unknown_fields=True, gc=False):
    role: Literal["main", "assistant"]
    kind: Literal["human", "robot"] = "human"


class _Hand(msgspec.Struct, forbid_unknown_fields=True):
    agent: _Id
    side: Literal["left", "right"]
    keypoints: Annotated[list[Annotated[str, msgspec.Meta(min_length=1)]], msgspec.Meta(min_length=1)]
    positions: msgspec.Raw  # the array once read (assigned: a Struct does not check it)


class _Object(msgspec.Struct, forbid_unknown_fields=True):
    type: _Id
    role: Literal["part", "base", "support"]
    shape: Literal["segment", "rectangle"]
    positions: msgspec.Raw  # the array once read (assigned: a Struct does not check it)
    static: bool = False


class _Tracks(msgspec.Struct, forbid_unknown_fields=True):
    format: Literal["tracks/1"]
    demo_id: _Id
    task: _Id
    fps: Annotated[float, msgspec.Meta(gt=0, le=10000)]
    agents: Annotated[dict[_Id, _Agent], msgspec.Meta(min_length=1)]
    time: msgspec.Raw
    hands: Annotated[dict[_Id, _Hand], msgspec.Meta(min_length=1)]
    objects: Annotated[dict[_Id, _Object], msgspec.Meta(min_length=1)]
    units: _Units | msgspec.UnsetType = msgspec.UNSET
    length_unit: _Units | msgspec.UnsetType = msgspec.UNSET
    time_unit: Literal["s", "ms"] | msgspec.UnsetType = msgspec.UNSET
    source: dict[str, str] | None = None


_DECODER = msgspec.json.Decoder(_Tracks)


@dataclass(frozen=True, eq=False)
class _Info:
    """What ``segments/1`` keeps of a hand (agent, side) or an object (type, role)."""

    agent: str = ""
    side: str = ""
    type: str = ""
    role: str = ""


@dataclass(eq=False)
class PlainTracks:
    """A valid ``tracks/1`` document read by :func:`decode_tracks`: the attributes of
    :class:`ingest.formats.Tracks` that the parser reads, in metres and seconds.

    Attributes
    ----------
    demo_id, task : str
    fps : float
    agents : dict
        Agent id -> an object with ``role`` and ``kind``.
    hands : dict
        Hand id -> an object with ``agent``, ``side``, ``keypoints`` and ``positions`` (the array).
    objects : dict
        Object id -> an object with ``type``, ``role``, ``shape``, ``static`` and ``positions``.
    source : dict or None
    time : numpy.ndarray
        Seconds, (N,).
    arrays : TrackArrays
        Set once the arrays are checked.
    """

    demo_id: str
    task: str
    fps: float
    agents: dict[str, Any]
    hands: dict[str, Any]
    objects: dict[str, Any]
    source: dict[str, str] | None
    time: np.ndarray
    arrays: TrackArrays | None = None

    @property
    def hand_info(self) -> dict[str, Any]:
        """Hand id -> its ``agent`` and ``side``."""
        return {k: _Info(agent=h.agent, side=h.side) for k, h in self.hands.items()}

    @property
    def object_info(self) -> dict[str, Any]:
        """Object id -> its ``type`` and ``role``."""
        return {k: _Info(type=o.type, role=o.role) for k, o in self.objects.items()}


def decode_tracks(data: bytes, caps: limits.InputLimits | None = None) -> PlainTracks | None:
    """A ``tracks/1`` JSON document, decoded and validated as :class:`ingest.formats.Tracks` would,
    when it is plainly valid; None for anything else (the model's path then says what is wrong).

    Parameters
    ----------
    data : bytes
        The JSON text.
    caps : InputLimits, optional
        What one upload may hold (default: :class:`ingest.input_limits.InputLimits`'s defaults); a
        document over them gives None.

    Returns
    -------
    PlainTracks or None
        The document in metres and seconds, or None when msgspec or a check refuses it, or an array
        is not a plain numeric array of its depth.

    Notes
    -----
    O(len(data)): one msgspec pass over the document (every value checked to be JSON, the arrays
    kept as text), then each array's numbers in one compiled parse
    (:func:`~ingest.numeric_json.nested_array`). The nesting depth needs no scan: the Structs bound
    it, and an array is accepted only at its own depth.

    Examples
    --------
    >>> doc = decode_tracks(b'{"format": "tracks/1", "demo_id": "d", "task": "t", "fps": 10, '
    ...     b'"agents": {"a": {"role": "main"}}, "time": [0, 0.1], "length_unit": "cm", '
    ...     b'"hands": {"a.r": {"agent": "a", "side": "right", "keypoints": ["wrist"], '
    ...     b'"positions": [[[0, 0, 10]], null]}}, "objects": {"leg": {"type": "table_leg", "role": "part", '
    ...     b'"shape": "segment", "static": true, "positions": [[0, 0, 0], [40, 0, 0]]}}}')
    >>> doc.arrays.hands["a.r"][0].tolist(), doc.arrays.objects["leg"].shape
    ([[0.0, 0.0, 0.1]], (2, 2, 3))
    >>> decode_tracks(b'{"format": "tracks/1", "fps": "10"}') is None  # the model's path says what is wrong
    True
    """
    caps = caps or limits.InputLimits()
    try:
        doc = _DECODER.decode(data)
    except (msgspec.DecodeError, msgspec.ValidationError, RecursionError):
        return None
    if len(doc.hands) > caps.hands or len(doc.objects) > caps.objects:
        return None
    given = {k for k in ("units", "length_unit") if getattr(doc, k) is not msgspec.UNSET}
    if given == {"units", "length_unit"} and doc.units != doc.length_unit:
        return None
    unit = doc.units if given == {"units"} else (doc.length_unit or "m")
    time_unit = doc.time_unit or "s"
    time = nested_array(doc.time, 1)
    if time is None or time.size > caps.frames:
        return None
    for group, depth in ((doc.hands, 3), (doc.objects, 3)):
        for entry in group.values():
            entry.positions = nested_array(entry.positions, depth - (1 if getattr(entry, "static", False) else 0))
            if entry.positions is None:
                return None
    plain = PlainTracks(doc.demo_id, doc.task, doc.fps, doc.agents, doc.hands, doc.objects, doc.source, time)
    try:
        arrays = checked_arrays(plain, unit, time_unit)
    except FormatError:
        return None
    plain.time, plain.arrays = arrays.time, arrays  # in SI, as the model keeps them
    for hid, h in doc.hands.items():
        h.positions = arrays.hands[hid]
    for oid, o in doc.objects.items():
        o.positions = arrays.objects[oid][0] if o.static else arrays.objects[oid]
    return plain


def read_tracks(path: str, max_bytes: int = limits.MAX_BYTES, caps: limits.InputLimits | None = None) -> PlainTracks | None:
    """:func:`decode_tracks` of a JSON file; None for an ``.npz``, a file over ``max_bytes`` or one
    that is not plainly valid ``tracks/1`` (the model's path, :func:`ingest.formats.parse_file`, then
    reads it and says what is wrong).

    Parameters
    ----------
    path : str
    max_bytes : int, optional
        Largest file read here.
    caps : InputLimits, optional

    Returns
    -------
    PlainTracks or None

    Raises
    ------
    OSError
        The file cannot be read.
    """
    if path.endswith(".npz") or os.path.getsize(path) > max_bytes:
        return None
    with open(path, "rb") as f:
        data = f.read()
    if not data or data[:4] == b"PK\x03\x04":
        return None
    return decode_tracks(data, caps)
