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

The flow: :func:`compute` gives the frame-wise distances, ``handmoving``, the object *near* each hand
and ``intouch``; :func:`grip` turns *near* into ``inhand``; :func:`hand2hand` needs ``inhand``.

Examples
--------
A still wrist 2 cm from a table leg, and another agent's wrist 10 cm further away:

>>> import numpy as np
>>> n = 30
>>> t = np.arange(n) / 30
>>> wrist_a = np.tile([0.0, 0.02, 0.0], (n, 1, 1))  # (N, K=1, 3)
>>> wrist_b = np.tile([0.0, 0.12, 0.0], (n, 1, 1))
>>> leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (n, 1, 1))
>>> scene = Scene(t, ["a.right", "b.left"], ["a", "b"], [wrist_a, wrist_b], ["leg"], ["part"],
...               ["segment"], [leg])
>>> config = ParserConfig()
>>> sv = compute(scene, config)
>>> inhand, _ = grip(sv.near, sv.handmoving, sv.known)
>>> inhand[0].tolist(), hand2hand(sv, inhand, scene.hand_agents, config)[0].tolist()
([0, -1], [True, True])
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from ingest.parser import geometry
from ingest.parser.comotion import calibrate_contact, comotion
from ingest.quantile import median

__all__ = [
    "ParserConfig",
    "Scene",
    "StateVariables",
    "interpolate_gaps",
    "regression_speed",
    "regression_slope",
    "hysteresis",
    "keypoint_noise",
    "noise_window",
    "adapted",
    "compute",
    "grip",
    "hand2hand",
    "scene_from_tracks",
]


@dataclass
class ParserConfig:
    """Every threshold of the parser; defaults are the paper's values (Table I) where it gives one.

    A plain dataclass (made at once, no pydantic imported: ``taskkb segment`` runs without it);
    what users give (the settings file of ``taskkb segment --config``, the per-task settings over
    HTTP) is validated by pydantic in :meth:`from_dict`, which also gives the JSON Schema
    (``schemas/parser-settings.schema.json``); values are converted as pydantic does (``"0.06"``
    -> 0.06, ``"false"`` -> False).

    Parameters
    ----------
    moving_speed : float
        m/s; ``handmoving`` is the wrist speed above this (Table I: 0.15 m/s). Also the threshold of
        an object's centre for ``moving(l)``.
    inhand_distance : float
        m; an object is near a hand when its geometry is within this of a keypoint (Table I: 5 cm).
    hand2hand_distance : float
        m; ``hand2hand`` distance between two agents' hands (Table I: 15 cm).
    intouch_distance : float
        m; ``intouch`` distance between two objects (Table I: 3 cm).
    shared_object_handover : bool
        Beyond the paper: two agents' hands holding one object is also ``hand2hand``.
    hand2hand_still : bool
        Beyond the paper: ``hand2hand`` only while both hands are still (the exchange itself).
    speed_half_window : float
        s; half width of the local regression that gives the speed (:func:`regression_speed`).
    adapt_to_noise : bool
        Widen ``speed_half_window`` when the measured keypoint noise needs it (:func:`adapted`).
    moving_speed_low : float
        m/s; the low threshold of :func:`hysteresis`: a motion's onset and end are where the speed
        passes this.
    onset_window : float
        s; how far from a frame above ``moving_speed`` the low threshold extends (0: hysteresis off).
    max_gap : float
        s; the longest tracker dropout that is interpolated (:func:`interpolate_gaps`).
    min_duration : float
        s; shorter action runs are flicker, absorbed by the action before them (the segmenter).
    release_speed : float
        m/s; a moving hand whose distance to the object grows faster than this lets go of it...
    release_fraction : float
        ... once that distance is past this fraction of the hand's contact distance.
    handover_speed : float
        m/s; with ``hand2hand_still``, both hands are slower than this (an exchange is made with
        the hands held still; above ``moving_speed`` so that a noisy still hand counts).
    calibrate_contact : bool
        Beyond the paper: each hand's contact distance is calibrated from its co-motion episodes
        (:mod:`ingest.parser.comotion`), never below ``inhand_distance``; off, it is ``inhand_distance``.
    contact_margin : float
        m; added to the 90th percentile of the co-motion distances.
    contact_max : float
        m; the largest calibrated contact distance, and the farthest a hand may be from an object it
        co-moves with.
    comotion_tolerance : float
        Co-motion: the hand's velocity differs from the object's by less than this fraction of the
        object's speed ...
    comotion_min_duration : float
        s; ... for at least this long.

    Raises
    ------
    ValueError
        If a float setting is negative, infinite or NaN.

    Examples
    --------
    >>> c = ParserConfig()
    >>> c.moving_speed, c.inhand_distance, c.hand2hand_distance, c.intouch_distance
    (0.15, 0.05, 0.15, 0.03)
    >>> ParserConfig.from_dict({"max_gap": -1.0})
    Traceback (most recent call last):
        ...
    ValueError: parser setting max_gap: ParserConfig.max_gap must be a finite number >= 0, got -1.0
    """

    moving_speed: float = 0.15
    inhand_distance: float = 0.05
    hand2hand_distance: float = 0.15
    intouch_distance: float = 0.03
    shared_object_handover: bool = True
    hand2hand_still: bool = True
    speed_half_window: float = 0.1
    adapt_to_noise: bool = True
    moving_speed_low: float = 0.07
    onset_window: float = 0.0
    max_gap: float = 0.5
    min_duration: float = 0.2
    release_speed: float = 0.1
    release_fraction: float = 0.6
    handover_speed: float = 0.25
    calibrate_contact: bool = True
    contact_margin: float = 0.015
    contact_max: float = 0.12
    comotion_tolerance: float = 0.35
    comotion_min_duration: float = 0.3

    #: How pydantic validates this dataclass (:meth:`from_dict`, :meth:`json_schema`).
    __pydantic_config__ = {"extra": "forbid"}  # noqa: RUF012 - read by pydantic, never changed

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and type(value) is int:  # as pydantic made it: 1 -> 1.0 (recorded as such)
                value = float(value)
                object.__setattr__(self, f.name, value)
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ParserConfig.{f.name} must be a finite number >= 0, got {value!r}")

    @classmethod
    def from_dict(cls, data: dict) -> ParserConfig:
        """A config from a mapping of setting names to values (the others keep their defaults).

        Parameters
        ----------
        data : dict
            Setting name -> value; strings are converted (``"0.2"``, ``"false"``), as from
            ``--set name=value``.

        Returns
        -------
        ParserConfig

        Raises
        ------
        ValueError
            If a name is not a setting, or a float setting is negative or not finite.

        Examples
        --------
        >>> c = ParserConfig.from_dict({"moving_speed": "0.2", "adapt_to_noise": "false"})
        >>> c.moving_speed, c.adapt_to_noise
        (0.2, False)
        >>> ParserConfig.from_dict({"speed": 0.2})
        Traceback (most recent call last):
            ...
        ValueError: unknown parser settings ['speed']; known: [...]
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown parser settings {unknown}; known: {sorted(known)}")
        if not data:
            return cls()
        from pydantic import ValidationError

        try:
            return _adapter(cls).validate_python(data)
        except ValidationError as exc:
            err = exc.errors()[0]
            name = ".".join(str(x) for x in err.get("loc", ())) or next(
                (k for k in data if f"ParserConfig.{k} " in err.get("msg", "")), "")
            msg = err.get("msg", "invalid").removeprefix("Value error, ")
            raise ValueError(f"parser setting {name}: {msg}" + ("" if "got" in msg else f", got {data.get(name)!r}")) from None

    def as_dict(self) -> dict:
        """Setting name -> value (what :meth:`from_dict` reads back).

        Examples
        --------
        >>> ParserConfig.from_dict(ParserConfig(min_duration=0.3).as_dict()).min_duration
        0.3
        """
        return asdict(self)

    @classmethod
    def json_schema(cls) -> dict:
        """The JSON Schema of a settings file (``schemas/parser-settings.schema.json``).

        Examples
        --------
        >>> ParserConfig.json_schema()["properties"]["inhand_distance"]["default"]
        0.05
        """
        return _adapter(cls).json_schema()


@functools.cache
def _adapter(cls: type) -> Any:
    """pydantic's TypeAdapter of the dataclass ``cls``, made on first use (pydantic imported then)."""
    from pydantic import TypeAdapter

    return TypeAdapter(cls)


