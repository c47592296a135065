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

import hashlib
import io
import json
import math
import re
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, model_validator

#: The motions of the default (LACK) rule table; another rule table may add its own.
MOTIONS: tuple[str, ...] = ("idle", "grasp", "move", "handover", "screw", "hold")
ROLES: tuple[str, ...] = ("main", "assistant")
OBJECT_ROLES: tuple[str, ...] = ("part", "base", "support")
DEFAULT_MAX_BYTES = 200 * 1024 * 1024

Id = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.:\-]+$")]


class FormatError(ValueError):
    """Bad input: ``where`` is a JSON path into the document, ``reason`` says what is wrong.

    Parameters
    ----------
    where : str
        JSON path of the offending value (``hands.h1.positions[12]``); empty for the whole document.
    reason : str
        What is wrong, for a person to read.
    """

    def __init__(self, where: str, reason: str):
        self.where = where
        self.reason = reason
        super().__init__(f"{where}: {reason}" if where else reason)

    def as_dict(self) -> dict[str, str]:
        """``{"where", "reason"}``: the error body of a 4xx answer."""
        return {"where": self.where, "reason": self.reason}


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
    positions: list[list[list[float | None] | None] | None] = Field(
        description="N x K x 3 metres; null for a frame (or a keypoint) the tracker lost"
    )


class ObjectTrack(_Model):
    """One tracked object of ``tracks/1``: its type, its role in the rule table, its shape and pose per frame."""

    type: Id = Field(description="object type, e.g. table_leg")
    role: Literal["part", "base", "support"]
    shape: Literal["segment", "rectangle"]
    static: bool = Field(False, description="positions is one pose (P x 3) for all frames")
    positions: list[Any] = Field(description="N x P x 3, or P x 3 when static; P = 2 or 4")


class ObjectInfo(_Model):
    """An object a ``segments/1`` document refers to: its type and role."""

    type: Id
    role: Literal["part", "base", "support"]


class HandInfo(_Model):
    """A hand a ``segments/1`` document refers to: whose it is and which side."""

    agent: Id
    side: Literal["left", "right"]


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


def _hand_array(positions: list, n_kp: int, where: str) -> np.ndarray:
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


class Tracks(_Model):
    """``tracks/1``: 3D tracks of both people's hands and of the objects."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    format: Literal["tracks/1"]
    demo_id: Id
    task: Id
    fps: float = Field(gt=0, le=10000)
    units: Literal["m"] = "m"
    agents: dict[Id, AgentInfo] = Field(min_length=1)
    time: list[float] = Field(min_length=2, description="seconds, strictly increasing")
    hands: dict[Id, HandTrack] = Field(min_length=1)
    objects: dict[Id, ObjectTrack] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> Tracks:
        self._arrays = _build_arrays(self)
        return self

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


def _build_arrays(doc: Tracks) -> TrackArrays:
    t = np.asarray(doc.time, dtype=float)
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
        objects[oid] = np.broadcast_to(arr, (n, p, 3)) if o.static else arr
    return TrackArrays(time=t, hands=hands, objects=objects, keypoints={k: h.keypoints for k, h in doc.hands.items()})


class Segment(_Model):
    """One segment of ``segments/1``: one hand doing one motion on one object from start to end."""

    agent: Id
    hand: Id
    motion: Id = Field(description="a motion of the rule table: idle, grasp, move, handover, screw, hold")
    object: Id | None = Field(None, description="the object acted on; null for idle")
    start: float = Field(ge=0, description="seconds from the start of the demonstration")
    end: float = Field(description="seconds; a frame at t belongs to the segment when start <= t < end")
    target: Id | None = Field(None, description="for a screw: the base it is screwed into")


class Segments(_Model):
    """``segments/1``: one segment per hand and action."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    format: Literal["segments/1"]
    demo_id: Id
    task: Id
    agents: dict[Id, AgentInfo] = Field(min_length=1)
    segments: list[Segment] = Field(min_length=1)
    hands: dict[Id, HandInfo] | None = Field(None, description="optional; hand ids are checked against it")
    objects: dict[Id, ObjectInfo] | None = Field(None, description="optional; types and roles of objects")
    parser: dict[str, Any] | None = Field(
        None, description="set by the parser: its version, the settings and rule table used, and the per-hand "
        "contact distances it calibrated from the recording")

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> Segments:
        # A task with its own rule table validates against its motions (context={"motions": [...]}).
        known = tuple((info.context or {}).get("motions") or MOTIONS)
        motions = set(known)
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
        return self

    def object_catalogue(self) -> dict[str, ObjectInfo]:
        """Objects with type and role: given, or inferred from the id (``table_leg1`` -> ``table_leg``).

        Returns
        -------
        dict of str to ObjectInfo
            Every object the segments act on or target (all of ``objects`` when it is given).
        """
        if self.objects is not None:
            return dict(self.objects)
        out: dict[str, ObjectInfo] = {}
        for s in self.segments:
            for ref in (s.object, s.target):
                if ref and ref not in out:
                    out[ref] = infer_object(ref)
        return out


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
    return FormatError(where, err.get("msg", "invalid"))


