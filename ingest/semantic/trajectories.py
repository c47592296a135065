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
from ingest.semantic.running_stats import ExactMoments

__all__ = [
    "N_SAMPLES",
    "WORLD_UP",
    "RawTrajectory",
    "object_frames",
    "to_object_frame",
    "occurrence_trajectories",
    "resample",
    "mean_and_std",
]

#: Points per resampled path.
N_SAMPLES = 50
#: The world's up direction (tracks/1 is z-up).
WORLD_UP = np.array([0.0, 0.0, 1.0])


@dataclass
class RawTrajectory:
    """One occurrence's wrist path in its object's frame.

    Attributes
    ----------
    occurrence : str
        The occurrence id.
    hand : str
        The acting hand.
    object : str
        The object whose frame ``xyz`` is in.
    t : numpy.ndarray
        (n,) seconds, the frames in the occurrence's interval.
    xyz : numpy.ndarray
        (n, 3) metres in the object frame, NaN where the tracker lost the hand.
    """

    occurrence: str
    hand: str
    object: str
    t: np.ndarray
    xyz: np.ndarray

    def as_array(self) -> np.ndarray:
        """(n, 4) columns t, x, y, z: the form kept in the array store.

        Examples
        --------
        >>> raw = RawTrajectory("o0", "h1", "table_leg1", np.array([0.0, 0.5]), np.array([[0.0, 0, 0], [0.5, 0, 0]]))
        >>> raw.as_array().tolist()
        [[0.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0]]
        """
        return np.column_stack([self.t, self.xyz])


def _unit(v: np.ndarray) -> np.ndarray:
    """Rows scaled to length 1; zero rows stay zero."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def object_frames(points: np.ndarray, shape: str) -> tuple[np.ndarray, np.ndarray]:
    """The object's frame in every frame of a track: origin and rotation.

    For a ``segment`` (end points p0, p1): origin at the centre, x along ``p1 - p0``, z the world
    up orthogonalised against x (world y when the segment is within about 2.6 degrees of vertical),
    y = z x x. For a ``rectangle`` (corners c0..c3 in order): origin at the centre, x along
    ``c1 - c0``, z the normal ``x x (c3 - c0)``, y = z x x.

    Parameters
    ----------
    points : numpy.ndarray
        (N, P, 3) object points per frame, P = 2 for a segment, 4 for a rectangle.
    shape : {"segment", "rectangle"}
        The object's shape (``tracks/1`` ``objects.<id>.shape``).

    Returns
    -------
    origins : numpy.ndarray
        (N, 3).
    rotations : numpy.ndarray
        (N, 3, 3); row ``i`` is axis ``i`` (x, y, z) in world coordinates, so ``R @ (p - o)``
        maps a world point into the object frame.

    Raises
    ------
    ValueError
        For an unknown ``shape``.

    Notes
    -----
    O(N). Section III.C.2 of the paper gives primitives trajectories but no frame; this one is
    ours (see the module docstring). For a rectangle whose corners are not planar or not in
    order, x and z need not be orthogonal.

    Examples
    --------
    >>> origin, rot = object_frames(np.array([[[0, 0, 0], [2, 0, 0]]]), "segment")
    >>> origin.tolist(), rot.astype(int).tolist()
    ([[1.0, 0.0, 0.0]], [[[1, 0, 0], [0, 1, 0], [0, 0, 1]]])
    >>> origin, rot = object_frames(np.array([[[0, 0, 0], [0, 0, 1]]]), "segment")  # vertical
    >>> rot.astype(int).tolist()
    [[[0, 0, 1], [1, 0, 0], [0, 1, 0]]]
    >>> origin, rot = object_frames(np.array([[[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]]]), "rectangle")
    >>> origin.tolist(), rot.astype(int).tolist()
    ([[1.0, 0.5, 0.0]], [[[1, 0, 0], [0, 1, 0], [0, 0, 1]]])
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
    """World points expressed in a moving object frame, frame by frame: ``rot[k] @ (xyz[k] - origin[k])``.

    Parameters
    ----------
    xyz : numpy.ndarray
        (n, 3) world points.
    origin : numpy.ndarray
        (n, 3) frame origins.
    rot : numpy.ndarray
        (n, 3, 3) rotations as returned by :func:`object_frames`.

    Returns
    -------
    numpy.ndarray
        (n, 3); NaN rows stay NaN.

    Notes
    -----
    O(n).

    Examples
    --------
    >>> to_object_frame(np.array([[1.0, 1, 0]]), np.array([[1.0, 0, 0]]), np.eye(3)[None]).tolist()
    [[0.0, 1.0, 0.0]]
    """
    return np.einsum("nij,nj->ni", rot, xyz - origin)


def _acting_hand(wrists: dict[str, np.ndarray], sel: np.ndarray, hands: list[str]) -> str | None:
    """The hand with the most tracked wrist frames in ``sel`` (first in sorted order on a tie)."""
    best, best_n = None, 0
    for h in sorted(hands):
        if h not in wrists:
            continue
        n = int(np.isfinite(wrists[h][sel]).all(axis=1).sum())
        if n > best_n:
            best, best_n = h, n
    return best