@dataclass
class Scene:
    """Plain arrays the state variables are computed from (one recording or a window of one).

    N frames, H hands, O objects; the lists are parallel (index h or o).

    Attributes
    ----------
    time : ndarray, shape (N,)
        Time stamps, seconds, strictly increasing.
    hand_ids, hand_agents : list of str
        Each hand's id and the agent it belongs to.
    hand_points : list of ndarray, each shape (N, K, 3)
        Each hand's keypoints (the first is the wrist), metres; NaN where lost.
    object_ids : list of str
        The objects' ids.
    object_roles : list of {"part", "base", "support"}
        The rule table's roles (l, b, f in the LACK table).
    object_shapes : list of {"segment", "rectangle"}
        How each object is abstracted (paper III.A, Figure 2).
    object_geoms : list of ndarray, each shape (N, P, 3)
        Each object's 2 end points or 4 corners per frame.
    """

    time: np.ndarray
    hand_ids: list[str]
    hand_agents: list[str]
    hand_points: list[np.ndarray]
    object_ids: list[str]
    object_roles: list[str]
    object_shapes: list[str]
    object_geoms: list[np.ndarray]


@dataclass
class StateVariables:
    """Table I for every frame, except those that depend on the grip (:func:`grip`, :func:`hand2hand`).

    N frames, H hands, O objects; object indices refer to ``Scene.object_ids``.

    Attributes
    ----------
    known : ndarray of bool, shape (N, H)
        The hand is tracked (or its gap was interpolated).
    speed : ndarray, shape (N, H)
        Wrist speed, m/s (:func:`regression_speed`); NaN when unknown.
    handmoving : ndarray of bool, shape (N, H)
        Table I ``handmoving``: the speed above ``moving_speed`` (with :func:`hysteresis`).
    hand_object : ndarray, shape (N, H, O)
        Minimum keypoint-geometry distance, m; inf for supports, and inf where a cheap lower bound
        shows it is above ``10 * inhand_distance``.
    near : ndarray of int, shape (N, H)
        The nearest non-support object within ``inhand_distance``; -1 none, -2 letting go (the
        hand moves away from it faster than ``release_speed``).
    hand_hand : ndarray, shape (N, H, H)
        Minimum keypoint distance between hands of different agents, m; inf for hands of one agent
        and where certainly above ``hand2hand_distance``.
    object_moving : ndarray of bool, shape (N, O)
        The object's centre moves faster than ``moving_speed`` (the rule tables' ``moving(l)``).
    intouch : ndarray of bool, shape (N, O, O)
        Table I ``intouch``: symmetric, False on the diagonal; computed only at frames where o1 or
        o2 is near a hand (False elsewhere), and only for the requested pairs.
    carried : ndarray of bool, shape (N, H, O), optional
        The hand moves rigidly with the object (:func:`ingest.parser.comotion.comotion`): it carries
        it, which :func:`grip` takes as a grasp as much as a stop on it.
    in_contact : ndarray of bool, shape (N, H, O), optional
        The hand is known, within its contact distance of the object and not moving away from it: a
        held object stays held while this holds (:func:`grip`).
    extra : dict
        ``contact`` (per hand, the contact distance used, m) and ``calibration`` (the report of
        :func:`ingest.parser.comotion.calibrate_contact`, empty when the distances were given); not
        used by the parser, and not carried over by :meth:`slice`.
    """

    known: np.ndarray
    speed: np.ndarray
    handmoving: np.ndarray
    hand_object: np.ndarray
    near: np.ndarray
    hand_hand: np.ndarray
    object_moving: np.ndarray
    intouch: np.ndarray
    carried: np.ndarray | None = None
    in_contact: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    def slice(self, a: int, b: int) -> StateVariables:
        """The state variables of frames ``[a, b)`` (numpy views, not copies).

        Examples
        --------
        >>> import numpy as np
        >>> z = np.zeros((10, 1), bool)
        >>> sv = StateVariables(z, z * 0.0, z, np.zeros((10, 1, 0)), z * 0 - 1, np.zeros((10, 1, 1)),
        ...                     np.zeros((10, 0), bool), np.zeros((10, 0, 0), bool))
        >>> sv.slice(2, 5).near.shape
        (3, 1)
        """
        return StateVariables(self.known[a:b], self.speed[a:b], self.handmoving[a:b], self.hand_object[a:b],
                              self.near[a:b], self.hand_hand[a:b], self.object_moving[a:b], self.intouch[a:b],
                              None if self.carried is None else self.carried[a:b],
                              None if self.in_contact is None else self.in_contact[a:b])


