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

Examples
--------
The distance of a hand's keypoints to a table leg, the paper's ``d_t = min(dis(l_{p1,p2}, h_t))``:

>>> import numpy as np
>>> hand = np.array([[[0.0, 0.10, 0.0], [0.0, 0.04, 0.0]]])  # one frame, two keypoints
>>> leg = np.array([[[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]]])  # one frame, the leg's two end points
>>> print(np.round(points_shape(hand, "segment", leg), 3))
[0.04]
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "point_segment",
    "point_rectangle",
    "segment_segment",
    "segment_rectangle",
    "rectangle_rectangle",
    "points_shape",
    "shape_shape",
    "points_points",
]

_EPS = 1e-12


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _clip(x: np.ndarray | float, lo: np.ndarray | float, hi: np.ndarray | float) -> np.ndarray:
    # np.clip's result for floats (NaN kept), without its Python-level dispatch: these run on a few
    # frames per call in the online parser, where call overhead dominates
    return np.minimum(np.maximum(x, lo), hi)


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points to line segments.

    The distance from ``p`` to the closest point ``a + u (b - a)`` of the segment, where ``u`` is the
    parameter of ``p``'s projection on the line, clamped to ``[0, 1]``.

    Parameters
    ----------
    p : ndarray, shape (..., 3)
        The points.
    a, b : ndarray, shape (..., 3)
        The segments' end points; broadcast against ``p``. ``a == b`` is a point.

    Returns
    -------
    ndarray, shape (...)
        The distances (the broadcast shape of the inputs without the coordinate axis).

    Notes
    -----
    O(size of the broadcast batch). The closest point on a segment is Ericson, *Real-Time Collision
    Detection* (2005), section 5.1.2. Paper III.A, Figure 2: a table leg is the segment between
    its end points.

    Examples
    --------
    >>> import numpy as np
    >>> a, b = np.array([0.0, 0, 0]), np.array([2.0, 0, 0])
    >>> p = np.array([[1.0, 2, 0], [4, 0, 0], [0, 0, 0]])  # above the middle, beyond b, at a
    >>> print(np.round(point_segment(p, a, b), 3))
    [2. 2. 0.]
    """
    ab = b - a
    denom = np.maximum(_dot(ab, ab), _EPS)
    u = _clip(_dot(p - a, ab) / denom, 0.0, 1.0)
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
    """Distance from points to filled rectangles.

    In the rectangle's orthonormal frame (origin at corner 0, axes along its two edges), the closest
    point has the coordinates of ``p``'s projection clamped to ``[0, length]`` along each axis.

    Parameters
    ----------
    p : ndarray, shape (..., 3)
        The points.
    rect : ndarray, shape (..., 4, 3)
        The rectangles' corners in order (see the module docstring for noisy corners); broadcast
        against ``p``.

    Returns
    -------
    ndarray, shape (...)
        The distances; 0 for a point on the rectangle.

    Notes
    -----
    O(size of the broadcast batch). Ericson, *Real-Time Collision Detection* (2005), section 5.1.4
    (closest point on a 3D rectangle). Paper III.A: flat objects (table top, platform) are rectangles.

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> p = np.array([[0.5, 0.5, 2], [2, 0.5, 0], [2, 2, 0]])  # above, beside an edge, off a corner
    >>> print(np.round(point_rectangle(p, square), 3))
    [2.    1.    1.414]
    """
    o, ua, ub, la, lb = _frame(rect)
    d = p - o
    su = _clip(_dot(d, ua), 0, la)
    sv = _clip(_dot(d, ub), 0, lb)
    q = o + su[..., None] * ua + sv[..., None] * ub
    return _norm(p - q)


def segment_segment(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distance between two line segments.

    The minimum of ``|a0 + s (a1 - a0) - b0 - t (b1 - b0)|`` over ``s, t`` in ``[0, 1]``: the
    unconstrained closest points of the two lines, then clamped to the segments one parameter at a
    time.

    Parameters
    ----------
    a0, a1 : ndarray, shape (..., 3)
        End points of the first segments.
    b0, b1 : ndarray, shape (..., 3)
        End points of the second segments; all four broadcast together.

    Returns
    -------
    ndarray, shape (...)
        The distances; 0 where the segments meet.

    Notes
    -----
    O(size of the broadcast batch). Ericson, *Real-Time Collision Detection* (2005), section 5.1.9
    (``ClosestPtSegmentSegment``), vectorised with ``np.where`` in place of its branches; parallel
    segments and degenerate (point) segments included, as there.

    Examples
    --------
    >>> import numpy as np
    >>> a0, a1 = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    >>> b0 = np.array([[0.5, -1, 1], [2, 1, 0]])  # a crossing segment 1 above, a parallel one
    >>> b1 = np.array([[0.5, 1, 1], [3, 1, 0]])
    >>> print(np.round(segment_segment(a0, a1, b0, b1), 3))
    [1.    1.414]
    """
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    a_s, e_s = np.maximum(a, _EPS), np.maximum(e, _EPS)
    denom = a * e - b * b
    # Parallel segments (denom ~ 0): any s works; Ericson picks s = 0.
    s = np.where(denom > _EPS, _clip((b * f - c * e) / np.maximum(denom, _EPS), 0, 1), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0, _clip(-c / a_s, 0, 1), np.where(t > 1, _clip((b - c) / a_s, 0, 1), s))
    t = _clip(t, 0, 1)
    a_pt, e_pt = a <= _EPS, e <= _EPS
    s = np.where(a_pt, 0.0, np.where(e_pt, _clip(-c / a_s, 0, 1), s))
    t = np.where(e_pt, 0.0, np.where(a_pt, _clip(f / e_s, 0, 1), t))
    pa = a0 + s[..., None] * d1
    pb = b0 + t[..., None] * d2
    return _norm(pa - pb)


