"""Table I: speed from noisy jittered frames, gaps, thresholds."""

from __future__ import annotations

import numpy as np

from ingest.parser.state_variables import (
    ParserConfig,
    grip,
    hysteresis,
    interpolate_gaps,
    keypoint_noise,
    noise_window,
    regression_speed,
)


def _times(n: int, rng: np.random.Generator) -> np.ndarray:
    t = np.arange(n) / 30.0 + rng.normal(0, 0.002, n)
    keep = rng.random(n) > 0.05
    return np.sort(t[keep])


def test_speed_of_noisy_still_and_moving_hand() -> None:
    rng = np.random.default_rng(1)
    t = _times(300, rng)
    still = np.array([0.1, 0.2, 0.3]) + rng.normal(0, 0.003, (t.size, 3))
    raw = np.linalg.norm(np.diff(still, axis=0), axis=1) / np.diff(t)
    assert np.median(raw) > 0.15  # the reason for smoothing: raw differences look like motion
    v = regression_speed(t, still, 0.1)
    assert np.nanmax(v[3:-3]) < 0.15
    moving = np.stack([0.4 * t, np.zeros_like(t), np.zeros_like(t)], axis=1) + rng.normal(0, 0.004, (t.size, 3))
    vm = regression_speed(t, moving, 0.1)
    assert abs(np.nanmedian(vm) - 0.4) < 0.03


def test_short_gaps_interpolated_long_gaps_unknown() -> None:
    t = np.arange(60) / 30.0
    x = np.stack([t, t, t], axis=1)[:, None, :].copy()
    x[10:15] = np.nan  # 6 intervals = 0.2 s between tracked frames
    x[30:50] = np.nan  # 0.7 s
    y = interpolate_gaps(t, x, max_gap=0.3)
    assert np.allclose(y[10:15, 0, 0], t[10:15])
    assert np.isnan(y[30:50]).all()
    assert np.isnan(interpolate_gaps(t, x, max_gap=0.1)[10:15]).all()


def test_config_defaults_are_the_papers_and_validated() -> None:
    c = ParserConfig()
    assert (c.moving_speed, c.inhand_distance, c.hand2hand_distance, c.intouch_distance) == (0.15, 0.05, 0.15, 0.03)
    assert ParserConfig.from_dict({"moving_speed": 0.2}).moving_speed == 0.2
    for bad in ({"moving_speed": -1.0}, {"no_such": 1}):
        try:
            ParserConfig.from_dict(bad)
        except ValueError:
            continue
        raise AssertionError(f"accepted {bad}")


def test_grip_needs_a_stop_and_survives_chunking() -> None:
    near = np.array([[-1], [0], [0], [0], [0], [-1], [0], [0]])
    moving = np.array([[1], [1], [0], [1], [1], [0], [1], [1]], bool)
    known = np.ones_like(moving)
    held, _ = grip(near, moving, known)
    # passing by (frame 1) is not holding; after the stop it is held while near; after leaving, no stop: not held
    assert held[:, 0].tolist() == [-1, -1, 0, 0, 0, -1, -1, -1]
    a, carry = grip(near[:4], moving[:4], known[:4])
    b, _ = grip(near[4:], moving[4:], known[4:], carry)
    assert np.concatenate([a, b]).tolist() == held.tolist()


def test_hysteresis_extends_only_through_low_frames() -> None:
    t = np.arange(10) / 10.0
    x = np.array([0, 0.1, 0.1, 0.2, 0.1, 0, 0.1, 0, 0, 0])
    on = hysteresis(t, x, 0.15, 0.05, 0.25)
    assert on.tolist() == [False, True, True, True, True, False, False, False, False, False]
    assert hysteresis(t, x, 0.15, 0.05, 0.0).tolist() == (x > 0.15).tolist()


def test_noise_estimate_and_adapted_window() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(600) / 30.0
    base = np.stack([0.2 * np.sin(t), 0.1 * np.cos(0.5 * t), 0.0 * t], axis=1)
    for sigma in (0.002, 0.006, 0.012):
        pts = (base + rng.normal(0, sigma, base.shape))[:, None, :]
        est = keypoint_noise(t, [pts])
        assert abs(est - sigma) < 0.25 * sigma
        h = noise_window(est, 30.0, ParserConfig())
        still = np.zeros((t.size, 3)) + rng.normal(0, sigma, (t.size, 3))
        assert np.nanmax(regression_speed(t, still, h)[10:-10]) < 0.15
    assert noise_window(0.001, 30.0, ParserConfig()) == ParserConfig().speed_half_window


def test_intouch_skips_only_frames_it_can_prove_apart() -> None:
    """intouch is tested on the frames where a hand is near one of the two objects and their bounding
    spheres come close: it equals the exact distance test on every frame where a hand is near."""
    from testdata import BUNDLED

    from ingest.formats import parse_file
    from ingest.parser import geometry
    from ingest.parser.state_variables import compute, scene_from_tracks

    scene = scene_from_tracks(parse_file(str(BUNDLED / "lack-sim-02.tracks.json")))
    config = ParserConfig()
    sv = compute(scene, config)
    near_any = sv.in_contact.any(axis=1)
    checked = 0
    for a in range(len(scene.object_ids)):
        for b in range(a + 1, len(scene.object_ids)):
            rows = np.flatnonzero(near_any[:, a] | near_any[:, b])
            d = geometry.shape_shape(scene.object_shapes[a], scene.object_geoms[a][rows],
                                     scene.object_shapes[b], scene.object_geoms[b][rows])
            assert np.array_equal(sv.intouch[rows, a, b], d < config.intouch_distance)
            checked += int((d < config.intouch_distance).sum())
    assert checked > 0  # some pairs do touch


def test_a_scene_with_no_hands_or_no_objects() -> None:
    from ingest.parser.state_variables import Scene, compute

    n = 30
    t = np.arange(n) / 30
    leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (n, 1, 1))
    wrist = np.tile([0.0, 0.02, 0.0], (n, 1, 1))
    no_hands = compute(Scene(t, [], [], [], ["leg"], ["part"], ["segment"], [leg]), ParserConfig())
    assert no_hands.near.shape == (n, 0) and no_hands.object_moving.shape == (n, 1)
    no_objects = compute(Scene(t, ["a.right"], ["a"], [wrist], [], [], [], []), ParserConfig())
    assert no_objects.near.shape == (n, 1) and (no_objects.near == -1).all()


def test_regression_slope_sums_gathered_equal_the_offset_loop_bit_for_bit() -> None:
    """The one-gather sums (short windows) and the offset loop (long recordings) give the same bits, so
    the online parser's windows and the offline parse agree whatever path each takes."""
    from ingest.parser.state_variables import _window_sums_by_offset, _window_sums_gathered

    rng = np.random.default_rng(4)
    for n, half_window, k in [(40, 0.2, 7), (41, 0.1, 4), (3, 0.2, 2), (2, 0.1, 1), (300, 0.5, 17)]:
        t = np.cumsum(rng.uniform(0.028, 0.07, n))  # jitter and dropped frames
        p = rng.normal(size=(n, 6))
        p[rng.random(n) < 0.1] = np.nan
        ok = np.isfinite(p).all(axis=1)
        pz = np.where(ok[:, None], p, 0.0)
        a = _window_sums_gathered(t, ok, pz, half_window, k)
        b = _window_sums_by_offset(t, ok, pz, half_window, k)
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True)), (n, half_window)
        assert n < 40 or a[0].max() >= 3  # windows with enough frames to fit