def interpolate_gaps(t: np.ndarray, x: np.ndarray, max_gap: float) -> np.ndarray:
    """Fill short runs of NaN by linear interpolation in time.

    A NaN at frame i of a column, between the column's previous valid frame p and next valid frame q,
    becomes ``x[p] + (t[i] - t[p]) / (t[q] - t[p]) * (x[q] - x[p])`` when ``t[q] - t[p] <= max_gap``;
    longer gaps and gaps at either end stay NaN.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds, increasing.
    x : ndarray, shape (N, ...)
        The values; each trailing index is a column interpolated on its own.
    max_gap : float
        Seconds; the longest gap between the tracked frames around a run that is filled.

    Returns
    -------
    ndarray, shape (N, ...)
        ``x`` itself when it has no NaN, else a new array.

    Notes
    -----
    O(N * width), vectorised with running maxima/minima of the valid indices. Tracker dropouts
    (paper section IV: hands blocked by objects) shorter than ``max_gap`` are bridged; longer
    ones make the hand *unknown*.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5) / 10
    >>> x = np.array([0.0, np.nan, 2.0, np.nan, np.nan])
    >>> print(interpolate_gaps(t, x, max_gap=0.5))  # the trailing gap has no frame after it
    [ 0.  1.  2. nan nan]
    >>> print(interpolate_gaps(t, x, max_gap=0.1))  # 0.2 s between frames 0 and 2: too long
    [ 0. nan  2. nan nan]
    """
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
    """Speed of a point from its noisy positions: the norm of the local regression slope.

    ``v_i = |b_i|`` with ``b_i`` the least-squares slope of the positions against time over the frames
    within ``half_window`` seconds of frame i (:func:`regression_slope`).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds, increasing (jittered or with dropped frames).
    p : ndarray, shape (N, 3)
        Positions, metres; NaN frames are left out of the fits.
    half_window : float
        Seconds either side of each frame.

    Returns
    -------
    ndarray, shape (N,)
        m/s; NaN where the slope is undefined (see :func:`regression_slope`).

    Notes
    -----
    O(N * k), k frames per window. The paper's speed ``v_ti = dis(w_ti, w_tj) fps / (t_i - t_j)``
    (III.A) is a two-point difference; a least-squares slope over a window is the same estimate with
    the keypoint noise averaged out, and uses the real time stamps instead of ``1 / fps``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10) / 10
    >>> p = np.stack([0.5 * t, np.zeros(10), np.zeros(10)], axis=1)  # 0.5 m/s along x
    >>> print(np.round(regression_speed(t, p, 0.1), 3))  # the ends have only 2 frames in the window
    [nan 0.5 0.5 0.5 0.5 0.5 0.5 0.5 0.5 nan]
    """
    return np.linalg.norm(regression_slope(t, p, half_window), axis=1)


def regression_slope(t: np.ndarray, p: np.ndarray, half_window: float) -> np.ndarray:
    """Local least-squares slope of each column against time.

    For frame i and the set W_i of frames j with ``|t_j - t_i| <= half_window`` and a finite row,
    with ``d_j = t_j - t_i``: ``b_i = (n S_dp - S_d S_p) / (n S_dd - S_d^2)`` (ordinary least squares of
    ``p_j`` on ``d_j``; n = |W_i|, S the sums over W_i).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds, increasing.
    p : ndarray, shape (N, C)
        Values; a row with any NaN or inf is left out of every fit.
    half_window : float
        Seconds either side of each frame.

    Returns
    -------
    ndarray, shape (N, C)
        Units of ``p`` per second; NaN at frames whose own row is not finite, or whose window has
        fewer than 3 valid rows.

    Notes
    -----
    O(N * k * C), with k = ceil(half_window / smallest frame interval): the sums are accumulated
    over the k frame offsets either side, each a vector operation over all frames; a short window
    (N * (2k + 1) <= 4096, the online parser's) is summed from one gather instead, with the same bits.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10) / 10
    >>> p = (0.5 * t)[:, None]
    >>> p[4] = np.nan  # a lost frame: its neighbours keep only 2 frames in their windows
    >>> print(np.round(regression_slope(t, p, 0.1), 3).ravel())
    [nan 0.5 0.5 nan nan nan 0.5 0.5 0.5 nan]
    """
    n = t.size
    dts = np.diff(t)
    min_dt = float(dts.min()) if dts.size else 1.0
    k = max(1, int(math.ceil(half_window / max(min_dt, 1e-6))))
    k = min(k, n - 1) if n > 1 else 0
    ok_p = np.isfinite(p).all(axis=1)
    pz = np.where(ok_p[:, None], p, 0.0)
    if n * (2 * k + 1) <= _GATHER_MAX:
        sw, st, stt, sp, stp = _window_sums_gathered(t, ok_p, pz, half_window, k)
    else:
        sw, st, stt, sp, stp = _window_sums_by_offset(t, ok_p, pz, half_window, k)
    var = stt * sw - st * st
    good = ok_p & (sw >= 3) & (var > 1e-12)
    slope = (sw[:, None] * stp - st[:, None] * sp) / np.where(good, var, 1.0)[:, None]
    return np.where(good[:, None], slope, np.nan)


#: Windows up to this many (frame, offset) pairs are summed in one gather (the online parser's short
#: windows: fewer numpy calls); longer ones offset by offset (less memory, faster at that size).
_GATHER_MAX = 4096


def _window_sums_by_offset(t: np.ndarray, ok_p: np.ndarray, pz: np.ndarray, half_window: float,
                           k: int) -> tuple[np.ndarray, ...]:
    """The sums of :func:`regression_slope` (n, S_d, S_dd, S_p, S_dp), accumulated offset by offset."""
    n, c = pz.shape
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
    return sw, st, stt, sp, stp