def occurrence_trajectories(tracks: Tracks, occurrences: list[Occurrence]) -> dict[str, RawTrajectory]:
    """The raw wrist path of each occurrence in the frame of the object it acts on.

    The acting hand's wrist (first keypoint) over the frames with ``start <= t < end``, in the
    object's frame at each of those frames (:func:`object_frames`, :func:`to_object_frame`).

    Parameters
    ----------
    tracks : Tracks
        The ``tracks/1`` demonstration the occurrences come from.
    occurrences : list of Occurrence
        Its occurrences (hands and objects refer to ``tracks``).

    Returns
    -------
    dict of str to RawTrajectory
        By occurrence id. Occurrences whose object has no track, or whose hands were never tracked
        in the interval, have none.

    Notes
    -----
    O(N) per occurrence for N frames; each object's frames are computed once.

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> from ingest.semantic.occurrences import Occurrence
    >>> tracks = parse_document({"format": "tracks/1", "demo_id": "d1", "task": "lack", "fps": 2,
    ...     "agents": {"m": {"role": "main"}}, "time": [0, 0.5, 1.0, 1.5],
    ...     "hands": {"h1": {"agent": "m", "side": "right", "keypoints": ["wrist"],
    ...                      "positions": [[[1, 0, 0]], [[1.5, 0, 0]], None, [[2.5, 0, 0]]]}},
    ...     "objects": {"table_leg1": {"type": "table_leg", "role": "part", "shape": "segment",
    ...                                "static": True, "positions": [[0, 0, 0], [2, 0, 0]]}}})
    >>> occ = Occurrence("o0", "main", "move", "table_leg1", 0.0, 1.5, ["m"], ["h1"])
    >>> raw = occurrence_trajectories(tracks, [occ])["o0"]
    >>> raw.hand, raw.t.tolist(), raw.xyz.tolist()
    ('h1', [0.0, 0.5, 1.0], [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [nan, nan, nan]])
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
    """Time-normalise a path and resample it to ``n`` points, interpolating over lost (NaN) frames.

    ``s = (t - t[0]) / (t[-1] - t[0])`` maps the path onto [0, 1]; each coordinate is linearly
    interpolated at ``n`` evenly spaced values of s from the tracked frames only.

    Parameters
    ----------
    t : numpy.ndarray
        (k,) seconds, increasing.
    xyz : numpy.ndarray
        (k, 3), NaN where lost.
    n : int, default N_SAMPLES
        Number of points.

    Returns
    -------
    numpy.ndarray or None
        (n, 3), or None when fewer than two frames were tracked.

    Notes
    -----
    O(k + n). Before the first and after the last tracked frame the nearest tracked point is
    held (``numpy.interp``), since s is normalised over all frames, tracked or not.

    Examples
    --------
    >>> t = np.array([0.0, 0.5, 1.0])
    >>> xyz = np.array([[0.0, 0, 0], [0.5, 0, 0], [np.nan, np.nan, np.nan]])
    >>> resample(t, xyz, n=5)[:, 0].tolist()
    [0.0, 0.25, 0.5, 0.5, 0.5]
    >>> print(resample(t[:2], xyz[1:]))
    None
    """
    ok = np.isfinite(xyz).all(axis=1)
    if ok.sum() < 2:
        return None
    tt, pp = t[ok], xyz[ok]
    s = (tt - t[0]) / max(t[-1] - t[0], 1e-12)
    grid = np.linspace(0.0, 1.0, n)
    return np.column_stack([np.interp(grid, s, pp[:, k]) for k in range(3)])


def mean_and_std(paths: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """Pointwise mean and standard deviation of equally resampled paths.

    The representative trajectory of a primitive (section III.C.2): the paths of its
    occurrences, each resampled by :func:`resample`, averaged point by point.

    Parameters
    ----------
    paths : list of numpy.ndarray
        k arrays of the same shape (n, 3).

    Returns
    -------
    tuple of numpy.ndarray or None
        (mean, std), each (n, 3) (population std, ``ddof=0``); None for no paths.

    Raises
    ------
    ValueError
        If the paths differ in shape.

    Notes
    -----
    O(k n) exact integer sums (:class:`~ingest.semantic.running_stats.ExactMoments`): the
    correctly rounded mean and variance, the same numbers as the skill library's running sums
    reach after any sequence of uploads, replaces and deletes.

    Examples
    --------
    >>> mean, std = mean_and_std([np.zeros((2, 3)), np.ones((2, 3))])
    >>> mean.tolist(), std.tolist()
    ([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]], [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]])
    """
    if not paths:
        return None
    stack = np.stack(paths)
    sums = ExactMoments(stack.shape[1:])
    sums.add(stack)
    return sums.mean(), sums.std()
