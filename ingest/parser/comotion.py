"""Holding from what the data shows: rigid co-motion of a hand and an object, and the per-recording
hand-object contact distance calibrated from it.

The paper's fixed 5 cm in-hand distance (Table I) assumes fingertip keypoints on the object. Motion
capture gives a hand segment's origin 4-6 cm off the object, a vision pipeline a noisy wrist. What
does not depend on where the tracker puts the hand: while a hand carries an object, the two move
together (the hand's velocity is the object's) and their distance stays what the grip makes it.

- :func:`comotion` marks, per frame, hand and object, that rigid co-motion: the object moves
  (``object_moving``), the hand is within ``contact_max`` of it and the hand's velocity differs from the
  object's by less than ``comotion_tolerance`` of the object's speed, for at least
  ``comotion_min_duration`` seconds in a row.
- :func:`calibrate_contact` takes the hand-object distance over those episodes: its 90th percentile
  plus ``contact_margin`` is the hand's contact distance (never below the paper's ``inhand_distance``,
  never above ``contact_max``). A hand without episodes gets the recording's (all hands' episodes
  pooled), a recording without any the paper's ``inhand_distance``.

Examples
--------
A hand 4.5 cm off a rod carries it along x for a second: its contact distance becomes 6 cm.

>>> import numpy as np
>>> t = np.arange(60) / 30
>>> speed = np.where((t >= 0.5) & (t < 1.5), 0.4, 0.0)[:, None]  # (N, O=1)
>>> dist = np.full((60, 1, 1), 0.045)
>>> co = comotion(t, dist, np.zeros_like(dist), speed, speed > 0.15, contact_max=0.12, tolerance=0.35,
...               min_duration=0.3)
>>> int(co.sum())
30
>>> contact, report = calibrate_contact(dist, co, ["a.right"], inhand_distance=0.05, margin=0.015, contact_max=0.12)
>>> contact.round(3).tolist(), report["a.right"]["source"]
([0.06], 'own')
"""

from __future__ import annotations

import numpy as np

from ingest.quantile import percentile

__all__ = ["comotion", "calibrate_contact", "contact_rule"]


def _long_runs(t: np.ndarray, mask: np.ndarray, min_duration: float) -> np.ndarray:
    """``mask`` (N, C) with the runs of True spanning less than ``min_duration`` seconds cleared."""
    n = t.size
    out = np.zeros_like(mask)
    idx = np.arange(n)
    for c in range(mask.shape[1]):
        m = mask[:, c]
        if not m.any():
            continue
        edges = np.diff(np.r_[0, m.astype(np.int8), 0])
        starts, ends = idx[edges[:-1] == 1], np.flatnonzero(edges[1:] == -1)
        keep = (t[ends] - t[starts]) >= min_duration - 1e-9
        for s, e in zip(starts[keep], ends[keep], strict=True):
            out[s : e + 1, c] = True
    return out


def comotion(t: np.ndarray, hand_object: np.ndarray, rate: np.ndarray, object_speed: np.ndarray,
             object_moving: np.ndarray, contact_max: float, tolerance: float, min_duration: float) -> np.ndarray:
    """Frames where a hand moves rigidly with an object (it carries it).

    Hand h co-moves with object o at frame i when o moves (``object_moving``), h is within
    ``contact_max`` of o and their distance changes by less than ``tolerance * |v_o|`` (a rigid
    motion, turns included, keeps every distance), in a run of such frames at least
    ``min_duration`` seconds long.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds.
    hand_object : ndarray, shape (N, H, O)
        Hand-object distances, m (inf where far or unknown).
    rate : ndarray, shape (N, H, O)
        Their rate of change, m/s (a local regression slope).
    object_speed : ndarray, shape (N, O)
        m/s.
    object_moving : ndarray of bool, shape (N, O)
    contact_max : float
        m; farther hands never carry the object.
    tolerance : float
        The largest distance rate, as a fraction of the object's speed.
    min_duration : float
        s; shorter runs are coincidences (a hand passing by).

    Returns
    -------
    ndarray of bool, shape (N, H, O)

    Notes
    -----
    O(N * H * O). Beyond the paper, whose in-hand test is a fixed distance (Table I): carrying is
    rigid co-motion, whatever the offset of the tracked point from the object.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4) / 10
    >>> d = np.array([[0.04, 0.04], [0.04, 0.09], [0.04, 0.14], [0.04, 0.19]])[:, :, None]  # (N, H=2, O=1)
    >>> rate = np.array([[0.0, 0.5]] * 4)[:, :, None]  # the second hand stays behind
    >>> comotion(t, d, rate, np.full((4, 1), 0.5), np.ones((4, 1), bool), 0.12, 0.35, 0.2)[:, :, 0].tolist()
    [[True, False], [True, False], [True, False], [True, False]]
    """
    n, nh, no = hand_object.shape
    if nh == 0 or no == 0:
        return np.zeros((n, nh, no), bool)
    raw = object_moving[:, None, :] & (hand_object < contact_max) & (np.abs(rate) < tolerance * object_speed[:, None, :])
    return _long_runs(t, raw.reshape(n, nh * no), min_duration).reshape(n, nh, no)


