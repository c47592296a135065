"""Wrist trajectories of action occurrences in the frame of the manipulated object (paper section III.C.2).

The semantic model gives every action primitive a trajectory a robot can replay. We take the acting
hand's wrist (the first keypoint of its track) over the occurrence's interval and express it in the
frame of the object the occurrence acts on, frame by frame (the object may move):

- **segment** (2 end points ``p0, p1``, e.g. a table leg): origin at the centre ``(p0 + p1) / 2``,
  x along the segment ``p1 - p0``, z the world up ``(0, 0, 1)`` orthogonalised against x (world y when
  the segment is vertical), y = z x x;
- **rectangle** (4 corners ``c0..c3`` in order, e.g. the table top): origin at the centre (mean of
  the corners), x along the first edge ``c1 - c0``, z the normal ``x x (c3 - c0)`` (right-handed in the
  corner order), y = z x x.

For the primitive, each occurrence's path is time-normalised (``s = (t - start) / (end - start)``)
and resampled to ``N_SAMPLES`` points by linear interpolation over the frames where the tracker saw
the hand; the primitive keeps the mean and standard deviation over its occurrences.

The *acting hand* of an occurrence with several hands (a two-handed hold, a handover) is the one
with the most tracked wrist frames in the interval; ties go to the first hand in sorted order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ingest.formats import Tracks
from ingest.semantic.occurrences import Occurrence

N_SAMPLES = 50
WORLD_UP = np.array([0.0, 0.0, 1.0])


@dataclass
class RawTrajectory:
    """One occurrence's wrist path in its object's frame: ``t`` (n,) seconds, ``xyz`` (n, 3), NaN where lost."""

    occurrence: str
    hand: str
    object: str
    t: np.ndarray
    xyz: np.ndarray

    def as_array(self) -> np.ndarray:
        """(n, 4) columns t, x, y, z: the form kept in the array store."""
        return np.column_stack([self.t, self.xyz])


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def object_frames(points: np.ndarray, shape: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame object frames: ``points`` (N, P, 3) -> origins (N, 3), rotations (N, 3, 3).

    Row ``i`` of each rotation is axis ``i`` (x, y, z) in world coordinates, so ``R @ (p - o)`` maps a
    world point into the object frame. O(N).
    """
    pts = np.asarray(points, dtype=float)
    origin = pts.mean(axis=1)
    if shape == "segment":
        x = _unit(pts[:, 1] - pts[:, 0])
        up = np.broadcast_to(WORLD_UP, x.shape)
        # A vertical segment has no defined "up" orthogonal to it: fall back on world y.
        vertical = np.abs((x * up).sum(axis=1)) > 0.999
        up = np.where(vertical[:, None], np.array([0.0, 1.0, 0.0]), up)
        z = _unit(up - (up * x).sum(axis=1, keepdims=True) * x)
    elif shape == "rectangle":
        x = _unit(pts[:, 1] - pts[:, 0])
        z = _unit(np.cross(x, pts[:, 3] - pts[:, 0]))
    else:
        raise ValueError(f"unknown object shape {shape!r}")
    y = np.cross(z, x)
    return origin, np.stack([x, y, z], axis=1)


def to_object_frame(xyz: np.ndarray, origin: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World points (n, 3) -> object frame, frame by frame (origin (n, 3), rot (n, 3, 3)). O(n)."""
    return np.einsum("nij,nj->ni", rot, xyz - origin)


def _acting_hand(wrists: dict[str, np.ndarray], sel: np.ndarray, hands: list[str]) -> str | None:
    best, best_n = None, 0
    for h in sorted(hands):
        if h not in wrists:
            continue
        n = int(np.isfinite(wrists[h][sel]).all(axis=1).sum())
        if n > best_n:
            best, best_n = h, n
    return best


def occurrence_trajectories(tracks: Tracks, occurrences: list[Occurrence]) -> dict[str, RawTrajectory]:
    """The raw wrist path of each occurrence in its object's frame. O(N) per occurrence for N frames.

    Occurrences whose object has no track, or whose hands were never tracked in the interval, have none.
    """
    a = tracks.arrays
    wrists = {h: arr[:, 0, :] for h, arr in a.hands.items()}
    frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    out: dict[str, RawTrajectory] = {}
    for occ in occurrences:
        obj = tracks.objects.get(occ.object)
        if obj is None:
            continue
        sel = (a.time >= occ.start) & (a.time < occ.end)
        hand = _acting_hand(wrists, sel, occ.hands)
        if hand is None:
            continue
        if occ.object not in frames:
            frames[occ.object] = object_frames(a.objects[occ.object], obj.shape)
        origin, rot = frames[occ.object]
        xyz = to_object_frame(wrists[hand][sel], origin[sel], rot[sel])
        out[occ.id] = RawTrajectory(occ.id, hand, occ.object, a.time[sel].copy(), xyz)
    return out


def resample(t: np.ndarray, xyz: np.ndarray, n: int = N_SAMPLES) -> np.ndarray | None:
    """Time-normalise a path and resample it to ``n`` points, interpolating over lost (NaN) frames. O(len + n).

    None when fewer than two frames were tracked.
    """
    ok = np.isfinite(xyz).all(axis=1)
    if ok.sum() < 2:
        return None
    tt, pp = t[ok], xyz[ok]
    s = (tt - t[0]) / max(t[-1] - t[0], 1e-12)
    grid = np.linspace(0.0, 1.0, n)
    return np.column_stack([np.interp(grid, s, pp[:, k]) for k in range(3)])


def mean_and_std(paths: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """Pointwise mean and standard deviation of equally resampled paths (each (n, 3)). O(k n)."""
    if not paths:
        return None
    stack = np.stack(paths)
    return stack.mean(axis=0), stack.std(axis=0)
