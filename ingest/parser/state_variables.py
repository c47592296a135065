"""The state variables of Table I (paper section III.A), for every frame at once.

- ``handmoving(h)``: the wrist speed is above ``moving_speed`` (0.15 m/s). The speed is the slope of a
  local linear regression of the wrist position on the real time stamps over ``+-speed_half_window``
  seconds: this is the paper's ``v = dis(w_ti, w_tj) / (t_i - t_j)`` with the noise averaged out
  (a few mm of keypoint noise at 30 fps gives raw frame-difference speeds far above 0.15 m/s) and with
  jittered and dropped frames handled by using the time stamps rather than ``1/fps``.
- ``inhand(h)``: the nearest non-support object whose geometry is within ``inhand_distance`` (5 cm) of
  any of the hand's keypoints; support surfaces (the platform) are never held.
- ``hand2hand(h1, h2)``: hands of different agents within ``hand2hand_distance`` (15 cm) of each other
  while one of them holds an object; beyond the paper, also two agents' hands holding the same object at
  once (long objects are handed over with the hands 0.3-0.4 m apart).
- ``intouch(o1, o2)``: the exact minimum distance between the two objects' geometries is below
  ``intouch_distance`` (3 cm).

Tracker dropouts (NaN keypoints) shorter than ``max_gap`` seconds (between the last and the next
tracked frame) are interpolated linearly; in longer gaps the hand is *unknown*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ingest.parser import geometry


@dataclass
class ParserConfig:
    """Every threshold of the parser; defaults are the paper's values (Table I) where it gives one."""

    moving_speed: float = 0.15  # m/s, Table I handmoving
    inhand_distance: float = 0.05  # m, Table I inhand
    hand2hand_distance: float = 0.15  # m, Table I hand2hand
    intouch_distance: float = 0.03  # m, Table I intouch
    shared_object_handover: bool = True  # beyond the paper: two agents holding one object is hand2hand
    hand2hand_still: bool = True  # beyond the paper: the exchange is while both hands are still
    speed_half_window: float = 0.1  # s, half width of the local regression that gives the speed
    adapt_to_noise: bool = True  # widen speed_half_window when the keypoint noise needs it (noise_window)
    moving_speed_low: float = 0.07  # m/s, hysteresis: a motion's onset/end is where the speed passes this
    onset_window: float = 0.0  # s, how far from a frame above moving_speed the low threshold extends (0: off)
    max_gap: float = 0.5  # s, longest tracker dropout that is interpolated
    min_duration: float = 0.2  # s, shorter action runs are flicker, absorbed by the action before them
    release_speed: float = 0.1  # m/s, a moving hand whose distance to the object grows faster lets go
    release_fraction: float = 0.6  # ... once that distance is past this fraction of inhand_distance

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ParserConfig.{f.name} must be a finite number >= 0, got {value!r}")

    @classmethod
    def from_dict(cls, data: dict) -> ParserConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown parser settings {unknown}; known: {sorted(known)}")
        return cls(**{k: (bool(v) if isinstance(getattr(cls, k), bool) else float(v)) for k, v in data.items()})


@dataclass
class Scene:
    """Plain arrays the state variables are computed from (one recording or a window of one)."""

    time: np.ndarray  # (N,)
    hand_ids: list[str]
    hand_agents: list[str]
    hand_points: list[np.ndarray]  # each (N, K, 3), NaN where lost
    object_ids: list[str]
    object_roles: list[str]  # part | base | support
    object_shapes: list[str]  # segment | rectangle
    object_geoms: list[np.ndarray]  # each (N, P, 3)