def _window_sums_gathered(t: np.ndarray, ok_p: np.ndarray, pz: np.ndarray, half_window: float,
                          k: int) -> tuple[np.ndarray, ...]:
    """The same sums from one (2k + 1, n) gather. The offsets are on axis 0, which numpy reduces in
    order, so the sums are bit for bit those of :func:`_window_sums_by_offset` (0 where it skips)."""
    n = t.size
    j = np.arange(-k, k + 1)[:, None] + np.arange(n)[None, :]
    jc = np.minimum(np.maximum(j, 0), n - 1)
    dt = t[jc] - t[None, :]
    w = (((j >= 0) & (j < n)) & (np.abs(dt) <= half_window + 1e-9) & ok_p[jc]).astype(float)
    wdt = w * dt
    near = pz[jc]
    return (w.sum(axis=0), wdt.sum(axis=0), (wdt * dt).sum(axis=0), (w[:, :, None] * near).sum(axis=0),
            (wdt[:, :, None] * near).sum(axis=0))


def hysteresis(t: np.ndarray, x: np.ndarray, high: float, low: float, window: float) -> np.ndarray:
    """Double-threshold test with a time limit (hysteresis thresholding).

    A frame is on when ``x > high``, or when ``x > low`` and a frame with ``x > high`` is reachable
    through frames above ``low`` within ``window`` seconds. This places a motion's onset and end where
    the speed leaves the noise floor, not where it crosses the decision threshold.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds, increasing.
    x : ndarray, shape (N,)
        The signal (a speed); NaN counts as below both thresholds.
    high, low : float
        The thresholds; a ``low`` above ``high`` acts as ``high``.
    window : float
        Seconds; how far from a frame above ``high`` the low threshold applies (0: only ``x > high``).

    Returns
    -------
    ndarray of bool, shape (N,)

    Notes
    -----
    O(N): the nearest frame above ``high`` before and after each frame, and the runs of frames
    above ``low``, by running maxima/minima. The double threshold is Canny's edge linking (Canny,
    "A computational approach to edge detection", IEEE TPAMI 1986), here in one dimension with a time
    limit. Beyond the paper, whose ``handmoving`` is a single threshold (Table I).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(8) * 0.1
    >>> x = np.array([0, 0.1, 0.2, 0.3, 0.2, 0.1, 0.05, 0])
    >>> hysteresis(t, x, high=0.25, low=0.08, window=0.0).astype(int).tolist()
    [0, 0, 0, 1, 0, 0, 0, 0]
    >>> hysteresis(t, x, high=0.25, low=0.08, window=0.1).astype(int).tolist()
    [0, 0, 1, 1, 1, 0, 0, 0]
    >>> hysteresis(t, x, high=0.25, low=0.08, window=1.0).astype(int).tolist()
    [0, 1, 1, 1, 1, 1, 0, 0]
    """
    n = t.size
    xv = np.nan_to_num(x, nan=-np.inf)
    hi = xv > high
    lo = xv > min(low, high)
    idx = np.arange(n)
    run = np.cumsum(np.r_[True, lo[1:] != lo[:-1]]) if n else idx  # ids of runs of lo / not lo
    nxt = np.minimum.accumulate(np.where(hi, idx, n)[::-1])[::-1]
    prv = np.maximum.accumulate(np.where(hi, idx, -1))
    nc, pc = np.minimum(nxt, n - 1), np.maximum(prv, 0)  # in range (nxt >= 0, prv < n)
    tn, tp = t[nc], t[pc]
    ok_n = (nxt < n) & (run[nc] == run) & (tn - t <= window + 1e-9)
    ok_p = (prv >= 0) & (run[pc] == run) & (t - tp <= window + 1e-9)
    return hi | (lo & (ok_n | ok_p))


def keypoint_noise(t: np.ndarray, points: list[np.ndarray]) -> float:
    """Robust estimate of the per-coordinate keypoint noise, in metres.

    ``sigma = 1.4826 * median |w_{i+1} - 2 w_i + w_{i-1}| / sqrt(6)`` over the wrists' coordinates:
    the second difference of white noise of std sigma has std ``sigma * sqrt(6)``, and 1.4826 makes
    the median absolute value a consistent estimate of a Gaussian's std. Hands are still or slow
    most of the time, so the median sees mostly noise.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps (unused: the second differences are per frame).
    points : list of ndarray, each shape (N, K, 3)
        Each hand's keypoints; only the wrist (keypoint 0) is used, frames with NaN left out.

    Returns
    -------
    float
        The estimate; 0.0 when fewer than 10 coordinate differences are available.

    Notes
    -----
    O(N * H). The median-absolute-deviation scale estimate (Hampel, "The influence curve and its
    role in robust estimation", JASA 1974), applied to second differences to remove the motion.
    Beyond the paper.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> wrist = np.array([0.1, 0.2, 0.3]) + rng.normal(0, 0.003, (300, 1, 3))  # 3 mm noise
    >>> round(keypoint_noise(np.arange(300) / 30, [wrist]), 4)
    0.0027
    """
    vals = []
    for p in points:
        w = p[:, 0, :]
        d2 = w[2:] - 2 * w[1:-1] + w[:-2]
        vals.append(np.abs(d2[np.isfinite(d2).all(axis=1)]).ravel())
    allv = np.concatenate(vals) if vals else np.zeros(0)
    if allv.size < 10:
        return 0.0
    return float(1.4826 * median(allv) / math.sqrt(6.0))


def noise_window(sigma: float, fps: float, config: ParserConfig) -> float:
    """Half window (s) of the speed regression that keeps a still, noisy hand below the threshold.

    The regression slope of white noise of std sigma over a window of ``+-h`` at ``fps`` has std
    ``sigma / sqrt(sum dt^2)`` with ``sum dt^2 ~ (2/3) h^3 fps``; asking that 4 standard deviations
    stay below ``0.8 * moving_speed`` gives ``h = (37.5 sigma^2 / (moving_speed^2 fps))^(1/3)``.

    Parameters
    ----------
    sigma : float
        Keypoint noise, m (:func:`keypoint_noise`).
    fps : float
        Frame rate, frames per second.
    config : ParserConfig
        Gives ``moving_speed`` and the floor ``speed_half_window``.

    Returns
    -------
    float
        ``h`` capped at 0.5 s, and never below ``config.speed_half_window``; that floor when sigma,
        fps or ``moving_speed`` is not positive.

    Notes
    -----
    O(1). The variance of a least-squares slope is sigma^2 / sum (dt - mean dt)^2. Beyond the paper.

    Examples
    --------
    >>> config = ParserConfig()
    >>> noise_window(0.003, 30.0, config)  # 3 mm at 30 fps: the default 0.1 s is enough
    0.1
    >>> round(noise_window(0.01, 30.0, config), 3)  # 1 cm needs a wider window
    0.177
    """
    if sigma <= 0 or fps <= 0 or config.moving_speed <= 0:
        return config.speed_half_window
    h = (37.5 * sigma * sigma / (config.moving_speed ** 2 * fps)) ** (1.0 / 3.0)
    return max(config.speed_half_window, min(h, 0.5))


