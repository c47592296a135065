"""Exact distances between points, line segments and rectangles, batched over frames.

The paper (section III.A, Figure 2) abstracts a table leg as a line segment and flat things (the table
top, the platform) as rectangles; the hand is a set of keypoints. Table I needs the minimum distance
between those primitives. Every function here takes arrays whose leading dimensions broadcast against
each other (typically ``(N,)`` frames, or ``(N, K)`` frames x keypoints) and ends in a coordinate axis of
size 3; rectangles are given by their 4 corners in order, ``(..., 4, 3)``. No sampling: the results
are exact up to floating point. A rectangle given by 4 (noisy) corners is the rectangle at corner 0
spanned by the edge to corner 1 and the part of the edge to corner 3 orthogonal to it (Gram-Schmidt),
so that it is a true rectangle whatever the noise.

Complexity: O(size of the broadcast batch) each, a constant number of vector operations.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``[a, b]``: clamp the projection parameter to [0, 1]."""
    ab = b - a
    denom = np.maximum(_dot(ab, ab), _EPS)
    u = np.clip(_dot(p - a, ab) / denom, 0.0, 1.0)
    return _norm(p - (a + u[..., None] * ab))


def _frame(rect: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(origin, unit e1, unit e2, length 1, length 2) of the Gram-Schmidt rectangle of 4 corners."""
    o = rect[..., 0, :]
    a = rect[..., 1, :] - o
    b = rect[..., 3, :] - o
    la = np.maximum(_norm(a), _EPS)
    ua = a / la[..., None]
    b = b - _dot(b, ua)[..., None] * ua
    lb = np.maximum(_norm(b), _EPS)
    return o, ua, b / lb[..., None], la, lb


def _corners(rect: np.ndarray) -> np.ndarray:
    o, ua, ub, la, lb = _frame(rect)
    ea, eb = ua * la[..., None], ub * lb[..., None]
    return np.stack([o, o + ea, o + ea + eb, o + eb], axis=-2)


def _plane_coords(p: np.ndarray, rect: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, foot): coordinates in [0, 1]^2 of p's projection on the rectangle's plane, and the foot."""
    o, ua, ub, la, lb = _frame(rect)
    d = p - o
    su, sv = _dot(d, ua), _dot(d, ub)
    foot = o + su[..., None] * ua + sv[..., None] * ub
    return su / la, sv / lb, foot


def _edges(rect: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    c = _corners(rect)
    return [(c[..., i, :], c[..., (i + 1) % 4, :]) for i in range(4)]


def point_rectangle(p: np.ndarray, rect: np.ndarray) -> np.ndarray:
    """Distance from points to filled rectangles: clamp the in-plane coordinates to the rectangle."""
    o, ua, ub, la, lb = _frame(rect)
    d = p - o
    su = np.clip(_dot(d, ua), 0, la)
    sv = np.clip(_dot(d, ub), 0, lb)
    q = o + su[..., None] * ua + sv[..., None] * ub
    return _norm(p - q)


def segment_segment(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distance between segments ``[a0, a1]`` and ``[b0, b1]`` (closest points with clamping).

    Ericson, Real-Time Collision Detection, 5.1.9, vectorised; degenerate (point) segments included.
    """
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    a_s, e_s = np.maximum(a, _EPS), np.maximum(e, _EPS)
    denom = a * e - b * b
    # Parallel segments (denom ~ 0): any s works; Ericson picks s = 0.
    s = np.where(denom > _EPS, np.clip((b * f - c * e) / np.maximum(denom, _EPS), 0, 1), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, np.clip(-c / a_s, 0, 1), np.where(t > 1, np.clip((b - c) / a_s, 0, 1), s))
    t = np.clip(t, 0, 1)
    a_pt, e_pt = a <= _EPS, e <= _EPS
    s = np.where(a_pt, 0.0, np.where(e_pt, np.clip(-c / a_s, 0, 1), s))
    t = np.where(e_pt, 0.0, np.where(a_pt, np.clip(f / e_s, 0, 1), t))
    pa = a0 + s[..., None] * d1
    pb = b0 + t[..., None] * d2
    return _norm(pa - pb)


def segment_rectangle(a0: np.ndarray, a1: np.ndarray, rect: np.ndarray) -> np.ndarray:
    """Distance between segments and filled rectangles.

    Zero when the segment pierces the rectangle; otherwise the minimum of the endpoint-rectangle and the
    segment-edge distances (the closest pair of a segment and a convex planar region lies on one of those).
    """
    o, ua, ub, _, _ = _frame(rect)
    n = np.cross(ua, ub)
    s0, s1 = _dot(a0 - o, n), _dot(a1 - o, n)
    crosses = (s0 * s1 < 0)
    frac = np.where(crosses, s0 / np.where(crosses, s0 - s1, 1.0), 0.0)
    q = a0 + frac[..., None] * (a1 - a0)
    u, v, _ = _plane_coords(q, rect)
    pierce = crosses & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    best = np.minimum(point_rectangle(a0, rect), point_rectangle(a1, rect))
    for e0, e1 in _edges(rect):
        best = np.minimum(best, segment_segment(a0, a1, e0, e1))
    return np.where(pierce, 0.0, best)


def rectangle_rectangle(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Distance between two filled rectangles: the minimum over each one's edges against the other."""
    best = np.minimum.reduce([segment_rectangle(a, b, r2) for a, b in _edges(r1)])
    return np.minimum(best, np.minimum.reduce([segment_rectangle(a, b, r1) for a, b in _edges(r2)]))


def points_shape(points: np.ndarray, shape: str, geom: np.ndarray) -> np.ndarray:
    """Distance from points ``(N, K, 3)`` to one shape per frame ``(N, P, 3)``, minimised over K -> ``(N,)``.

    NaN points (a lost keypoint) are ignored; a frame with no valid point gives NaN.
    """
    g = geom[:, None]
    if shape == "segment":
        d = point_segment(points, g[..., 0, :], g[..., 1, :])
    elif shape == "rectangle":
        d = point_rectangle(points, g)
    else:
        raise ValueError(f"unknown shape {shape!r}")
    d = np.where(np.isnan(d), np.inf, d)
    out = d.min(axis=-1)
    return np.where(np.isinf(out), np.nan, out)


def shape_shape(shape1: str, g1: np.ndarray, shape2: str, g2: np.ndarray) -> np.ndarray:
    """Distance between two shapes given per frame, ``(N, P, 3)`` each -> ``(N,)``."""
    if shape1 == "segment" and shape2 == "segment":
        return segment_segment(g1[..., 0, :], g1[..., 1, :], g2[..., 0, :], g2[..., 1, :])
    if shape1 == "segment" and shape2 == "rectangle":
        return segment_rectangle(g1[..., 0, :], g1[..., 1, :], g2)
    if shape1 == "rectangle" and shape2 == "segment":
        return segment_rectangle(g2[..., 0, :], g2[..., 1, :], g1)
    if shape1 == "rectangle" and shape2 == "rectangle":
        return rectangle_rectangle(g1, g2)
    raise ValueError(f"unknown shapes {shape1!r}, {shape2!r}")


def points_points(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Minimum distance between two point sets per frame, ``(N, K, 3)`` x ``(N, L, 3)`` -> ``(N,)``, NaN-aware."""
    d = _norm(p[:, :, None, :] - q[:, None, :, :])
    d = np.where(np.isnan(d), np.inf, d).reshape(d.shape[0], -1)
    out = d.min(axis=-1)
    return np.where(np.isinf(out), np.nan, out)