def segment_rectangle(a0: np.ndarray, a1: np.ndarray, rect: np.ndarray) -> np.ndarray:
    """Distance between line segments and filled rectangles.

    Zero when the segment pierces the rectangle; otherwise the minimum of the endpoint-rectangle and the
    segment-edge distances (the closest pair of a segment and a convex planar region lies on one of those).

    Parameters
    ----------
    a0, a1 : ndarray, shape (..., 3)
        The segments' end points.
    rect : ndarray, shape (..., 4, 3)
        The rectangles' corners in order; broadcast against the segments.

    Returns
    -------
    ndarray, shape (...)
        The distances.

    Notes
    -----
    O(size of the broadcast batch): one plane crossing test, 2 :func:`point_rectangle` and 4
    :func:`segment_segment` calls. Used for ``intouch(leg, top)`` (paper III.A, Table I).

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> a0 = np.array([[0.5, 0.5, -1], [0.5, 0.5, 1], [2, 0.5, 0]])  # through, above, beside
    >>> a1 = np.array([[0.5, 0.5, 1], [0.5, 0.5, 2], [3, 0.5, 0]])
    >>> print(np.round(segment_rectangle(a0, a1, square), 3))
    [0. 1. 1.]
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
    """Distance between two filled rectangles.

    The minimum of :func:`segment_rectangle` over each rectangle's 4 edges against the other
    rectangle: when they intersect, an edge of one meets the other; when they do not, a closest pair
    can be chosen with one point on an edge.

    Parameters
    ----------
    r1, r2 : ndarray, shape (..., 4, 3)
        The rectangles' corners in order; broadcast together.

    Returns
    -------
    ndarray, shape (...)
        The distances.

    Notes
    -----
    O(size of the broadcast batch): 8 :func:`segment_rectangle` calls.

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> float(np.round(rectangle_rectangle(square, square + [0, 0, 0.5]), 3))  # stacked
    0.5
    >>> wall = np.array([[0.5, 0, -0.5], [0.5, 0, 0.5], [0.5, 1, 0.5], [0.5, 1, -0.5]])
    >>> float(np.round(rectangle_rectangle(square, wall), 3))  # crossing
    0.0
    """
    best = np.minimum.reduce([segment_rectangle(a, b, r2) for a, b in _edges(r1)])
    return np.minimum(best, np.minimum.reduce([segment_rectangle(a, b, r1) for a, b in _edges(r2)]))


def points_shape(points: np.ndarray, shape: str, geom: np.ndarray) -> np.ndarray:
    """Distance from a set of points to one shape, per frame.

    ``d_t = min_k dis(geom_t, points_{t,k})``: the paper's hand-object distance, the minimum over the
    hand's keypoints of their distance to the object's segment or rectangle.

    Parameters
    ----------
    points : ndarray, shape (N, K, 3)
        K points per frame (the hand's keypoints); NaN where lost.
    shape : {"segment", "rectangle"}
        The kind of shape.
    geom : ndarray, shape (N, P, 3)
        The shape per frame: P = 2 end points of a segment or P = 4 corners of a rectangle.

    Returns
    -------
    ndarray, shape (N,)
        The distances. NaN points (a lost keypoint) are ignored; a frame with no valid point gives NaN.

    Raises
    ------
    ValueError
        If ``shape`` is neither ``"segment"`` nor ``"rectangle"``.

    Notes
    -----
    O(N * K). Paper III.A, ``d_t = min(dis(l_{p1,p2}, h_t))`` (Figure 2, Table I ``inhand``).

    Examples
    --------
    >>> import numpy as np
    >>> hand = np.array([[[0.0, 1, 0], [0, 0.5, 0]], [[np.nan] * 3] * 2])  # 2 frames; lost in the 2nd
    >>> leg = np.array([[[-1.0, 0, 0], [1, 0, 0]]] * 2)
    >>> print(points_shape(hand, "segment", leg))
    [0.5 nan]
    """
    if shape not in ("segment", "rectangle"):
        raise ValueError(f"unknown shape {shape!r}")
    return _blocked(_points_shape, points, shape, geom)


#: Frames per block of :func:`points_shape` and :func:`shape_shape`.
_BLOCK = 4096


def _blocked(f: Any, a: np.ndarray, key: Any, b: np.ndarray) -> np.ndarray:
    """``f(a, key, b)`` in blocks of :data:`_BLOCK` frames (the leading axis), concatenated: the
    temporaries (a dozen or more arrays per call) stay small and their memory is reused block after
    block instead of fresh pages for every operation; each frame's arithmetic is the same."""
    if a.shape[0] <= _BLOCK or a.ndim != b.ndim or a.shape[0] != b.shape[0]:  # small, or broadcast: at once
        return f(a, key, b)
    return np.concatenate([f(a[i:i + _BLOCK], key, b[i:i + _BLOCK]) for i in range(0, a.shape[0], _BLOCK)])


def _points_shape(points: np.ndarray, shape: str, geom: np.ndarray) -> np.ndarray:
    g = geom[:, None]
    d = point_segment(points, g[..., 0, :], g[..., 1, :]) if shape == "segment" else point_rectangle(points, g)
    d = np.where(np.isnan(d), np.inf, d)
    out = d.min(axis=-1)
    return np.where(np.isinf(out), np.nan, out)


def shape_shape(shape1: str, g1: np.ndarray, shape2: str, g2: np.ndarray) -> np.ndarray:
    """Distance between two shapes, per frame.

    Dispatches on the pair of kinds to :func:`segment_segment`, :func:`segment_rectangle` or
    :func:`rectangle_rectangle`.

    Parameters
    ----------
    shape1, shape2 : {"segment", "rectangle"}
        The kinds of the two shapes.
    g1, g2 : ndarray, shape (N, P, 3)
        The shapes per frame (P = 2 for a segment, 4 for a rectangle).

    Returns
    -------
    ndarray, shape (N,)
        The distances.

    Raises
    ------
    ValueError
        If a kind is neither ``"segment"`` nor ``"rectangle"``.

    Notes
    -----
    O(N). Paper III.A, Table I ``intouch(o1, o2)``: the minimum distance between the two objects.

    Examples
    --------
    >>> import numpy as np
    >>> leg = np.array([[[-1.0, 0, 0], [1, 0, 0]]])
    >>> top = np.array([[[0.0, 0, 0.25], [1, 0, 0.25], [1, 1, 0.25], [0, 1, 0.25]]])
    >>> print(shape_shape("segment", leg, "rectangle", top))
    [0.25]
    """
    if shape1 not in ("segment", "rectangle") or shape2 not in ("segment", "rectangle"):
        raise ValueError(f"unknown shapes {shape1!r}, {shape2!r}")
    return _blocked(_shape_shape, g1, (shape1, shape2), g2)


def _shape_shape(g1: np.ndarray, shapes: tuple[str, str], g2: np.ndarray) -> np.ndarray:
    if shapes == ("segment", "segment"):
        return segment_segment(g1[..., 0, :], g1[..., 1, :], g2[..., 0, :], g2[..., 1, :])
    if shapes == ("segment", "rectangle"):
        return segment_rectangle(g1[..., 0, :], g1[..., 1, :], g2)
    if shapes == ("rectangle", "segment"):
        return segment_rectangle(g2[..., 0, :], g2[..., 1, :], g1)
    return rectangle_rectangle(g1, g2)


def points_points(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Minimum distance between two point sets, per frame.

    ``min_{k, l} |p_{t,k} - q_{t,l}|`` over all pairs of valid points.

    Parameters
    ----------
    p : ndarray, shape (N, K, 3)
        The first point sets (one hand's keypoints); NaN where lost.
    q : ndarray, shape (N, L, 3)
        The second point sets.

    Returns
    -------
    ndarray, shape (N,)
        The distances; NaN for a frame where one of the sets has no valid point.

    Notes
    -----
    O(N * K * L). Paper III.A, Table I ``hand2hand``: the distance between two hands.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[[0.0, 1, 0], [0, 0.5, 0]], [[np.nan] * 3] * 2])
    >>> q = np.zeros((2, 1, 3))
    >>> print(points_points(p, q))
    [0.5 nan]
    """
    d = _norm(p[:, :, None, :] - q[:, None, :, :])
    d = np.where(np.isnan(d), np.inf, d).reshape(d.shape[0], -1)
    out = d.min(axis=-1)
    return np.where(np.isinf(out), np.nan, out)