@dataclass
class StateVariables:
    """Table I for every frame. H hands, O objects; object indices refer to ``Scene.object_ids``."""

    known: np.ndarray  # (N, H) bool: the hand is tracked (or its gap was interpolated)
    speed: np.ndarray  # (N, H) m/s, NaN when unknown
    handmoving: np.ndarray  # (N, H) bool
    hand_object: np.ndarray  # (N, H, O) m, min keypoint-geometry distance (inf for supports; inf where
    #                         it is certainly above 10 * inhand_distance)
    near: np.ndarray  # (N, H) int, nearest non-support object within inhand_distance, -1 none, -2 letting go
    hand_hand: np.ndarray  # (N, H, H) m, min keypoint distance between hands of different agents (inf
    #                       where certainly above hand2hand_distance)
    object_moving: np.ndarray  # (N, O) bool: the object's centre moves faster than moving_speed
    intouch: np.ndarray  # (N, O, O) bool, symmetric, False on the diagonal; only where o1 or o2 is near a hand
    extra: dict = field(default_factory=dict)

    def slice(self, a: int, b: int) -> StateVariables:
        """Frames [a, b)."""
        return StateVariables(self.known[a:b], self.speed[a:b], self.handmoving[a:b], self.hand_object[a:b],
                              self.near[a:b], self.hand_hand[a:b], self.object_moving[a:b], self.intouch[a:b])


