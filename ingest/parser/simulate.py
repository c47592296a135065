"""A simulator of dual-human IKEA LACK demonstrations: ``tracks/1`` with ground truth ``segments/1``.

The scene follows the paper's experiment (section IV): a platform (support, f), the table top lying
upside down on it (base, b), the legs lying on the assistant's side (parts, l). Per leg, the assistant
reaches for it (idle), grasps it (still at the leg), lifts and carries it to the meeting point (move),
the main operator's hand arrives and both hold it (handover: starts for both when the main's hand
arrives, ends when the main carries it away), the main carries it to a corner of the top, turning it
upright (move), and screws it in (screw: the hand circles the leg) while the assistant holds the top
(hold). The hands used are drawn at random; the other hands rest with a slight drift.

Hand keypoints (wrist, thumb, index, middle, pinky tips) follow a grip point along straight paths
with trapezoidal speed profiles (a labeller sees a motion start when the hand visibly moves); the truth boundaries are the phase boundaries. Then the sensor: Gaussian keypoint noise
(``noise_mm``), 1 mm object noise, tracker dropouts (runs of null frames), dropped frames and time
jitter. Deterministic for a seed. O(N) per hand and object.

Examples
--------
>>> from ingest.formats import parse_document
>>> tracks, truth = simulate(seed=3, leg_order=[1, 0])
>>> sorted(parse_document(tracks).hands), truth["leg_order"]
(['h1.left', 'h1.right', 'h2.left', 'h2.right'], ['table_leg2', 'table_leg1'])
"""

from __future__ import annotations

import numpy as np

__all__ = ["KEYPOINTS", "LEG_LENGTH", "TOP", "TOP_Z", "LEG_R", "simulate"]

#: The hand keypoints each simulated hand reports, wrist first.
KEYPOINTS = ["wrist", "thumb_tip", "index_tip", "middle_tip", "pinky_tip"]
#: Length of a table leg, m.
LEG_LENGTH = 0.40
#: Side of the (square) table top, m.
TOP = 0.55
#: Height of the table top's rectangle above the platform, m.
TOP_Z = 0.05
#: Height of a lying leg's axis above the platform (its radius), m.
LEG_R = 0.02


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return s * s * s * (10 - 15 * s + 6 * s * s)


def _trapezoid(u: np.ndarray, ramp: float = 0.15) -> np.ndarray:
    """Progress along a path with a trapezoidal speed profile (accelerate, cruise, decelerate)."""
    vmax = 1.0 / (1.0 - ramp)
    a = 0.5 * vmax * u * u / ramp
    b = vmax * (u - ramp / 2)
    c = 1.0 - 0.5 * vmax * (1 - u) ** 2 / ramp
    return np.where(u < ramp, a, np.where(u > 1 - ramp, c, b))


class _Path:
    """Piecewise path through keyframes (time, position), trapezoidal speed on each piece; constant outside."""

    def __init__(self, start: np.ndarray):
        self.times: list[float] = [0.0]
        self.points: list[np.ndarray] = [np.asarray(start, float)]

    def to(self, t: float, p: np.ndarray) -> None:
        """Reach position ``p`` at time ``t`` (keyframes in time order)."""
        if t < self.times[-1]:
            raise ValueError("keyframes must be in time order")
        self.times.append(t)
        self.points.append(np.asarray(p, float))

    def stay(self, t: float) -> None:
        """Stay where the last keyframe is until time ``t``."""
        self.to(t, self.points[-1])

    @property
    def end(self) -> float:
        """The time of the last keyframe."""
        return self.times[-1]

    def __call__(self, t: np.ndarray) -> np.ndarray:
        kt = np.array(self.times)
        kp = np.array(self.points)
        i = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(kt) - 2)
        span = np.maximum(kt[i + 1] - kt[i], 1e-9)
        s = _trapezoid(np.clip((t - kt[i]) / span, 0, 1))
        out = kp[i] + s[:, None] * (kp[i + 1] - kp[i])
        if len(kt) == 1:
            out = np.broadcast_to(kp[0], (t.size, 3)).copy()
        return out