def adapted(config: ParserConfig, scene: Scene) -> ParserConfig:
    """The config with ``speed_half_window`` widened for the scene's measured keypoint noise.

    ``speed_half_window = noise_window(keypoint_noise(scene), fps)``, with fps from the median frame
    interval (30 when there is a single frame).

    Parameters
    ----------
    config : ParserConfig
        Returned unchanged when ``adapt_to_noise`` is off.
    scene : Scene
        The recording whose wrist noise is measured.

    Returns
    -------
    ParserConfig
        A copy with ``adapt_to_noise`` off, so that it is applied once.

    Notes
    -----
    O(N * H). Beyond the paper.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(30) / 30
    >>> rng = np.random.default_rng(0)
    >>> wrist = np.array([0.0, 0.2, 0.0]) + rng.normal(0, 0.01, (30, 1, 3))  # 1 cm noise
    >>> leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (30, 1, 1))
    >>> scene = Scene(t, ["a.right"], ["a"], [wrist], ["leg"], ["part"], ["segment"], [leg])
    >>> c = adapted(ParserConfig(), scene)
    >>> round(c.speed_half_window, 2), c.adapt_to_noise
    (0.19, False)
    """
    if not config.adapt_to_noise:
        return config
    t = scene.time
    fps = 1.0 / median(np.diff(t)) if t.size > 1 else 30.0
    h = noise_window(keypoint_noise(t, scene.hand_points), fps, config)
    return replace(config, speed_half_window=h, adapt_to_noise=False)


def _speeds(t: np.ndarray, points: np.ndarray, half_window: float) -> np.ndarray:
    """(N, G): :func:`regression_speed` of each of G point tracks, ``points`` (N, G, 3); tracks with
    no lost frame (objects) in one regression over all their columns, which fits each column alike."""
    n, g = points.shape[:2]
    if not np.isfinite(points).all():
        return np.stack([regression_speed(t, points[:, k], half_window) for k in range(g)], axis=1).reshape(n, g)
    return np.linalg.norm(regression_slope(t, points.reshape(n, 3 * g), half_window).reshape(n, g, 3), axis=2)


def _bounding_spheres(geoms: list[np.ndarray], n: int) -> tuple[np.ndarray, np.ndarray]:
    """(centres (N, O, 3), radii (N, O)): per frame, each object's vertex mean and its farthest vertex
    from it; objects with the same number of vertices in one vector operation."""
    centres, radii = np.empty((n, len(geoms), 3)), np.empty((n, len(geoms)))
    for size in sorted({g.shape[1] for g in geoms}):
        idx = [o for o, g in enumerate(geoms) if g.shape[1] == size]
        for lo in range(0, n, _BLOCK):  # in blocks of frames: small temporaries, their memory reused
            f = slice(lo, lo + _BLOCK)
            g = np.stack([geoms[o][f] for o in idx], axis=1)  # (B, G, P, 3)
            # sums over the small axes written out: numpy's reductions over them are slow (same result)
            c = g[:, :, 0].copy()
            for k in range(1, size):
                c += g[:, :, k]
            c /= size
            d = g - c[:, :, None]
            far = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]  # (B, G, P)
            r = far[:, :, 0].copy()
            for k in range(1, size):
                np.maximum(r, far[:, :, k], out=r)
            centres[f, idx] = c
            radii[f, idx] = np.sqrt(r)
    return centres, radii


#: Frames per block where a step's temporaries are many per frame (the bounding spheres).
_BLOCK = 4096


class _Batches:
    """Geometry work gathered per kind (a shape, a pair of shapes) and done in one vector call per
    kind: the per-call overhead of numpy paid once, not once per hand-object or object pair."""

    def __init__(self) -> None:
        self._parts: dict[tuple, list[tuple[Any, np.ndarray, np.ndarray]]] = {}

    def add(self, kind: tuple, tag: Any, x: np.ndarray, y: np.ndarray) -> None:
        """Queue the rows ``x``, ``y`` (same length) of one pair, known by ``tag``."""
        self._parts.setdefault(kind, []).append((tag, x, y))

    def run(self, f: Callable[[tuple, np.ndarray, np.ndarray], np.ndarray]) -> Iterator[tuple[tuple, Any, np.ndarray]]:
        """(kind, tag, f's result on that pair's rows) for every pair queued, ``f`` called once per kind."""
        for kind, parts in self._parts.items():
            d = f(kind, np.concatenate([x for _, x, _ in parts]), np.concatenate([y for _, _, y in parts]))
            bounds = np.cumsum([0, *(x.shape[0] for _, x, _ in parts)])
            for (tag, _, _), lo, hi in zip(parts, bounds[:-1], bounds[1:], strict=True):
                yield kind, tag, d[lo:hi]


