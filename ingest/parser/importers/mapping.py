"""The mapping file of an importer: which marker, rigid body or keypoint is which hand or object.

A recording (motion capture, a bag, a vision pipeline's output) has named *streams*: rigid-body
poses (position and orientation per frame) and points (one marker or keypoint per frame). A
``mapping/1`` file (YAML or JSON) says which stream is which hand (its agent, side, keypoints) and
how each object's geometry follows from streams (a segment along a rigid body's axis, a rectangle
in its plane, two or four markers, a static pose, or a support plane under another object), plus
the units and the agents' roles. :func:`build_tracks` turns streams and a mapping into a validated
``tracks/1`` document; every name the mapping uses that the recording lacks is an error that names
it and lists what the recording has.

Lengths in the mapping (``length``, ``size``, ``margin``, ``extent``, ``positions``) are in the
recording's length unit.

Examples
--------
>>> import numpy as np
>>> t = np.arange(3) / 10
>>> streams = Streams(time=t, poses={"rod": np.tile([0, 0, 0.8, 0, 0, 0, 1.0], (3, 1))},
...                   points={"wrist_a": np.tile([0.0, 0.04, 0.8], (3, 1))})
>>> mapping = Mapping.model_validate({
...     "demo_id": "d1", "task": "t", "fps": 10, "agents": {"a": {"role": "main"}},
...     "hands": {"a.right": {"agent": "a", "side": "right", "source": "wrist_a"}},
...     "objects": {"rod": {"type": "rod", "role": "part", "shape": "segment", "source": "rod", "length": 0.4},
...                 "table": {"type": "table", "role": "support", "shape": "rectangle", "below": "rod"}}})
>>> tracks = build_tracks(streams, mapping)
>>> tracks.arrays.objects["rod"][0].tolist()
[[-0.2, 0.0, 0.8], [0.2, 0.0, 0.8]]
>>> build_tracks(streams, mapping.model_copy(update={"hands": {"a.right": mapping.hands["a.right"].model_copy(
...     update={"source": "wrist_b"})}}))
Traceback (most recent call last):
    ...
ingest.format_error.FormatError: hands.a.right.source: no rigid body or point 'wrist_b' in the recording; it has: rod, wrist_a
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ingest.formats import AgentInfo, FormatError, Tracks, parse_document

__all__ = ["Streams", "HandMap", "ObjectMap", "Mapping", "load_mapping", "parse_mapping", "rotate", "build_tracks"]

_AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


@dataclass
class Streams:
    """What an importer reads from a recording: named poses and points on one time base.

    Attributes
    ----------
    time : ndarray, shape (N,), optional
        Frame times in the recording's time unit; ``None``: frame i is at ``i / fps``.
    fps : float, optional
        The frame rate the file states.
    poses : dict of str to ndarray, shape (N, 7)
        Rigid bodies: ``x, y, z, qx, qy, qz, qw`` per frame, NaN where lost.
    points : dict of str to ndarray, shape (N, 3)
        Markers or keypoints, NaN where lost.
    length_unit, time_unit : str, optional
        The units the file states (a C3D file's ``POINT:UNITS``).
    source : str
        What was read, for the provenance (file names).
    """

    time: np.ndarray | None = None
    fps: float | None = None
    poses: dict[str, np.ndarray] = field(default_factory=dict)
    points: dict[str, np.ndarray] = field(default_factory=dict)
    length_unit: str | None = None
    time_unit: str | None = None
    source: str = ""

    @property
    def frames(self) -> int:
        """The number of frames (0 when there is no stream)."""
        for arr in (*self.poses.values(), *self.points.values()):
            return int(arr.shape[0])
        return 0 if self.time is None else int(self.time.size)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HandMap(_Strict):
    """One hand: its agent and side, and the stream of its wrist (and of further keypoints)."""

    agent: str = Field(min_length=1)
    side: Literal["left", "right"]
    source: str | None = Field(None, description="rigid body or point whose position is the wrist")
    keypoints: dict[str, str] | None = Field(
        None, description="keypoint name -> point stream, the wrist first (instead of source)")

    @model_validator(mode="after")
    def _one(self) -> HandMap:
        if (self.source is None) == (not self.keypoints):
            raise ValueError("give either source (the wrist) or keypoints (name -> stream, the wrist first)")
        return self


class ObjectMap(_Strict):
    """One object: type, role, shape, and where its geometry comes from (exactly one way)."""

    type: str = Field(min_length=1)
    role: Literal["part", "base", "support"]
    shape: Literal["segment", "rectangle"]
    source: str | None = Field(None, description="a rigid body: the segment or rectangle is centred on its pose")
    axis: Literal["x", "y", "z"] = Field("x", description="the segment's local axis (a rectangle's first edge)")
    length: float | None = Field(None, gt=0, description="segment length along axis")
    size: tuple[float, float] | None = Field(None, description="rectangle edges along axis and the next local axis")
    markers: list[str] | None = Field(None, description="2 (segment) or 4 (rectangle) point streams")
    positions: list[list[float]] | None = Field(None, description="a static pose: 2 or 4 points")
    below: str | None = Field(None, description="a support plane under this object's lowest point at rest")
    margin: float = Field(0.015, ge=0, description="with below: how far under that point")
    extent: float = Field(3.0, gt=0, description="with below: the side of the square plane")

    @model_validator(mode="after")
    def _one_way(self) -> ObjectMap:
        ways = [k for k in ("source", "markers", "positions", "below") if getattr(self, k) is not None]
        if len(ways) != 1:
            raise ValueError(f"give exactly one of source, markers, positions, below (got {ways or 'none'})")
        p = 2 if self.shape == "segment" else 4
        if self.source is not None and self.shape == "segment" and self.length is None:
            raise ValueError("a segment from a rigid body needs its length")
        if self.source is not None and self.shape == "rectangle" and self.size is None:
            raise ValueError("a rectangle from a rigid body needs its size")
        for key in ("markers", "positions"):
            v = getattr(self, key)
            if v is not None and len(v) != p:
                raise ValueError(f"a {self.shape} needs {p} {key}, got {len(v)}")
        if self.below is not None and self.shape != "rectangle":
            raise ValueError("below makes a rectangle (a support plane)")
        return self


class Mapping(_Strict):
    """``mapping/1``: how a recording's streams become a ``tracks/1`` document.

    Attributes
    ----------
    demo_id, task : str
    fps : float, optional
        The frame rate when the file does not state one (or states it wrong).
    length_unit, time_unit : str, optional
        Override what the file states; default metres and seconds.
    quaternion : {"xyzw", "wxyz"}
        The order of the pose streams' quaternions.
    agents, hands, objects
        As in ``tracks/1``, with the streams each comes from.
    """

    format: Literal["mapping/1"] = "mapping/1"
    demo_id: str = Field(min_length=1)
    task: str = Field(min_length=1)
    fps: float | None = Field(None, gt=0)
    length_unit: Literal["m", "cm", "mm"] | None = None
    time_unit: Literal["s", "ms"] | None = None
    quaternion: Literal["xyzw", "wxyz"] = "xyzw"
    agents: dict[str, AgentInfo] = Field(min_length=1)
    hands: dict[str, HandMap] = Field(min_length=1)
    objects: dict[str, ObjectMap] = Field(min_length=1)


def load_mapping(path: str | Path) -> Mapping:
    """Read and validate a mapping file (``.yaml``, ``.yml`` or ``.json``).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Mapping

    Raises
    ------
    ingest.formats.FormatError
        If the file cannot be read or parsed, or is not a valid mapping (``where`` is the path of the
        first error inside it).

    Examples
    --------
    >>> load_mapping("/nonexistent.yaml")
    Traceback (most recent call last):
        ...
    ingest.format_error.FormatError: cannot read mapping /nonexistent.yaml: ...
    """
    p = Path(path)
    try:
        text = p.read_text()
    except Exception as exc:  # noqa: BLE001 - unreadable: one error for the user
        raise FormatError("", f"cannot read mapping {p}: {exc}") from None
    return parse_mapping(text, p.name, str(p))


def parse_mapping(text: str | bytes, name: str, shown: str | None = None) -> Mapping:
    """Parse and validate a mapping file's text (YAML when ``name`` ends ``.yaml`` / ``.yml``, else JSON).

    Parameters
    ----------
    text : str or bytes
        The file's content.
    name : str
        Its file name (the format, and the name errors give).
    shown : str, optional
        What errors call the file when it cannot be parsed (default ``name``).

    Returns
    -------
    Mapping

    Raises
    ------
    ingest.formats.FormatError
        Not parsable, or not a valid mapping (``where`` is the path of the first error inside it).

    Examples
    --------
    >>> parse_mapping('{"format": "mapping/1", "demo_id": "d", "task": "t"}', "m.json")
    Traceback (most recent call last):
        ...
    ingest.format_error.FormatError: agents: mapping m.json: Field required
    """
    try:
        if name.endswith((".yaml", ".yml")):
            import yaml

            data = yaml.safe_load(text)
        else:
            data = json.loads(text)
    except Exception as exc:  # noqa: BLE001 - unparsable: one error for the user
        raise FormatError("", f"cannot read mapping {shown or name}: {exc}") from None
    try:
        return Mapping.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err.get("loc", ()))
        raise FormatError(where, f"mapping {name}: {err.get('msg', 'invalid')}") from None


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vector ``v`` (3,) rotated by unit quaternions ``q`` (N, 4) in ``x, y, z, w`` order: (N, 3).

    Examples
    --------
    >>> import numpy as np
    >>> rotate(np.array([[0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]]), np.array([1.0, 0, 0])).round(6).tolist()
    [[0.0, 1.0, 0.0]]
    """
    u, w = q[:, :3], q[:, 3:4]
    t = 2.0 * np.cross(u, v[None, :])
    return v[None, :] + w * t + np.cross(u, t)


def _stream(streams: Streams, name: str, where: str, want: str) -> np.ndarray:
    if want == "pose" and name in streams.poses:
        return streams.poses[name]
    if want == "point":
        if name in streams.points:
            return streams.points[name]
        if name in streams.poses:
            return streams.poses[name][:, :3]
    have = sorted(streams.poses) if want == "pose" else sorted({*streams.poses, *streams.points})
    kind = "rigid body" if want == "pose" else "rigid body or point"
    raise FormatError(where, f"no {kind} {name!r} in the recording; it has: {', '.join(have) or 'nothing'}")


def build_tracks(streams: Streams, mapping: Mapping, source: dict[str, str] | None = None) -> Tracks:
    """A recording's streams as a validated ``tracks/1`` document, as the mapping says.

    Parameters
    ----------
    streams : Streams
        From an importer's ``read``.
    mapping : Mapping
    source : dict of str to str, optional
        Recorded as the document's ``source`` (what :func:`ingest.parser.importers.convert` read).

    Returns
    -------
    ingest.formats.Tracks
        In metres and seconds (converted from the recording's units at validation).

    Raises
    ------
    ingest.formats.FormatError
        A stream the mapping names is missing (``where`` is the mapping's field, the reason lists the
        recording's streams), no frame rate is known, or the document is not valid or not plausible
        (:mod:`ingest.plausibility`).

    Notes
    -----
    O(N * (H + O)).
    """
    n = streams.frames
    fps = mapping.fps or streams.fps
    if streams.time is None and not fps:
        raise FormatError("fps", "the recording states no frame rate and has no time stamps: set fps in the mapping")
    time = streams.time if streams.time is not None else np.arange(n) / float(fps)  # type: ignore[arg-type]
    if not fps:
        fps = float(1.0 / np.median(np.diff(time)))

    def pose(name: str, where: str) -> tuple[np.ndarray, np.ndarray]:
        arr = _stream(streams, name, where, "pose")
        q = arr[:, 3:7] if mapping.quaternion == "xyzw" else arr[:, [4, 5, 6, 3]]
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        return arr[:, :3], q / np.where(norm > 0, norm, 1.0)

    hands: dict[str, dict] = {}
    for hid, h in mapping.hands.items():
        names = [h.source] if h.source is not None else list((h.keypoints or {}).values())
        labels = ["wrist"] if h.source is not None else list(h.keypoints or {})
        where = f"hands.{hid}.source" if h.source is not None else f"hands.{hid}.keypoints"
        pts = np.stack([_stream(streams, s, where, "point") for s in names], axis=1)  # (N, K, 3)
        hands[hid] = {"agent": h.agent, "side": h.side, "keypoints": labels, "positions": pts}
    objects: dict[str, dict] = {}
    for oid, o in mapping.objects.items():
        entry: dict = {"type": o.type, "role": o.role, "shape": o.shape}
        if o.source is not None:
            c, q = pose(o.source, f"objects.{oid}.source")
            a = rotate(q, _AXES[o.axis])
            if o.shape == "segment":
                geo = np.stack([c - 0.5 * o.length * a, c + 0.5 * o.length * a], axis=1)  # type: ignore[operator]
            else:
                b = rotate(q, _AXES["yzx"["xyz".index(o.axis)]])
                sa, sb = 0.5 * o.size[0], 0.5 * o.size[1]  # type: ignore[index]
                geo = np.stack([c - sa * a - sb * b, c + sa * a - sb * b, c + sa * a + sb * b, c - sa * a + sb * b], axis=1)
            entry["positions"] = geo
        elif o.markers is not None:
            entry["positions"] = np.stack([_stream(streams, m, f"objects.{oid}.markers", "point") for m in o.markers],
                                          axis=1)
        elif o.positions is not None:
            entry.update(static=True, positions=o.positions)
        objects[oid] = entry
    for oid, o in mapping.objects.items():  # planes under other objects, once those are built
        if o.below is None:
            continue
        if o.below not in objects or "positions" not in objects[o.below]:
            raise FormatError(f"objects.{oid}.below", f"no object {o.below!r} with a geometry in the mapping")
        geo = np.asarray(objects[o.below]["positions"], dtype=float)
        g = geo.reshape(-1, 3)
        if not np.isfinite(g).all(axis=1).any():
            raise FormatError(f"objects.{oid}.below", f"object {o.below!r} is never tracked")
        z = float(np.nanmin(g[:, 2])) - o.margin
        if geo.ndim == 3 and geo.shape[0] > 2:
            # The plane it rests on: its lowest point while at rest (carried, it may dip below the table's edge).
            low = np.nanmin(geo[:, :, 2], axis=1)
            step = np.linalg.norm(np.diff(np.nanmean(geo, axis=1), axis=0), axis=1) / np.maximum(np.diff(time), 1e-9)
            rest = np.r_[step, step[-1:]] < 0.05
            if rest.sum() >= 3:
                z = float(np.nanmin(low[rest])) - o.margin
        cx, cy = np.nanmean(g[:, 0]), np.nanmean(g[:, 1])
        e = 0.5 * o.extent
        objects[oid]["static"] = True
        objects[oid]["positions"] = [[cx - e, cy - e, z], [cx + e, cy - e, z], [cx + e, cy + e, z], [cx - e, cy + e, z]]
    for oid, entry in objects.items():
        arr = np.asarray(entry["positions"], dtype=float)
        if not entry.get("static") and not np.isfinite(arr).all():
            # An object lost for some frames keeps its last (or first) tracked pose there.
            flat = arr.reshape(arr.shape[0], -1)
            ok = np.isfinite(flat).all(axis=1)
            if not ok.any():
                raise FormatError(f"objects.{oid}", "the object is never tracked")
            idx = np.maximum.accumulate(np.where(ok, np.arange(ok.size), -1))
            idx = np.where(idx >= 0, idx, int(np.flatnonzero(ok)[0]))
            entry["positions"] = arr[idx]
    doc = {
        "format": "tracks/1", "demo_id": mapping.demo_id, "task": mapping.task, "fps": float(fps),
        "length_unit": mapping.length_unit or streams.length_unit or "m",
        "time_unit": mapping.time_unit or streams.time_unit or "s",
        "agents": {k: v.model_dump() for k, v in mapping.agents.items()},
        "time": np.asarray(time, dtype=float),
        "hands": hands, "objects": objects,
    }
    if source:
        doc["source"] = source
    out = parse_document(doc)
    assert isinstance(out, Tracks)
    return out
