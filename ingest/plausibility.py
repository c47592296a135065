"""Plausibility checks of a recording at the door: what a wrong unit or a wrong mapping looks like.

A ``tracks/1`` document can be well formed and still wrong: positions in millimetres stored as metres
make every hand move at kilometres per second, times in milliseconds make a 7 s recording last two
hours, a mapping that names the wrong marker leaves a hand never tracked. Each of these would be
segmented without complaint and reshape the shared task model, so ``ingest.formats`` refuses them
(HTTP 422, CLI exit code 2) with the field at fault and a hint.

:func:`check` runs every check over plain arrays and returns the problems found, first the most
telling; each is ``(where, reason)`` with ``where`` a JSON path of the document.

Examples
--------
>>> import numpy as np
>>> t = np.arange(30) / 30
>>> wrist = np.stack([0.5 * t, 0 * t, 0 * t + 0.8], axis=1)[:, None, :]  # 0.5 m/s
>>> check(t, 30.0, {"a.right": wrist * 1000}, {}, {"a": "main"})[0][1][:60]  # millimetres
'the hand moves at 500 m/s (90th percentile over its tracked '
>>> check(t, 30.0, {"a.right": wrist}, {}, {"a": "main"})
[]
"""

from __future__ import annotations

import numpy as np

from ingest.quantile import median, percentile

__all__ = ["MAX_HAND_SPEED", "MAX_DISTANCE", "MAX_DURATION_RATIO", "check", "hand_speed"]

#: m/s; a human hand is not faster than this for a tenth of a recording (peaks are ~2-5 m/s).
MAX_HAND_SPEED = 10.0
#: m; an object this far from the hands is not in the scene (or its unit is wrong).
MAX_DISTANCE = 100.0
#: A recording lasting more than this many times what its frames at ``fps`` take (plus 1 s).
MAX_DURATION_RATIO = 5.0


def hand_speed(t: np.ndarray, points: np.ndarray) -> float:
    """The 90th percentile of a hand's frame-to-frame wrist speed over consecutive tracked frames.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Seconds.
    points : ndarray, shape (N, K, 3)
        The hand's keypoints (the first is the wrist); NaN where lost.

    Returns
    -------
    float
        m/s; 0.0 with fewer than 2 consecutive tracked frames.

    Notes
    -----
    O(N). A percentile, not the maximum: one tracker glitch is not a unit error, a whole recording
    a thousand times too fast is.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4) / 10
    >>> hand_speed(t, np.array([[[0.0, 0, 0]], [[0.1, 0, 0]], [[np.nan, 0, 0]], [[0.3, 0, 0]]]))
    1.0
    """
    w = points[:, 0, :]
    ok = np.isfinite(w).all(axis=1)
    pair = ok[1:] & ok[:-1]
    if not pair.any():
        return 0.0
    v = np.linalg.norm(np.diff(w, axis=0)[pair], axis=1) / np.diff(t)[pair]
    return percentile(v, 90)


def check(t: np.ndarray, fps: float, hands: dict[str, np.ndarray], objects: dict[str, np.ndarray],
          agent_roles: dict[str, str]) -> list[tuple[str, str]]:
    """Every plausibility problem of a recording (in metres and seconds), most telling first.

    - a hand never tracked (every frame lost): the mapping names the wrong marker, or none;
    - two agents with the main role (or two assistants): the roles decide who does what in the rules;
    - a recording lasting more than ``MAX_DURATION_RATIO`` times what its frames at ``fps`` take:
      times in milliseconds (``time_unit``) or a wrong ``fps``;
    - a hand faster than ``MAX_HAND_SPEED`` over a tenth of its frames (:func:`hand_speed`):
      positions in millimetres or centimetres (``length_unit``);
    - an object more than ``MAX_DISTANCE`` from the hands (its median point to the median wrist).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds.
    fps : float
        The document's frame rate.
    hands : dict of str to ndarray
        Hand id -> (N, K, 3) metres, NaN where lost.
    objects : dict of str to ndarray
        Object id -> (N, P, 3) metres.
    agent_roles : dict of str to str
        Agent id -> ``main`` or ``assistant``.

    Returns
    -------
    list of (str, str)
        ``(where, reason)`` per problem; empty when the recording looks right.

    Notes
    -----
    O(N * (H * K + O * P)).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(3) * 1000 / 30  # milliseconds
    >>> hand = np.zeros((3, 1, 3))
    >>> [w for w, _ in check(t, 30.0, {"a.right": hand, "b.right": hand * np.nan}, {}, {"a": "main", "b": "main"})]
    ['hands.b.right.positions', 'agents', 'time']
    """
    out: list[tuple[str, str]] = []
    for hid, p in hands.items():
        if not np.isfinite(p[:, 0, :]).all(axis=1).any():
            out.append((f"hands.{hid}.positions", "the hand is never tracked (every frame is null): check which "
                        "marker or rigid body the mapping names for it"))
    for role in ("main", "assistant"):
        who = sorted(a for a, r in agent_roles.items() if r == role)
        if len(who) > 1:
            out.append(("agents", f"{len(who)} agents have the role {role} ({', '.join(who)}); a demonstration has "
                        "one main operator and at most one assistant: set the other's role"))
    n = t.size
    if n >= 2 and fps > 0:
        duration, expected = float(t[-1] - t[0]), (n - 1) / fps
        if duration > MAX_DURATION_RATIO * expected + 1.0:
            out.append(("time", f"the recording lasts {duration:.6g} s but its {n} frames at {fps:g} fps take "
                        f"{expected:.3g} s: times look like milliseconds; set time_unit to \"ms\" (or fix fps)"))
    fastest = max(((hand_speed(t, p), hid) for hid, p in hands.items()), default=(0.0, ""))
    if fastest[0] > MAX_HAND_SPEED:
        out.append((f"hands.{fastest[1]}.positions",
                    f"the hand moves at {fastest[0]:.3g} m/s (90th percentile over its tracked frames), more than a "
                    f"human hand's {MAX_HAND_SPEED:g} m/s: positions look like millimetres or centimetres; set "
                    "length_unit to \"mm\" or \"cm\""))
    wrists = [p[:, 0, :] for p in hands.values()]
    tracked = np.concatenate(wrists)[np.isfinite(np.concatenate(wrists)).all(axis=1)] if wrists else np.zeros((0, 3))
    if tracked.size:
        centre = median(tracked, axis=0)
        for oid, g in objects.items():
            d = float(np.linalg.norm(median(g.reshape(-1, 3), axis=0) - centre))
            if d > MAX_DISTANCE:
                out.append((f"objects.{oid}.positions", f"the object is {d:.3g} m from the hands: positions look like "
                            "millimetres or centimetres (set length_unit), or the object is in another frame"))
                break
    return out