def parse_document(doc: Any, motions: tuple[str, ...] | None = None) -> Demonstration:
    """Validate a decoded JSON document as tracks/1 or segments/1 (by its ``format`` tag).

    Parameters
    ----------
    doc : Any
        The decoded JSON.
    motions : tuple of str, optional
        The motion names of the task's rule table (default: the LACK table's).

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
    try:
        return model.model_validate(doc, context={"motions": motions} if motions else None)
    except FormatError:
        raise
    except ValidationError as exc:
        raise _first_error(exc) from None
    except ValueError as exc:  # numpy conversion of pathological input
        raise FormatError("", str(exc)) from None


def _reject_constant(name: str) -> float:
    raise FormatError("", f"{name} is not a number JSON allows; use null where the tracker lost a hand")


def parse_bytes(data: bytes, filename: str = "", max_bytes: int = DEFAULT_MAX_BYTES) -> Demonstration:
    """Decode and validate raw upload bytes: JSON, or ``.npz`` (by name or by its zip magic).

    Parameters
    ----------
    data : bytes
        The upload.
    filename : str, optional
        Its name; ``.npz`` selects the npz reader.
    max_bytes : int, optional
        Largest upload accepted.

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
    if filename.endswith(".npz") or data[:4] == b"PK\x03\x04":
        return parse_npz(data)
    try:
        doc = json.loads(data, parse_constant=_reject_constant)
    except FormatError:
        raise
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError("", f"malformed JSON: {exc}") from None
    return parse_document(doc)


def parse_file(path: str, max_bytes: int = DEFAULT_MAX_BYTES) -> Demonstration:
    """:func:`parse_bytes` of a file, checking its size before reading it.

    Parameters
    ----------
    path : str
        The file (``.json`` or ``.npz``).
    max_bytes : int, optional
        Largest file accepted.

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
        return parse_bytes(f.read(), filename=path, max_bytes=max_bytes)


def parse_npz(data: bytes) -> Tracks:
    """Decode and validate ``.npz`` tracks: header JSON + arrays; NaN in hand arrays means lost.

    Parameters
    ----------
    data : bytes
        The npz file's bytes.

    Returns
    -------
    Tracks
        The validated model.

    Raises
    ------
    FormatError
        Unreadable, an array missing, an infinite coordinate, not tracks/1, or invalid.
    """
    try:
        z = np.load(io.BytesIO(data), allow_pickle=False)
        header = json.loads(str(z["header"]))
        arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # noqa: BLE001 - any decoding failure is a bad upload
        raise FormatError("", f"unreadable .npz: {exc}") from None
    if not isinstance(header, dict):
        raise FormatError("header", "the npz header must be a JSON object")
    doc = dict(header)
    doc["time"] = arrays.get("time", np.zeros(0)).tolist()
    for group in ("hands", "objects"):
        entries = doc.get(group)
        if not isinstance(entries, dict):
            raise FormatError(group, "missing from the npz header")
        for key, entry in entries.items():
            name = f"{group}/{key}"
            if name not in arrays:
                raise FormatError(f"{group}.{key}.positions", f"array {name!r} is missing from the npz")
            arr = np.asarray(arrays[name], dtype=float)
            if group == "hands" and np.isinf(arr).any():
                raise FormatError(f"{group}.{key}.positions", "infinite coordinate")
            nested = arr.tolist()
            if group == "hands":
                nested = [[[None if math.isnan(c) else c for c in kp] for kp in fr] for fr in nested]
            entry["positions"] = nested
    result = parse_document(doc)
    if not isinstance(result, Tracks):
        raise FormatError("format", "an .npz upload must be tracks/1")
    return result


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
    header = doc.model_dump(mode="json")
    a = doc.arrays
    out: dict[str, np.ndarray] = {"time": a.time}
    for hid in header["hands"]:
        header["hands"][hid].pop("positions")
        out[f"hands/{hid}"] = a.hands[hid]
    for oid, o in doc.objects.items():
        header["objects"][oid].pop("positions")
        out[f"objects/{oid}"] = np.asarray(o.positions, dtype=float)
    header.pop("time")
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
    canon = json.dumps(doc.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()


def json_schemas() -> dict[str, dict]:
    """The JSON Schema of each format, for ``schemas/*.schema.json``.

    Returns
    -------
    dict of str to dict
        ``"tracks-1"`` and ``"segments-1"`` -> the pydantic models' JSON Schemas.
    """
    return {"tracks-1": Tracks.model_json_schema(), "segments-1": Segments.model_json_schema()}