def compute(scene: Scene, config: ParserConfig, pairs: set[tuple[int, int]] | None = None,
            contact: np.ndarray | None = None, frames: slice | None = None) -> StateVariables:
    """The state variables of Table I over all frames of a scene.

    Per hand: gaps interpolated (:func:`interpolate_gaps`), the wrist speed (:func:`regression_speed`)
    and ``handmoving`` (:func:`hysteresis` of it); per hand and object the minimum keypoint-geometry
    distance (:func:`geometry.points_shape <ingest.parser.geometry.points_shape>`), giving the nearest
    object within ``inhand_distance``, or -2 while the hand moves away from it (the distance grows
    faster than ``release_speed`` past ``release_fraction * inhand_distance``); ``intouch`` per object
    pair, ``hand_hand`` per pair of hands of different agents, and ``object_moving``.

    Parameters
    ----------
    scene : Scene
        The arrays (a recording or a window of one).
    config : ParserConfig
        The thresholds (used as given: see :func:`adapted`).
    pairs : set of (int, int), optional
        Object index pairs ``(a, b)``, ``a < b``, for which ``intouch`` is computed: the ones the
        rules read (:func:`ingest.parser.rules.touch_pairs`). All pairs by default.
    contact : ndarray, shape (H,), optional
        Each hand's contact distance, m; calibrated on the scene by default.
    frames : slice, optional
        The frames whose ``intouch`` and ``hand_hand`` are wanted (all by default; elsewhere False and
        inf): the online parser labels only part of its window, and both are per frame.

    Returns
    -------
    StateVariables

    Notes
    -----
    O(N * (H * O * K + O^2 + H^2 * K^2)) in the worst case. Exact distances are needed only up to a
    cap, so frames where a cheap lower bound (centre distance minus both radii) exceeds it are
    skipped; ``intouch`` is computed only at frames where one of the two objects is near a hand.
    Paper III.A, Table I (thresholds 0.15 m/s, 5 cm, 15 cm, 3 cm); the release (-2), the
    hysteresis and ``object_moving`` are beyond the paper.

    Examples
    --------
    A still wrist 2 cm from a leg lying 1 cm above the table:

    >>> import numpy as np
    >>> n = 30
    >>> t = np.arange(n) / 30
    >>> wrist = np.tile([0.0, 0.02, 0.0], (n, 1, 1))
    >>> leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (n, 1, 1))
    >>> table = np.tile([[-1.0, -1, -0.01], [1, -1, -0.01], [1, 1, -0.01], [-1, 1, -0.01]], (n, 1, 1))
    >>> scene = Scene(t, ["a.right"], ["a"], [wrist], ["leg", "table"], ["part", "support"],
    ...               ["segment", "rectangle"], [leg, table])
    >>> sv = compute(scene, ParserConfig())
    >>> bool(sv.known.all()), bool(sv.handmoving.any()), int(sv.near[0, 0]), bool(sv.intouch[0, 0, 1])
    (True, False, 0, True)
    >>> print(np.round(sv.hand_object[0, 0], 3))  # the support is never held: inf
    [0.02  inf]
    """
    t = scene.time
    n, nh, no = t.size, len(scene.hand_ids), len(scene.object_ids)
    points = [interpolate_gaps(t, hp, config.max_gap) for hp in scene.hand_points]
    known = np.stack([~np.isnan(hp[:, 0, :]).any(axis=1) for hp in points], axis=1) if nh else np.zeros((n, 0), bool)
    speed = (np.stack([regression_speed(t, hp[:, 0, :], config.speed_half_window) for hp in points], axis=1)
             if nh else np.zeros((n, 0)))
    handmoving = np.stack([hysteresis(t, s, config.moving_speed, config.moving_speed_low, config.onset_window)
                           for s in speed.T], axis=1) if nh else np.zeros((n, 0), bool)

    # Exact distances are only needed up to `cap` (in-hand test, and the release slope which is capped
    # there): frames where a cheap lower bound (wrist-to-centre minus both radii) exceeds it are skipped.
    cap = 10 * config.inhand_distance
    hand_object = np.full((n, nh, no), np.inf)
    reach = [np.sqrt(np.nan_to_num(((hp - hp[:, :1]) ** 2).sum(-1), nan=0.0).max(axis=1)) for hp in points]
    # Each object's bounding sphere per frame: its vertices' mean and the farthest vertex from it.
    centres, radii = _bounding_spheres(scene.object_geoms, n)
    held = _Batches()  # the distances of every hand-object pair, one geometry call per kind of shape
    parts = [o for o in range(no) if scene.object_roles[o] != "support"]
    for h in range(nh):
        d = points[h][:, None, 0] - centres[:, parts]
        lower = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]) - radii[:, parts] - reach[h][:, None]
        for c, o in enumerate(parts):
            rows = np.flatnonzero(~(lower[:, c] > cap))  # NaN wrists included: they give NaN -> inf below
            if rows.size:
                held.add((scene.object_shapes[o], points[h].shape[1]), (rows, h, o), points[h][rows],
                         scene.object_geoms[o][rows])
    for _, (rows, h, o), d in held.run(lambda key, p, g: geometry.points_shape(p, key[0], g)):
        hand_object[rows, h, o] = np.where(np.isnan(d), np.inf, d)
    object_speed = _speeds(t, centres, config.speed_half_window)
    object_speed = np.nan_to_num(object_speed, nan=0.0)
    object_moving = object_speed > config.moving_speed

    # The rate at which each hand-object distance changes, for the pairs that ever come within
    # contact_max (the others are never held): co-motion keeps it near zero, letting go makes it grow.
    reach_cap = max(config.contact_max, config.inhand_distance)
    cols = [(h, o) for h in range(nh) for o in range(no) if (hand_object[:, h, o] < reach_cap).any()]
    rate = np.zeros((n, nh, no))
    if cols:
        capped = np.stack([np.minimum(hand_object[:, h, o], cap) for h, o in cols], axis=1)
        r = regression_slope(t, capped, config.speed_half_window)
        for c, (h, o) in enumerate(cols):
            rate[:, h, o] = r[:, c]
    rate = np.nan_to_num(rate, nan=0.0)

    # Holding follows co-motion: a hand that keeps its distance to a moving object carries it; that
    # distance while it does calibrates the hand's contact distance (comotion.py).
    comoving = comotion(t, hand_object, rate, object_speed, object_moving, config.contact_max,
                        config.comotion_tolerance, config.comotion_min_duration)
    calibration: dict = {}
    if contact is None:
        if config.calibrate_contact:
            contact, calibration = calibrate_contact(hand_object, comoving, list(scene.hand_ids), config.inhand_distance,
                                                     config.contact_margin, config.contact_max)
        else:
            contact = np.full(nh, config.inhand_distance)
    contact = np.asarray(contact, dtype=float)

    # Receding: the hand moves away from the object (the distance grows faster than release_speed).
    receding = ((rate > config.release_speed) & handmoving[:, :, None]
                & (hand_object > config.release_fraction * contact[None, :, None]))
    in_contact = (hand_object < contact[None, :, None]) & ~receding & known[:, :, None]
    if no:
        nearest = hand_object.argmin(axis=2)
        near_d = np.take_along_axis(hand_object, nearest[..., None], axis=2)[..., 0]
        near = np.where(known & (near_d < contact[None, :]), nearest, -1)
        rec_near = np.take_along_axis(receding, np.clip(near, 0, None)[..., None], axis=2)[..., 0] & (near >= 0)
        near = np.where(rec_near, -2, near)
    else:
        near = np.full((n, nh), -1)

    # intouch matters only where one of the two objects is in a hand, so it is computed on the frames
    # where one of them is near a hand (False elsewhere): most object pairs are far from every hand.
    intouch = np.zeros((n, no, no), bool)
    near_any = in_contact.any(axis=1)  # (N, O): a held object need not be the nearest
    touch = _Batches()
    wanted = np.zeros(n, bool)
    wanted[frames if frames is not None else slice(None)] = True  # intouch and hand_hand are per frame
    near_any &= wanted[:, None]
    for a in range(no):
        for b in range(a + 1, no):
            if pairs is not None and (a, b) not in pairs:
                continue
            rows = np.flatnonzero(near_any[:, a] | near_any[:, b])
            # and where the bounding spheres come within intouch_distance (convex shapes lie inside theirs)
            apart = np.sqrt(((centres[rows, a] - centres[rows, b]) ** 2).sum(-1)) - radii[rows, a] - radii[rows, b]
            rows = rows[~(apart > config.intouch_distance + 1e-9)]
            if rows.size:
                touch.add((scene.object_shapes[a], scene.object_shapes[b]), (rows, a, b),
                          scene.object_geoms[a][rows], scene.object_geoms[b][rows])
    for _, (rows, a, b), d in touch.run(lambda key, ga, gb: geometry.shape_shape(key[0], ga, key[1], gb)):
        intouch[rows, a, b] = intouch[rows, b, a] = d < config.intouch_distance

    hand_hand = np.full((n, nh, nh), np.inf)
    for h1 in range(nh):
        for h2 in range(h1 + 1, nh):
            if scene.hand_agents[h1] != scene.hand_agents[h2]:
                wrists = np.sqrt(((points[h1][:, 0] - points[h2][:, 0]) ** 2).sum(-1))
                rows = np.flatnonzero(~(wrists - reach[h1] - reach[h2] > config.hand2hand_distance) & wanted)
                if rows.size == 0:
                    continue
                d = geometry.points_points(points[h1][rows], points[h2][rows])
                hand_hand[rows, h1, h2] = hand_hand[rows, h2, h1] = np.where(np.isnan(d), np.inf, d)
    return StateVariables(known, speed, handmoving, hand_object, near, hand_hand, object_moving, intouch,
                          carried=comoving, in_contact=in_contact,
                          extra={"contact": contact, "calibration": calibration})