def interpolate_gaps(t: np.ndarray, x: np.ndarray, max_gap: float) -> np.ndarray:
    """Fill NaN runs along axis 0 of ``x`` (N, ...) linearly when the gap between the tracked frames
    around them is at most ``max_gap`` seconds; longer gaps and gaps at either end stay NaN. O(N * width)."""
    n = t.size
    if not np.isnan(x).any():
        return x
    flat = x.reshape(n, -1)
    valid = ~np.isnan(flat)
    idx = np.arange(n)[:, None]
    prev = np.maximum.accumulate(np.where(valid, idx, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(valid, idx, n)[::-1], axis=0)[::-1]
    has = (prev >= 0) & (nxt < n) & ~valid
    p, q = np.clip(prev, 0, n - 1), np.clip(nxt, 0, n - 1)
    tp, tq = t[p], t[q]
    ok = has & ((tq - tp) <= max_gap + 1e-9)
    cols = np.arange(flat.shape[1])[None, :]
    xp, xq = flat[p, cols], flat[q, cols]
    w = np.where(ok, (t[:, None] - tp) / np.where(ok, tq - tp, 1.0), 0.0)
    out = np.where(ok, xp + w * (xq - xp), flat)
    return out.reshape(x.shape)


def regression_speed(t: np.ndarray, p: np.ndarray, half_window: float) -> np.ndarray:
    """Speed (N,) from positions (N, 3): norm of the least-squares slope of p against t over the frames
    within ``half_window`` seconds of each frame (NaN frames left out). O(N * k), k frames per window."""
    return np.linalg.norm(regression_slope(t, p, half_window), axis=1)


def regression_slope(t: np.ndarray, p: np.ndarray, half_window: float) -> np.ndarray:
    """Least-squares slope (N, C) of each column of ``p`` (N, C) against t over the frames within
    ``half_window`` seconds (rows with any NaN/inf left out; NaN where fewer than 3). O(N * k * C)."""
    n = t.size
    c = p.shape[1]
    dts = np.diff(t)
    min_dt = float(dts.min()) if dts.size else 1.0
    k = max(1, int(math.ceil(half_window / max(min_dt, 1e-6))))
    k = min(k, n - 1) if n > 1 else 0
    ok_p = np.isfinite(p).all(axis=1)
    pz = np.where(ok_p[:, None], p, 0.0)
    sw = np.zeros(n)
    st = np.zeros(n)
    stt = np.zeros(n)
    sp = np.zeros((n, c))
    stp = np.zeros((n, c))
    for j in range(-k, k + 1):
        lo, hi = max(0, -j), min(n, n - j)
        if hi <= lo:
            continue
        i = slice(lo, hi)
        s = slice(lo + j, hi + j)
        dt = t[s] - t[i]
        w = ((np.abs(dt) <= half_window + 1e-9) & ok_p[s]).astype(float)
        sw[i] += w
        st[i] += w * dt
        stt[i] += w * dt * dt
        sp[i] += w[:, None] * pz[s]
        stp[i] += (w * dt)[:, None] * pz[s]
    var = stt * sw - st * st
    good = ok_p & (sw >= 3) & (var > 1e-12)
    slope = (sw[:, None] * stp - st[:, None] * sp) / np.where(good, var, 1.0)[:, None]
    return np.where(good[:, None], slope, np.nan)


def hysteresis(t: np.ndarray, x: np.ndarray, high: float, low: float, window: float) -> np.ndarray:
    """Double-threshold test (as in Canny's edge linking): a frame is on when ``x > high``, or when
    ``x > low`` and a frame with ``x > high`` is reachable through frames above ``low`` within
    ``window`` seconds. This places a motion's onset and end where the speed leaves the noise floor,
    not where it crosses the decision threshold. NaN counts as below. O(N)."""
    n = t.size
    xv = np.nan_to_num(x, nan=-np.inf)
    hi = xv > high
    lo = xv > min(low, high)
    idx = np.arange(n)
    run = np.cumsum(np.r_[True, lo[1:] != lo[:-1]]) if n else idx  # ids of runs of lo / not lo
    nxt = np.minimum.accumulate(np.where(hi, idx, n)[::-1])[::-1]
    prv = np.maximum.accumulate(np.where(hi, idx, -1))
    tn = t[np.clip(nxt, 0, n - 1)]
    tp = t[np.clip(prv, 0, n - 1)]
    ok_n = (nxt < n) & (run[np.clip(nxt, 0, n - 1)] == run) & (tn - t <= window + 1e-9)
    ok_p = (prv >= 0) & (run[np.clip(prv, 0, n - 1)] == run) & (t - tp <= window + 1e-9)
    return hi | (lo & (ok_n | ok_p))


def keypoint_noise(t: np.ndarray, points: list[np.ndarray]) -> float:
    """Robust estimate of the per-coordinate keypoint noise (m): the median absolute second difference
    of the wrists, scaled for Gaussian noise (a second difference of white noise has std sigma*sqrt(6));
    hands are still or slow most of the time, so the median sees mostly noise. O(N * H)."""
    vals = []
    for p in points:
        w = p[:, 0, :]
        d2 = w[2:] - 2 * w[1:-1] + w[:-2]
        vals.append(np.abs(d2[np.isfinite(d2).all(axis=1)]).ravel())
    allv = np.concatenate(vals) if vals else np.zeros(0)
    if allv.size < 10:
        return 0.0
    return float(1.4826 * np.median(allv) / math.sqrt(6.0))


def noise_window(sigma: float, fps: float, config: ParserConfig) -> float:
    """Half window (s) for which the regression speed of a still hand with keypoint noise ``sigma`` stays
    below 0.8 * moving_speed at 4 standard deviations: the slope's std is sigma / sqrt(sum dt^2) with
    sum dt^2 ~ (2/3) h^3 fps for a window of +-h, so h = (37.5 sigma^2 / (v^2 fps))^(1/3); never below
    ``speed_half_window``. O(1)."""
    if sigma <= 0 or fps <= 0 or config.moving_speed <= 0:
        return config.speed_half_window
    h = (37.5 * sigma * sigma / (config.moving_speed ** 2 * fps)) ** (1.0 / 3.0)
    return max(config.speed_half_window, min(h, 0.5))


def adapted(config: ParserConfig, scene: Scene) -> ParserConfig:
    """The config with ``speed_half_window`` widened for the scene's measured keypoint noise (when
    ``adapt_to_noise``); the result has ``adapt_to_noise`` off so that it is applied once."""
    if not config.adapt_to_noise:
        return config
    t = scene.time
    fps = 1.0 / float(np.median(np.diff(t))) if t.size > 1 else 30.0
    h = noise_window(keypoint_noise(t, scene.hand_points), fps, config)
    return replace(config, speed_half_window=h, adapt_to_noise=False)


def compute(scene: Scene, config: ParserConfig, pairs: set[tuple[int, int]] | None = None) -> StateVariables:
    """Table I over all frames of a scene. O(N * (H * O * K + O^2 + H^2 * K^2)).

    ``pairs`` limits ``intouch`` to the object pairs (a < b) the rules read (all pairs by default)."""
    t = scene.time
    n, nh, no = t.size, len(scene.hand_ids), len(scene.object_ids)
    points = [interpolate_gaps(t, hp, config.max_gap) for hp in scene.hand_points]
    known = np.stack([~np.isnan(hp[:, 0, :]).any(axis=1) for hp in points], axis=1) if nh else np.zeros((n, 0), bool)
    speed = np.stack([regression_speed(t, hp[:, 0, :], config.speed_half_window) for hp in points], axis=1)
    handmoving = np.stack([hysteresis(t, s, config.moving_speed, config.moving_speed_low, config.onset_window)
                           for s in speed.T], axis=1) if nh else np.zeros((n, 0), bool)

    # Exact distances are only needed up to `cap` (in-hand test, and the release slope which is capped
    # there): frames where a cheap lower bound (wrist-to-centre minus both radii) exceeds it are skipped.
    cap = 10 * config.inhand_distance
    hand_object = np.full((n, nh, no), np.inf)
    reach = [np.sqrt(np.nan_to_num(((hp - hp[:, :1]) ** 2).sum(-1), nan=0.0).max(axis=1)) for hp in points]
    for o in range(no):
        if scene.object_roles[o] == "support":
            continue
        geom = scene.object_geoms[o]
        centre = geom.mean(axis=1)
        radius = np.sqrt(((geom - centre[:, None]) ** 2).sum(-1)).max(axis=1)
        for h in range(nh):
            lower = np.sqrt(((points[h][:, 0] - centre) ** 2).sum(-1)) - radius - reach[h]
            rows = np.flatnonzero(~(lower > cap))  # NaN wrists included: they give NaN -> inf below
            if rows.size == 0:
                continue
            d = geometry.points_shape(points[h][rows], scene.object_shapes[o], geom[rows])
            hand_object[rows, h, o] = np.where(np.isnan(d), np.inf, d)
    if no:
        nearest = hand_object.argmin(axis=2)
        near_d = np.take_along_axis(hand_object, nearest[..., None], axis=2)[..., 0]
        near = np.where(known & (near_d < config.inhand_distance), nearest, -1)
    else:
        near = np.full((n, nh), -1)

    # Receding: the hand moves away from the object (the distance grows faster than release_speed).
    # (only for the hand-object pairs that are ever near: the others can never be let go of)
    cols = [(h, o) for h in range(nh) for o in range(no) if (near[:, h] == o).any()]
    slope = np.zeros((n, nh, no))
    if cols:
        capped = np.stack([np.minimum(hand_object[:, h, o], cap) for h, o in cols], axis=1)
        s = regression_slope(t, capped, config.speed_half_window)
        for c, (h, o) in enumerate(cols):
            slope[:, h, o] = s[:, c]
    receding = ((np.nan_to_num(slope, nan=0.0) > config.release_speed) & handmoving[:, :, None]
                & (hand_object > config.release_fraction * config.inhand_distance))
    if no:
        rec_near = np.take_along_axis(receding, np.clip(near, 0, None)[..., None], axis=2)[..., 0] & (near >= 0)
        near = np.where(rec_near, -2, near)

    # intouch matters only where one of the two objects is in a hand, so it is computed on the frames
    # where one of them is near a hand (False elsewhere): most object pairs are far from every hand.
    intouch = np.zeros((n, no, no), bool)
    near_any = np.zeros((n, no), bool)
    for o in range(no):
        near_any[:, o] = (near == o).any(axis=1)
    for a in range(no):
        for b in range(a + 1, no):
            if pairs is not None and (a, b) not in pairs:
                continue
            rows = np.flatnonzero(near_any[:, a] | near_any[:, b])
            if rows.size == 0:
                continue
            d = geometry.shape_shape(scene.object_shapes[a], scene.object_geoms[a][rows],
                                     scene.object_shapes[b], scene.object_geoms[b][rows])
            intouch[rows, a, b] = intouch[rows, b, a] = d < config.intouch_distance

    hand_hand = np.full((n, nh, nh), np.inf)
    for h1 in range(nh):
        for h2 in range(h1 + 1, nh):
            if scene.hand_agents[h1] != scene.hand_agents[h2]:
                wrists = np.sqrt(((points[h1][:, 0] - points[h2][:, 0]) ** 2).sum(-1))
                rows = np.flatnonzero(~(wrists - reach[h1] - reach[h2] > config.hand2hand_distance))
                if rows.size == 0:
                    continue
                d = geometry.points_points(points[h1][rows], points[h2][rows])
                hand_hand[rows, h1, h2] = hand_hand[rows, h2, h1] = np.where(np.isnan(d), np.inf, d)
    object_moving = np.zeros((n, no), bool)
    for o in range(no):
        centre = scene.object_geoms[o].mean(axis=1)
        object_moving[:, o] = np.nan_to_num(regression_speed(t, centre, config.speed_half_window), nan=0.0) > config.moving_speed
    return StateVariables(known, speed, handmoving, hand_object, near, hand_hand, object_moving, intouch)


def grip(near: np.ndarray, handmoving: np.ndarray, known: np.ndarray,
         carry: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``inhand`` (N, H) from the object near each hand: a hand takes hold of an object when it is near
    it *and stops* (a hand passing by an object does not hold it), and keeps it while it stays near.

    While the hand is unknown (a long dropout) the grip is kept: a hand found near the same object after
    the dropout still holds it. ``carry`` (H,) is the object held at the frame before the first (-1 for
    none), so that the online parser can run this on consecutive chunks; returns (inhand, carry for the
    next chunk). O(N * H).
    """
    n, nh = near.shape
    if carry is None:
        carry = np.full(nh, -1)
    idx = np.arange(n)[:, None]
    # Unknown frames continue whatever was near before them (the carry at the start).
    src_idx = np.maximum.accumulate(np.where(known, idx, -1), axis=0)
    near = np.where(known, near, np.where(src_idx >= 0, near[np.clip(src_idx, 0, None), np.arange(nh)], carry[None, :]))
    # Runs of the same near object; a run that continues the carried object starts "before frame 0".
    change = np.ones((n, nh), bool)
    change[1:] = near[1:] != near[:-1]
    change[0] = near[0] != carry
    run_start = np.maximum.accumulate(np.where(change, idx, -1), axis=0)
    # near == -2 (moving away from the object): not holding, and the run is broken.
    stop = (near >= 0) & ~handmoving
    last_stop = np.maximum.accumulate(np.where(stop, idx, -1), axis=0)
    # run_start == -1 only for a first run that continues the carried (held) object.
    held = (near >= 0) & (last_stop >= run_start)
    grip_state = np.where(held, near, -1)
    inhand = np.where(known, grip_state, -1)
    return inhand, (grip_state[-1].copy() if n else carry)


def hand2hand(sv: StateVariables, inhand: np.ndarray, agents: list[str], config: ParserConfig) -> np.ndarray:
    """``hand2hand`` (N, H): with some hand of another agent, within ``hand2hand_distance`` while one of
    the two holds an object, or (beyond the paper) both holding the same object. O(N * H^2)."""
    n, nh = inhand.shape
    out = np.zeros((n, nh), bool)
    for h1 in range(nh):
        for h2 in range(h1 + 1, nh):
            if agents[h1] == agents[h2]:
                continue
            holding = (inhand[:, h1] >= 0) | (inhand[:, h2] >= 0)
            pair = (sv.hand_hand[:, h1, h2] < config.hand2hand_distance) & holding
            if config.shared_object_handover:
                pair |= (inhand[:, h1] >= 0) & (inhand[:, h1] == inhand[:, h2])
            if config.hand2hand_still:
                pair &= ~sv.handmoving[:, h1] & ~sv.handmoving[:, h2]
            pair &= sv.known[:, h1] & sv.known[:, h2]
            out[:, h1] |= pair
            out[:, h2] |= pair
    return out


def scene_from_tracks(tracks) -> Scene:  # noqa: ANN001 - ingest.formats.Tracks (kept import-light)
    """The arrays of a validated ``tracks/1`` document, in document order."""
    a = tracks.arrays
    hand_ids = list(tracks.hands)
    object_ids = list(tracks.objects)
    return Scene(
        time=a.time,
        hand_ids=hand_ids,
        hand_agents=[tracks.hands[h].agent for h in hand_ids],
        hand_points=[a.hands[h] for h in hand_ids],
        object_ids=object_ids,
        object_roles=[tracks.objects[o].role for o in object_ids],
        object_shapes=[tracks.objects[o].shape for o in object_ids],
        object_geoms=[np.asarray(a.objects[o], dtype=float) for o in object_ids],
    )
