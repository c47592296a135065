"""Exact distances against dense sampling of the same shapes."""

from __future__ import annotations

import numpy as np
import pytest

from ingest.parser import geometry


def _sample_segment(a: np.ndarray, b: np.ndarray, k: int = 400) -> np.ndarray:
    u = np.linspace(0, 1, k)[:, None]
    return a + u * (b - a)


def _sample_rect(r: np.ndarray, k: int = 120) -> np.ndarray:
    u, v = np.meshgrid(np.linspace(0, 1, k), np.linspace(0, 1, k))
    return r[0] + u.reshape(-1, 1) * (r[1] - r[0]) + v.reshape(-1, 1) * (r[3] - r[0])


def _rect(rng: np.random.Generator) -> np.ndarray:
    o = rng.normal(0, 0.3, 3)
    e1 = rng.normal(0, 0.3, 3)
    e2 = np.cross(e1, rng.normal(0, 1, 3))
    e2 *= rng.uniform(0.1, 0.5) / np.linalg.norm(e2)
    return np.stack([o, o + e1, o + e1 + e2, o + e2])


@pytest.mark.parametrize("seed", range(20))
def test_against_sampling(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = rng.normal(0, 0.4, 3)
    a0, a1, b0, b1 = rng.normal(0, 0.4, (4, 3))
    r, r2 = _rect(rng), _rect(rng)
    sa, sb, sr = _sample_segment(a0, a1), _sample_segment(b0, b1), _sample_rect(r)
    tol = 0.02
    exact = {
        "ps": float(geometry.point_segment(p, a0, a1)),
        "pr": float(geometry.point_rectangle(p, r)),
        "ss": float(geometry.segment_segment(a0, a1, b0, b1)),
        "sr": float(geometry.segment_rectangle(a0, a1, r)),
        "rr": float(geometry.rectangle_rectangle(r, r2)),
    }
    sampled = {
        "ps": np.linalg.norm(sa - p, axis=1).min(),
        "pr": np.linalg.norm(sr - p, axis=1).min(),
        "ss": np.linalg.norm(sa[:, None] - sb[None], axis=2).min(),
        "sr": np.linalg.norm(sa[::4, None] - sr[None, ::3], axis=2).min(),
        "rr": np.linalg.norm(_sample_rect(r, 40)[:, None] - _sample_rect(r2, 40)[None], axis=2).min(),
    }
    for key, value in exact.items():
        # exact distance is never above a sampled one, and sampling gets within its spacing
        assert value <= sampled[key] + 1e-9, key
        assert sampled[key] - value < tol * (1 + 3 * (key in ("sr", "rr"))), key


def test_known_cases_and_batching() -> None:
    r = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    # a segment piercing the rectangle, one above it, parallel segments, a degenerate segment
    assert geometry.segment_rectangle(np.array([0.5, 0.5, -1]), np.array([0.5, 0.5, 1]), r) == 0
    assert geometry.segment_rectangle(np.array([0.5, 0.5, 0.2]), np.array([0.6, 0.5, 0.9]), r) == pytest.approx(0.2)
    assert geometry.segment_segment(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.5, 0.3, 0]), np.array([2.0, 0.3, 0])) == pytest.approx(0.3)
    p = np.zeros(3)
    assert geometry.segment_segment(p, p, np.array([1.0, -1, 0]), np.array([1.0, 1, 0])) == pytest.approx(1.0)
    assert geometry.point_rectangle(np.array([2.0, 0.5, 0.0]), r) == pytest.approx(1.0)
    # batched over frames and keypoints
    pts = np.random.default_rng(0).normal(0, 1, (7, 5, 3))
    geoms = np.broadcast_to(r, (7, 4, 3))
    d = geometry.points_shape(pts, "rectangle", geoms)
    loop = [min(float(geometry.point_rectangle(q, r)) for q in frame) for frame in pts]
    assert np.allclose(d, loop)
    pts[2] = np.nan
    assert np.isnan(geometry.points_shape(pts, "rectangle", geoms)[2])


def test_blocks_of_frames_give_the_same_bits() -> None:
    """points_shape and shape_shape work in blocks of frames past geometry._BLOCK: the distances of
    a long batch are those of its frames computed in short pieces (under one block), bit for bit."""
    rng = np.random.default_rng(7)
    n = 2 * geometry._BLOCK + 123
    hand = rng.normal(size=(n, 5, 3))
    hand[::97, 2] = np.nan
    hand[::211] = np.nan
    seg, rect = rng.normal(size=(n, 2, 3)), rng.normal(size=(n, 4, 3))
    pieces = range(0, n, 1000)
    for shape, g in (("segment", seg), ("rectangle", rect)):
        whole = geometry.points_shape(hand, shape, g)
        parts = np.concatenate([geometry.points_shape(hand[i:i + 1000], shape, g[i:i + 1000]) for i in pieces])
        assert whole.tobytes() == parts.tobytes()
    for (s1, g1), (s2, g2) in [(("segment", seg), ("rectangle", rect)), (("rectangle", rect), ("segment", seg[::-1])),
                               (("segment", seg), ("segment", seg[::-1])), (("rectangle", rect), ("rectangle", rect[::-1]))]:
        whole = geometry.shape_shape(s1, g1, s2, g2)
        parts = np.concatenate([geometry.shape_shape(s1, g1[i:i + 1000], s2, g2[i:i + 1000]) for i in pieces])
        assert whole.tobytes() == parts.tobytes()