def grip(near: np.ndarray, handmoving: np.ndarray, known: np.ndarray, carry: np.ndarray | None = None,
         carried: np.ndarray | None = None, in_contact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Table I ``inhand`` from the objects near each hand: a grip needs a stop, or co-motion.

    A hand takes hold of the object nearest to it when it *stops* there (a hand passing by an object
    does not hold it) or moves rigidly with it (``carried``: it carries it); a stop anywhere in the
    run of frames the object stays nearest counts. It keeps the object while it stays in contact with
    it (``in_contact``), even when another object comes nearer (a leg handed over next to a mounted
    one). While the hand is unknown (a long dropout) the grip is kept: a hand found in contact with
    the same object after the dropout still holds it. A hand letting go (``near == -2``, or out of
    contact) holds nothing, and must stop again to hold.

    Parameters
    ----------
    near : ndarray of int, shape (N, H)
        ``StateVariables.near``: the nearest object within contact distance, -1 none, -2 letting go.
    handmoving : ndarray of bool, shape (N, H)
    known : ndarray of bool, shape (N, H)
    carry : ndarray of int, shape (H, 3) or (H,), optional
        The grip state before the first frame, as returned (so that the online parser can run this
        on consecutive chunks); an (H,) array gives just the held objects (-1 none, the default).
    carried : ndarray of bool, shape (N, H, O), optional
        ``StateVariables.carried``: the hand co-moves with the object.
    in_contact : ndarray of bool, shape (N, H, O), optional
        ``StateVariables.in_contact``; without it an object is kept while it is the nearest.

    Returns
    -------
    inhand : ndarray of int, shape (N, H)
        The held object's index, -1 for none (and for unknown frames).
    carry : ndarray of int, shape (H, 3)
        The grip state after the last frame (held object, nearest object, whether the hand stopped
        on or carried it), for the next chunk.

    Notes
    -----
    O(N * H), one pass over the frames per hand. Paper III.A, Table I ``inhand`` ("the finger of the
    hand is attached around an object and finger-hand distance < 5 cm"); the stop, the co-motion and
    the contact that keeps a grip are this implementation's reading of "attached".

    Examples
    --------
    >>> import numpy as np
    >>> near = np.array([[-1], [0], [0], [0], [-1]])  # one hand passes near object 0 ...
    >>> moving = np.array([[True], [True], [False], [False], [False]])  # ... and stops at frame 2
    >>> inhand, carry = grip(near, moving, np.ones((5, 1), bool))
    >>> inhand.ravel().tolist(), carry[:, 0].tolist()
    ([-1, -1, 0, 0, -1], [-1])
    >>> grip(near[1:2], moving[1:2], np.ones((1, 1), bool), carry=np.array([0]))[0].tolist()  # held before
    [[0]]
    """
    n, nh = near.shape
    if carry is None:
        state = np.full((nh, 3), -1)
        state[:, 2] = 0
    else:
        c = np.asarray(carry).reshape(nh, -1)
        state = c.copy() if c.shape[1] == 3 else np.stack([c[:, 0], c[:, 0], (c[:, 0] >= 0).astype(int)], axis=1)
    inhand = np.full((n, nh), -1)
    stop = ~handmoving
    for h in range(nh):
        held, cand, ok = (int(x) for x in state[h])
        nr, kn, st = near[:, h].tolist(), known[:, h].tolist(), stop[:, h].tolist()
        cr = carried[:, h] if carried is not None else None
        ic = in_contact[:, h] if in_contact is not None else None
        out = [-1] * n
        for i in range(n):
            if not kn[i]:
                continue  # unknown: the grip and the run go on
            o = nr[i]
            if held >= 0 and o >= 0 and o != held and cr is not None and cr[i, o]:
                held = o  # it carries another object now: the one that moves with it
            if held >= 0:
                if (ic[i, held] if ic is not None else o == held):
                    out[i] = held
                    continue
                held = -1
            if o != cand:
                cand, ok = o, 0
            if o >= 0 and not ok and (st[i] or (cr is not None and cr[i, o])):
                ok = 1
            if o >= 0 and ok:
                held = o
                out[i] = held
        inhand[:, h] = out
        state[h] = (held, cand, ok)
    return inhand, state


def hand2hand(sv: StateVariables, inhand: np.ndarray, agents: list[str], config: ParserConfig,
              roles: list[str] | None = None, before: np.ndarray | None = None) -> np.ndarray:
    """Table I ``hand2hand`` per hand: in a handover with some hand of another agent.

    For hands h1, h2 of different agents, both known: ``hand_hand < hand2hand_distance`` while one of
    the two holds an object, or (``shared_object_handover``) both hold the same object; with
    ``hand2hand_still``, only while neither hand moves. A hand is ``hand2hand`` when it is so with
    at least one other hand.

    Parameters
    ----------
    sv : StateVariables
        Gives ``hand_hand``, ``handmoving`` and ``known``.
    inhand : ndarray of int, shape (N, H)
        From :func:`grip`.
    agents : list of str
        Each hand's agent (``Scene.hand_agents``).
    config : ParserConfig
    roles : list of str, optional
        Each object's role (``Scene.object_roles``): only a part is handed over by two hands holding
        it (two agents carrying the base together, turning the table, is no handover). Any object
        by default.
    before : ndarray of int, shape (H,), optional
        The object each hand held before the first frame (the online parser's chunks). A hand the
        tracker lost goes on holding what it held (:func:`grip` keeps its grip), so a shared object
        stays shared through one hand's dropout.

    Returns
    -------
    ndarray of bool, shape (N, H)

    Notes
    -----
    O(N * H^2). Paper III.A, Table I: "the distance between hand1 to hand2 < 15 cm, and at least one
    of hands has an object inhand"; the shared object and the stillness are beyond the paper (long
    objects are handed over with the hands 0.3-0.4 m apart).

    Examples
    --------
    Two agents' still hands 10 cm apart, the first holding object 0:

    >>> import numpy as np
    >>> n = 30
    >>> t = np.arange(n) / 30
    >>> hands = [np.tile([0.0, 0.02, 0.0], (n, 1, 1)), np.tile([0.0, 0.12, 0.0], (n, 1, 1))]
    >>> leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (n, 1, 1))
    >>> scene = Scene(t, ["a.right", "b.left"], ["a", "b"], hands, ["leg"], ["part"], ["segment"], [leg])
    >>> config = ParserConfig()
    >>> sv = compute(scene, config)
    >>> inhand, _ = grip(sv.near, sv.handmoving, sv.known)
    >>> inhand[0].tolist(), hand2hand(sv, inhand, scene.hand_agents, config)[0].tolist()
    ([0, -1], [True, True])
    """
    n, nh = inhand.shape
    out = np.zeros((n, nh), bool)
    # Held through dropouts: the last known frame's object (or `before`) at unknown frames.
    idx = np.arange(n)[:, None]
    last = np.maximum.accumulate(np.where(sv.known, idx, -1), axis=0)
    start = np.full(nh, -1) if before is None else np.asarray(before).reshape(nh)
    kept = np.where(last >= 0, inhand[np.clip(last, 0, None), np.arange(nh)], start[None, :]) if n else inhand
    for h1 in range(nh):
        for h2 in range(h1 + 1, nh):
            if agents[h1] == agents[h2]:
                continue
            holding = (inhand[:, h1] >= 0) | (inhand[:, h2] >= 0)
            pair = (sv.hand_hand[:, h1, h2] < config.hand2hand_distance) & holding & sv.known[:, h1] & sv.known[:, h2]
            if config.shared_object_handover:
                shared = (kept[:, h1] >= 0) & (kept[:, h1] == kept[:, h2]) & (sv.known[:, h1] | sv.known[:, h2])
                if roles is not None:
                    shared &= np.array([r == "part" for r in roles] + [False])[kept[:, h1]]
                pair |= shared
            if config.hand2hand_still:
                # still: below handover_speed (a hand holding still in an exchange, noise included)
                slow = np.nan_to_num(sv.speed, nan=0.0) < config.handover_speed  # a lost hand: as handmoving, not moving
                pair &= slow[:, h1] & slow[:, h2]
            out[:, h1] |= pair
            out[:, h2] |= pair
    return out


def scene_from_tracks(tracks) -> Scene:  # noqa: ANN001 - ingest.formats.Tracks (kept import-light)
    """The arrays of a validated ``tracks/1`` document, in document order.

    Parameters
    ----------
    tracks : ingest.formats.Tracks

    Returns
    -------
    Scene
        Hands and objects in the document's order; static objects are broadcast over the frames.

    Notes
    -----
    O(H + O): the arrays are the document's, not copied (object geometries as float arrays).

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> doc = {"format": "tracks/1", "demo_id": "d1", "task": "t", "fps": 10, "agents": {"a": {"role": "main"}},
    ...        "time": [0.0, 0.1],
    ...        "hands": {"a.right": {"agent": "a", "side": "right", "keypoints": ["wrist"],
    ...                              "positions": [[[0.0, 0.0, 0.1]], None]}},
    ...        "objects": {"leg": {"type": "table_leg", "role": "part", "shape": "segment", "static": True,
    ...                            "positions": [[0.0, 0.0, 0.0], [0.4, 0.0, 0.0]]}}}
    >>> scene = scene_from_tracks(parse_document(doc))
    >>> scene.hand_ids, scene.hand_agents, scene.object_roles, scene.object_geoms[0].shape
    (['a.right'], ['a'], ['part'], (2, 2, 3))
    >>> bool(np.isnan(scene.hand_points[0][1]).all())  # the lost frame
    True
    """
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