def calibrate_contact(hand_object: np.ndarray, comoving: np.ndarray, hand_ids: list[str], inhand_distance: float,
                      margin: float, contact_max: float, min_frames: int = 10) -> tuple[np.ndarray, dict]:
    """Each hand's contact distance from its co-motion episodes.

    ``contact_h = clip(q90(d_h) + margin, inhand_distance, contact_max)`` with ``d_h`` the hand's
    distance to the object it carries over its co-motion frames (:func:`comotion`); hands with fewer
    than ``min_frames`` such frames use the episodes of all hands, and without any the contact
    distance is ``inhand_distance``.

    Parameters
    ----------
    hand_object : ndarray, shape (N, H, O)
        Hand-object distances, m.
    comoving : ndarray of bool, shape (N, H, O)
    hand_ids : list of str
        Names for the report.
    inhand_distance : float
        m; the floor (the paper's value, Table I).
    margin : float
        m; added to the percentile (the grip's play, the tracker's noise).
    contact_max : float
        m; the ceiling.
    min_frames : int
        Frames a hand needs for its own estimate.

    Returns
    -------
    contact : ndarray, shape (H,)
        m per hand.
    report : dict
        Hand id -> ``{"contact_distance", "offset", "frames", "source"}`` with ``source`` one of
        ``own``, ``recording``, ``default`` (``offset`` null for ``default``).

    Notes
    -----
    O(N * H * O). The 90th percentile rather than the maximum: a hand letting go at the end of an
    episode is still counted a few frames.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([[[0.04], [0.2]], [[0.05], [0.2]]] * 6)  # (12, 2, 1)
    >>> co = np.zeros_like(d, bool); co[:, 0] = True
    >>> contact, report = calibrate_contact(d, co, ["a", "b"], 0.05, 0.015, 0.12)
    >>> contact.round(3).tolist(), report["b"]["source"]
    ([0.065, 0.065], 'recording')
    """
    nh = hand_object.shape[1]
    sel = [hand_object[:, h][comoving[:, h]] for h in range(nh)]
    sel = [d[np.isfinite(d)] for d in sel]
    pooled = np.concatenate(sel) if sel else np.zeros(0)

    def q90(d: np.ndarray) -> float | None:
        return percentile(d, 90) if d.size else None

    return contact_rule([q90(d) for d in sel], [d.size for d in sel], q90(pooled), pooled.size, hand_ids,
                        inhand_distance, margin, contact_max, min_frames)


def contact_rule(offsets: list[float | None], frames: list[int], pooled_offset: float | None, pooled_frames: int,
                 hand_ids: list[str], inhand_distance: float, margin: float, contact_max: float,
                 min_frames: int = 10) -> tuple[np.ndarray, dict]:
    """The contact distances from each hand's co-motion offset (the rule of :func:`calibrate_contact`).

    ``contact_h = clip(offset_h + margin, inhand_distance, contact_max)``, with ``offset_h`` the hand's
    own when it has ``min_frames`` co-motion frames, else the pooled one, else ``inhand_distance``.
    Shared by :func:`calibrate_contact` (offsets from the whole recording) and the online parser's
    running estimate (:class:`~ingest.parser.running.RunningContact`, offsets from the frames seen so far).

    Parameters
    ----------
    offsets : list of float or None
        Per hand, the 90th percentile of its co-motion distances, m (None without frames).
    frames : list of int
        Per hand, how many co-motion frames the offset is from.
    pooled_offset : float or None
        The same over all hands' frames.
    pooled_frames : int
    hand_ids : list of str
    inhand_distance, margin, contact_max : float
        As for :func:`calibrate_contact`.
    min_frames : int

    Returns
    -------
    contact : ndarray, shape (H,)
    report : dict
        As for :func:`calibrate_contact`.

    Notes
    -----
    O(H).

    Examples
    --------
    >>> contact, report = contact_rule([0.045, None], [30, 0], 0.045, 30, ["a", "b"], 0.05, 0.015, 0.12)
    >>> contact.round(3).tolist(), report["b"]["source"]
    ([0.06, 0.06], 'recording')
    """
    nh = len(hand_ids)
    contact = np.full(nh, float(inhand_distance))
    report: dict[str, dict] = {}
    for h in range(nh):
        offset, n, source = offsets[h], frames[h], "own"
        if n < min_frames:
            offset, n, source = pooled_offset, pooled_frames, "recording"
        if n < min_frames or offset is None:
            report[hand_ids[h]] = {"contact_distance": round(float(inhand_distance), 4), "offset": None,
                                   "frames": 0, "source": "default"}
            continue
        contact[h] = min(max(offset + margin, inhand_distance), max(contact_max, inhand_distance))
        report[hand_ids[h]] = {"contact_distance": round(float(contact[h]), 4), "offset": round(offset, 4),
                               "frames": int(n), "source": source}
    return contact, report