class _Flip:
    """The table turned upright: a lift and half a turn about the y axis through ``centre``."""

    def __init__(self, centre: np.ndarray, t_lift: float, t_down: float):
        self.centre, self.t_lift, self.t_down = centre, t_lift, t_down

    def __call__(self, tq: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Points p (..., 3), at rest before the flip, at times tq (N,): (N, ..., 3)."""
        u = np.clip((tq - self.t_lift) / (self.t_down - self.t_lift), 0, 1)
        ang = np.pi * _min_jerk(u)
        rel = np.asarray(p, float) - self.centre
        shape = (tq.size,) + (1,) * (rel.ndim - 1)
        c, sn = np.cos(ang).reshape(shape), np.sin(ang).reshape(shape)
        x = c * rel[..., 0] + sn * rel[..., 2]
        z = -sn * rel[..., 0] + c * rel[..., 2]
        lift = (0.12 * np.sin(np.pi * u)).reshape(shape)
        return self.centre + np.stack([x, np.broadcast_to(rel[..., 1], x.shape), z + lift], axis=-1)

    def carry(self, geo: np.ndarray, tt: np.ndarray) -> np.ndarray:
        """Object points (N, P, 3) moved through the flip from its start on."""
        after = tt > self.t_lift
        if not after.any():
            return geo
        out = geo.copy()
        out[after] = self(tt[after], geo[int(np.flatnonzero(after)[0])])
        return out


def _hand_points(grip: np.ndarray, toward: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Keypoints (N, 5, 3) around grip points: fingertips at the grip, the wrist back toward the body."""
    n = grip.shape[0]
    back = toward / np.linalg.norm(toward)
    side = np.cross(back, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    up = np.array([0.0, 0.0, 1.0])
    offs = np.array([
        0.075 * back + 0.06 * up,  # wrist
        0.035 * back + 0.03 * side + 0.02 * up,  # thumb
        0.004 * back - 0.012 * side + 0.008 * up,
        0.000 * back + 0.000 * side + 0.010 * up,
        0.020 * back - 0.035 * side + 0.018 * up,
    ])
    offs = offs * rng.uniform(0.9, 1.1)
    return grip[:, None, :] + offs[None, :, :] + np.zeros((n, 1, 1))


def simulate(seed: int, legs: int = 2, noise_mm: float = 3.0, fps: float = 30.0, *, demo_id: str | None = None,
             dropouts: bool = True, drop_fraction: float = 0.03, leg_order: list[int] | None = None,
             flip: bool = False, lost_fraction: float | None = None) -> tuple[dict, dict]:
    """One simulated dual-human LACK demonstration and its ground truth.

    The scene, the motions and the sensor model are described in the module docstring: per leg,
    the assistant's idle, grasp, move and handover, the main operator's idle, handover, move and
    screw, the assistant's hold; segment boundaries are the phase boundaries of the simulation.

    Parameters
    ----------
    seed : int
        Seed of the random generator: the same seed gives the same demonstration.
    legs : {2, 4}
        How many legs are mounted.
    noise_mm : float
        Std of the Gaussian keypoint noise, mm (objects get 1 mm).
    fps : float
        Nominal frame rate; frames are jittered (2 ms) and ``drop_fraction`` of them dropped.
    demo_id : str, optional
        Default ``lack-sim-<seed>``.
    dropouts : bool
        Simulate tracker dropouts (about one run of 3-14 lost frames per hand per 12 s).
    drop_fraction : float
        Fraction of frames dropped from the time axis.
    leg_order : list of int, optional
        The order the legs are mounted in, a permutation of ``range(legs)`` (random for the seed by
        default).
    flip : bool
        After the last leg, both agents turn the table upright: each reaches for its edge of the
        top (idle), holds it (hold, table_top) while the two lift it and turn it half a turn about
        the axis between them (the top and the mounted legs move rigidly), puts it down and lets go.
    lost_fraction : float, optional
        Tracker dropouts until about this fraction of each hand's frames is lost (runs of 3-14
        frames); by default about one run per 12 s (``dropouts``).

    Returns
    -------
    tracks : dict
        A ``tracks/1`` JSON document (4 hands, the legs, ``table_top``, ``platform``).
    truth : dict
        A ``segments/1`` JSON document, plus ``leg_order`` (the leg ids in mounting order).

    Raises
    ------
    ValueError
        If ``legs`` is not 2 or 4, ``noise_mm < 0``, ``fps <= 0``, or ``leg_order`` is not a
        permutation.

    Notes
    -----
    O(N) per hand and object for N frames. The task is the paper's experiment (section IV, the
    IKEA LACK table assembled by two people); the trajectories and the sensor model are this
    project's, not the paper's.

    Examples
    --------
    >>> tracks, truth = simulate(seed=3, leg_order=[1, 0])
    >>> tracks["format"], sorted(tracks["objects"])
    ('tracks/1', ['platform', 'table_leg1', 'table_leg2', 'table_top'])
    >>> sorted({s["motion"] for s in truth["segments"]})
    ['grasp', 'handover', 'hold', 'idle', 'move', 'screw']
    >>> simulate(seed=3) == simulate(seed=3)
    True
    >>> simulate(seed=3, legs=3)
    Traceback (most recent call last):
        ...
    ValueError: legs must be 2 or 4
    """
    if legs not in (2, 4):
        raise ValueError("legs must be 2 or 4")
    if noise_mm < 0 or fps <= 0:
        raise ValueError("noise_mm must be >= 0 and fps > 0")
    rng = np.random.default_rng(seed)
    order = list(leg_order) if leg_order is not None else list(rng.permutation(legs))
    if sorted(order) != list(range(legs)):
        raise ValueError(f"leg_order must be a permutation of 0..{legs - 1}")
    demo_id = demo_id or f"lack-sim-{seed:02d}"

    # Scene: agents face each other across the platform; main on -y, assistant on +y.
    top_c = np.array([rng.uniform(-0.02, 0.02), -0.215 + rng.uniform(-0.02, 0.02), TOP_Z])
    h = TOP / 2
    top = top_c + np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]])
    corners = top[:, :] + np.array([[0.04, 0.04, 0], [-0.04, 0.04, 0], [-0.04, -0.04, 0], [0.04, -0.04, 0]])
    corner_for = [corners[i % 4] for i in range(legs)]
    leg_rest = []
    for i in range(legs):
        x0 = -0.35 + 0.6 * i / max(legs - 1, 1) * (1.0 if legs > 1 else 0) + rng.uniform(-0.02, 0.02)
        y = 0.25 + 0.07 * i + rng.uniform(-0.01, 0.01)
        leg_rest.append(np.array([[x0 - 0.0, y, LEG_R], [x0 + LEG_LENGTH, y + rng.uniform(-0.01, 0.01), LEG_R]]))
    side = {"h1": rng.choice(["left", "right"]), "h2": rng.choice(["left", "right"])}
    rest = {
        "h1.left": np.array([-0.28, -0.66, 0.18]), "h1.right": np.array([0.28, -0.66, 0.18]),
        "h2.left": np.array([0.28, 0.66, 0.18]), "h2.right": np.array([-0.28, 0.66, 0.18]),
    }
    toward = {"h1": np.array([0.0, -1.0, 0.0]), "h2": np.array([0.0, 1.0, 0.0])}
    a_hand, m_hand = f"h2.{side['h2']}", f"h1.{side['h1']}"
    A, M = _Path(rest[a_hand]), _Path(rest[m_hand])
    truth: list[dict] = []

    def seg(hand: str, motion: str, obj: str | None, s: float, e: float, target: str | None = None) -> None:
        d = {"agent": hand.split(".")[0], "hand": hand, "motion": motion, "object": obj, "start": round(s, 4), "end": round(e, 4)}
        if target:
            d["target"] = target
        truth.append(d)

    leg_state: list[list[tuple[float, str, object]]] = [[] for _ in range(legs)]  # (from time, mode, data)
    t = rng.uniform(0.6, 1.2)
    A.stay(t)
    a_free, m_free = 0.0, 0.0
    hold_grip = top_c + np.array([rng.uniform(-0.1, 0.1), h - 0.01, 0.0])
    for k, li in enumerate(order):
        name = f"table_leg{li + 1}"
        rest_leg = leg_rest[li]
        u_a = rng.uniform(0.15, 0.3)
        u_m = rng.uniform(0.65, 0.85)
        grip_a = rest_leg[0] + u_a * (rest_leg[1] - rest_leg[0])
        # assistant: reach (idle), grasp, carry (move) to the meeting point
        t_reach = A.end
        A.to(t_reach + rng.uniform(0.7, 1.1), grip_a + np.array([0, 0, 0.0]))
        t_grasp = A.end
        seg(a_hand, "idle", None, a_free, t_grasp)
        A.stay(t_grasp + rng.uniform(0.35, 0.65))
        t_lift = A.end
        # above the top, beyond its far edge: clear of the legs mounted there (0.02 m from it, 0.4 m high)
        meet = np.array([rng.uniform(-0.1, 0.1), rng.uniform(0.12, 0.2), rng.uniform(0.25, 0.35)])
        A.to(t_lift + rng.uniform(1.0, 1.5), meet)
        t_wait = A.end + rng.uniform(0.0, 0.3)
        A.stay(t_wait)
        leg_dir = (rest_leg[1] - rest_leg[0]) / np.linalg.norm(rest_leg[1] - rest_leg[0])
        grip_m0 = meet + (u_m - u_a) * LEG_LENGTH * leg_dir
        # main: reach for the leg, arriving when the handover starts
        t_hand = t_wait
        reach_m = rng.uniform(0.6, 1.0)
        M.to(max(M.end, t_hand - reach_m), M.points[-1])
        M.to(t_hand, grip_m0)
        seg(m_hand, "idle", None, m_free, t_hand)
        seg(a_hand, "grasp", name, t_grasp, t_lift)
        seg(a_hand, "move", name, t_lift, t_hand)
        t_take = t_hand + rng.uniform(0.5, 1.0)
        M.stay(t_take)
        A.stay(t_take)
        seg(a_hand, "handover", name, t_hand, t_take)
        seg(m_hand, "handover", name, t_hand, t_take)
        # main carries the leg to its corner, turning it upright; then screws it
        corner = corner_for[li]
        grip_m1 = corner + np.array([0, 0, TOP_Z * 0 + 0.0]) + u_m * LEG_LENGTH * np.array([0, 0, 1.0])
        grip_m1 = grip_m1 + np.array([0, 0, 0.0])
        t_carry = rng.uniform(1.6, 2.4)
        M.to(t_take + 0.75 * t_carry, grip_m1 + np.array([0, 0, rng.uniform(0.06, 0.1)]))
        M.to(t_take + t_carry, grip_m1)
        t_screw = M.end
        seg(m_hand, "move", name, t_take, t_screw)
        screw_len = rng.uniform(3.2, 4.3)
        n_turn = int(screw_len / 0.6)
        for j in range(n_turn):
            ang = 2 * np.pi * (j + 1) / 4
            M.to(t_screw + screw_len * (j + 1) / n_turn, grip_m1 + 0.012 * np.array([np.cos(ang), np.sin(ang), 0]))
        t_unscrew = M.end
        seg(m_hand, "screw", name, t_screw, t_unscrew, target="table_top")
        M.to(t_unscrew + rng.uniform(0.9, 1.3), rest[m_hand] + rng.normal(0, 0.01, 3))
        m_free = t_unscrew
        # assistant: withdraw, go to the top, hold it during the screw
        A.to(t_take + rng.uniform(0.4, 0.7), meet + np.array([0, 0.2, 0.05]))
        A.to(min(t_screw - 0.1, A.end + rng.uniform(0.8, 1.2)), hold_grip)
        t_hold = A.end
        seg(a_hand, "idle", None, t_take, t_hold)
        A.stay(t_unscrew + rng.uniform(0.1, 0.4))
        t_release = A.end
        seg(a_hand, "hold", "table_top", t_hold, t_release)
        A.to(t_release + rng.uniform(0.6, 1.0), rest[a_hand] + rng.normal(0, 0.01, 3))
        a_free = t_release
        leg_state[li] = [(t_lift, "carry_a", u_a), (t_take, "carry_m", (u_m, t_screw, corner)), (t_screw, "mounted", corner)]
        if k + 1 < legs:
            A.stay(A.end + rng.uniform(0.3, 0.9))
    flip_motion = None
    if flip:
        # Both reach for their edge of the top, hold it, lift and turn it half a turn about the y axis
        # through the assembly's centre (the legs then stand on the platform), put it down, let go.
        t0 = max(A.end, M.end) + rng.uniform(0.3, 0.6)
        centre = np.array([top_c[0], top_c[1], (TOP_Z + TOP_Z + LEG_LENGTH) / 2 - 0.025])
        g_a = np.array([top_c[0] + rng.uniform(-0.08, 0.08), top_c[1] + h - 0.01, TOP_Z])
        g_m = np.array([top_c[0] + rng.uniform(-0.08, 0.08), top_c[1] - h + 0.01, TOP_Z])
        A.to(t0 + rng.uniform(0.8, 1.1), g_a)
        M.to(t0 + rng.uniform(0.8, 1.1), g_m)
        seg(a_hand, "idle", None, a_free, A.end)
        seg(m_hand, "idle", None, m_free, M.end)
        t_arrive = {a_hand: A.end, m_hand: M.end}
        t_lift = max(A.end, M.end) + rng.uniform(0.4, 0.7)
        t_down = t_lift + rng.uniform(1.6, 2.2)
        rigid = _Flip(centre, t_lift, t_down)
        for P, g in ((A, g_a), (M, g_m)):
            P.stay(t_lift)
            P.to(t_down, rigid(np.array([t_down]), g)[0])
        t_let = t_down + rng.uniform(0.3, 0.6)
        for P, hid in ((A, a_hand), (M, m_hand)):
            P.stay(t_let + rng.uniform(0.0, 0.3))
            seg(hid, "hold", "table_top", t_arrive[hid], P.end)
            if hid == a_hand:
                a_free = P.end
            else:
                m_free = P.end
            P.to(P.end + rng.uniform(0.7, 1.0), rest[hid] + rng.normal(0, 0.01, 3))
        flip_motion = (rigid, {a_hand: g_a, m_hand: g_m})
    t_end = max(A.end, M.end) + rng.uniform(1.0, 2.0)
    seg(a_hand, "idle", None, a_free, t_end)
    seg(m_hand, "idle", None, m_free, t_end)
    for hid in rest:
        if hid not in (a_hand, m_hand):
            seg(hid, "idle", None, 0.0, t_end)

    # Frames: nominal grid, jitter, dropped frames.
    dt = 1.0 / fps
    tn = np.arange(0.0, t_end, dt)
    tt = tn + rng.normal(0, 0.002, tn.size)
    tt[0] = 0.0
    keep = rng.random(tn.size) >= drop_fraction
    keep[0] = keep[-1] = True
    tt = np.maximum.accumulate(tt[keep])
    tt = tt + np.arange(tt.size) * 1e-6
    tt = tt - tt[0]
    n = tt.size
    end_t = float(tt[-1])
    for s in truth:
        s["end"] = min(s["end"], round(end_t, 4))
    truth = [s for s in truth if s["end"] > s["start"]]
    for s in truth:  # the last segment of each hand ends at the last frame
        if not any(o["hand"] == s["hand"] and o["start"] >= s["end"] for o in truth):
            s["end"] = round(end_t, 4)

    grips = {a_hand: A(tt), m_hand: M(tt)}
    if flip_motion is not None:  # during the flip the hands move with the top, not along straight paths
        rigid, g0 = flip_motion
        during = (tt > rigid.t_lift) & (tt < rigid.t_down)
        for hid, g in g0.items():
            grips[hid][during] = rigid(tt[during], g)
    for hid in rest:
        if hid not in grips:
            drift = np.cumsum(rng.normal(0, 0.0004, (n, 3)), axis=0)
            grips[hid] = rest[hid] + drift - drift.mean(0)
    hands: dict[str, dict] = {}
    for hid, g in grips.items():
        pts = _hand_points(g, toward[hid.split(".")[0]], rng)
        pts = pts + rng.normal(0, noise_mm / 1000.0, pts.shape)
        lost = np.zeros(n, bool)
        if lost_fraction is not None:
            while lost.mean() < lost_fraction:
                s0 = rng.integers(0, n)
                lost[s0 : s0 + rng.integers(3, 15)] = True
        elif dropouts:
            for _ in range(rng.poisson(tt[-1] / 12.0)):
                s0 = rng.integers(0, n)
                lost[s0 : s0 + rng.integers(3, 15)] = True
        pos: list = np.round(pts, 4).tolist()
        for i in np.flatnonzero(lost):
            pos[i] = None
        hands[hid] = {"agent": hid.split(".")[0], "side": hid.split(".")[1], "keypoints": KEYPOINTS, "positions": pos}

    objects: dict[str, dict] = {}
    for li in range(legs):
        geo = np.broadcast_to(leg_rest[li], (n, 2, 3)).copy()
        for t0, mode, data in leg_state[li]:
            m = tt >= t0
            if mode == "carry_a":
                u = float(data)  # type: ignore[arg-type]
                g = grips[a_hand][m]
                d = (leg_rest[li][1] - leg_rest[li][0]) / np.linalg.norm(leg_rest[li][1] - leg_rest[li][0])
                geo[m, 0] = g - u * LEG_LENGTH * d
                geo[m, 1] = g + (1 - u) * LEG_LENGTH * d
            elif mode == "carry_m":
                u, t_scr, _corner = data  # type: ignore[misc]
                g = grips[m_hand][m]
                d0 = (leg_rest[li][1] - leg_rest[li][0]) / np.linalg.norm(leg_rest[li][1] - leg_rest[li][0])
                # upright by the time it is above its corner (3/4 of the carry), then lowered in
                s = _min_jerk(np.clip((tt[m] - t0) / max(0.75 * (t_scr - t0), 1e-6), 0, 1))[:, None]
                d = (1 - s) * d0 + s * np.array([0, 0, 1.0])
                d /= np.linalg.norm(d, axis=1, keepdims=True)
                # grip measured from the end that goes into the top (the far end from the main's grip)
                geo[m, 0] = g - u * LEG_LENGTH * d
                geo[m, 1] = g + (1 - u) * LEG_LENGTH * d
            else:
                corner = data
                geo[m, 0] = corner  # type: ignore[index]
                geo[m, 1] = corner + np.array([0, 0, LEG_LENGTH])  # type: ignore[operator]
        if flip_motion is not None:
            geo = flip_motion[0].carry(geo, tt)
        geo = geo + rng.normal(0, 0.001, geo.shape)
        objects[f"table_leg{li + 1}"] = {"type": "table_leg", "role": "part", "shape": "segment", "positions": np.round(geo, 4).tolist()}
    top_t = np.broadcast_to(top, (n, 4, 3)).copy()
    if flip_motion is not None:
        top_t = flip_motion[0].carry(top_t, tt)
    top_t = top_t + rng.normal(0, 0.001, (n, 4, 3))
    objects["table_top"] = {"type": "table_top", "role": "base", "shape": "rectangle", "positions": np.round(top_t, 4).tolist()}
    objects["platform"] = {"type": "platform", "role": "support", "shape": "rectangle", "static": True,
                           "positions": [[-0.8, -0.5, 0.0], [0.8, -0.5, 0.0], [0.8, 0.5, 0.0], [-0.8, 0.5, 0.0]]}
    agents = {"h1": {"role": "main"}, "h2": {"role": "assistant"}}
    tracks = {"format": "tracks/1", "demo_id": demo_id, "task": "ikea_lack", "fps": fps, "units": "m", "agents": agents,
              "time": np.round(tt, 5).tolist(), "hands": hands, "objects": objects}
    truth.sort(key=lambda s: (s["hand"], s["start"]))
    seg_doc = {"format": "segments/1", "demo_id": demo_id, "task": "ikea_lack", "agents": agents, "segments": truth,
               "leg_order": [f"table_leg{i + 1}" for i in order]}
    return tracks, seg_doc
