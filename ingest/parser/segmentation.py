"""Tracks -> per-hand action segments (paper section III.A), offline; the steps the online parser shares.

Pipeline, per hand:

1. state variables of Table I for every frame (:mod:`ingest.parser.state_variables`);
2. the rule table of Table II gives each frame a label (motion, object, target) or *no match*
   (:mod:`ingest.parser.rules`); a frame where the hand is unknown (a dropout longer than ``max_gap``) is
   *unknown*;
3. *keep previous*: a frame that matches no rule keeps the last matched label (the paper: the
   segmentation points are where the action status changes). Before any rule matched it is idle;
4. *flicker*: a run of one label shorter than ``min_duration`` seconds is absorbed by the label before
   it (a minimum-duration hysteresis: a new action must persist ``min_duration`` to be accepted);
   unknown runs are never absorbed and never absorb;
5. an unknown run between two runs of the same label is bridged (the action went on while the tracker
   lost the hand); otherwise it is left out of the segments (a gap in that hand's timeline);
6. segments are the runs: ``start`` is the time of a run's first frame, ``end`` the next run's first
   frame (the last run ends at the last time stamp);
7. each segment's ``touching``: the objects the parser measured in touch with the segment's object
   (Table I ``intouch``) on at least :data:`TOUCH_FRACTION` of the segment's frames, which pairing reads
   for "an object in touch with it" (:func:`~ingest.semantic.pairs.find_pairs`).

The online parser (:mod:`ingest.parser.online`) feeds steps 3-7 frame by frame through the same
per-hand stream (:class:`_HandStream`), and its final pass is :func:`segment_scene` on the frames it
was pushed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ingest.parser.rules import NO_MATCH, UNKNOWN, PlainRuleTable, classify, default_table, touch_pairs
from ingest.parser.state_variables import (
    ParserConfig,
    Scene,
    adapted,
    compute,
    grip,
    hand2hand,
    scene_from_tracks,
)

if TYPE_CHECKING:  # the pydantic models only where a result is validated (taskkb segment does without)
    from ingest.formats import Segment, Segments, Tracks
    from ingest.parser.rule_models import RuleTable

__all__ = ["ParserConfig", "segment", "segment_scene", "segment_json", "frame_codes", "LabelCodec",
           "default_rules", "parser_record", "PARSER_VERSION", "TOUCH_FRACTION"]

#: Recorded with every parse (``segments/1`` ``parser.version``); bumped when the same input and
#: settings can give other segments.
PARSER_VERSION = "taskkb-parser/2"
#: From here up msgspec writes a float with an exponent otherwise than pydantic (``1e16``, ``1e+16``).
_BIG = 1e16
#: Share of a segment's frames on which an object must be measured in touch with the segment's object
#: to be listed in its ``touching`` (a majority: a leg brushing the top at the end of a move is not).
TOUCH_FRACTION = 0.5


def default_rules() -> PlainRuleTable:
    """The default rule table (:data:`ingest.parser.rules.DEFAULT_RULES`), read once and cached
    (:func:`ingest.parser.rules.default_table`: no pydantic model built).

    Examples
    --------
    >>> default_rules().name, default_rules() is default_rules()
    ('lack', True)
    """
    return default_table()


@dataclass(frozen=True)
class LabelCodec:
    """(motion index, object index, target index) <-> one int per frame; -1/-2 are no match/unknown.

    With ``b = n_objects + 1``: ``code = (motion * b + obj + 1) * b + target + 1``, a bijection from
    motion >= 0 and obj, target in ``[-1, n_objects)`` to the non-negative ints, so that a change of
    label is a change of code (the run-length steps of the segmenter compare ints).

    Parameters
    ----------
    n_objects : int
        How many objects the indices refer to.

    Examples
    --------
    >>> import numpy as np
    >>> codec = LabelCodec(3)
    >>> codec.encode(np.array([2, -1]), np.array([0, -1]), np.array([1, -1])).tolist()  # 2nd: no match
    [38, -1]
    >>> codec.decode(38)
    (2, 0, 1)
    """

    n_objects: int

    def encode(self, motion: np.ndarray, obj: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Codes of equal-shaped index arrays; a negative motion (no match, unknown) is kept as is. O(size)."""
        b = self.n_objects + 1
        code = (motion * b + (obj + 1)) * b + (target + 1)
        return np.where(motion >= 0, code, motion)

    def decode(self, code: int) -> tuple[int, int, int]:
        """(motion, object, target) indices of a code >= 0 (-1 for no object or target). O(1)."""
        b = self.n_objects + 1
        return code // (b * b), (code // b) % b - 1, code % b - 1


def frame_codes(scene: Scene, config: ParserConfig, table: RuleTable | PlainRuleTable, frames: slice | None = None,
                carry: np.ndarray | None = None, contact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Steps 1-2: the label code of every hand at every frame.

    The state variables (:func:`~ingest.parser.state_variables.compute` over the whole scene, so that
    the speed windows see the frames around ``frames``), the grip and ``hand2hand``, then the rules
    (:func:`~ingest.parser.rules.classify`), encoded with :class:`LabelCodec`.

    Parameters
    ----------
    scene : Scene
    config : ParserConfig
        Used as given (see :func:`~ingest.parser.state_variables.adapted`).
    table : RuleTable
    frames : slice, optional
        The frames to label (all by default); the online parser passes the ready part of its window.
    carry : ndarray of int, shape (H, 3), optional
        The grip state before the first of ``frames`` (:func:`~ingest.parser.state_variables.grip`).
    contact : ndarray, shape (H,), optional
        Each hand's contact distance, m; calibrated on ``scene`` by default
        (:func:`~ingest.parser.comotion.calibrate_contact`).

    Returns
    -------
    codes : ndarray of int, shape (n, H)
        Label codes, or :data:`~ingest.parser.rules.NO_MATCH` / :data:`~ingest.parser.rules.UNKNOWN`.
    carry : ndarray of int, shape (H, 3)
        The grip state after the last frame, for the next chunk.
    extra : dict
        ``StateVariables.extra``: the contact distances used and their calibration report, plus, at
        the labelled frames, ``intouch`` (ndarray of bool, shape (n, O, O), Table I ``intouch``),
        ``hand_object`` (distances, (n, H, O)) and ``carried`` (co-motion, (n, H, O)): what the online
        parser's running contact calibration reads.

    Notes
    -----
    O(N * H * O) numpy work for N frames (see :func:`~ingest.parser.state_variables.compute`).

    Examples
    --------
    A still hand on a leg lying on the platform, frame 0: a grasp (motion 2 of the LACK table) of object 0.

    >>> import numpy as np
    >>> from ingest.parser.state_variables import Scene
    >>> n = 30
    >>> wrist = np.tile([0.0, 0.02, 0.0], (n, 1, 1))
    >>> leg = np.tile([[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], (n, 1, 1))
    >>> platform = np.tile([[-1.0, -1, -0.01], [1, -1, -0.01], [1, 1, -0.01], [-1, 1, -0.01]], (n, 1, 1))
    >>> scene = Scene(np.arange(n) / 30, ["a.right"], ["a"], [wrist], ["leg", "platform"],
    ...               ["part", "support"], ["segment", "rectangle"], [leg, platform])
    >>> codes, carry, _ = frame_codes(scene, ParserConfig(), default_rules())
    >>> LabelCodec(2).decode(int(codes[0, 0])), carry[:, 0].tolist()  # held: object 0
    ((2, 0, -1), [0])
    """
    sv = compute(scene, config, touch_pairs(table, scene.object_roles), contact, frames)
    if frames is not None:
        sv = sv.slice(frames.start, frames.stop)
    extra = dict(sv.extra, intouch=sv.intouch, hand_object=sv.hand_object, carried=sv.carried)
    before = None if carry is None else np.asarray(carry).reshape(len(scene.hand_ids), -1)[:, 0]
    inhand, carry = grip(sv.near, sv.handmoving, sv.known, carry, sv.carried, sv.in_contact)
    h2h = hand2hand(sv, inhand, scene.hand_agents, config, scene.object_roles, before)
    motion, obj, target = classify(scene, sv, inhand, h2h, table)
    return LabelCodec(len(scene.object_ids)).encode(motion, obj, target), carry, extra


class _HandStream:
    """Steps 3-6 for one hand, fed chunks of frames in time order; the same code serves offline (one
    chunk) and online (one frame at a time). Emits finished runs (code, start, end). O(frames + runs).
    With ``bridge`` off (the online parser's provisional stream) a run before a dropout is emitted at
    once instead of being held until the hand is back (step 5 then leaves the gap)."""

    def __init__(self, idle_code: int, min_duration: float, bridge: bool = True):
        self.bridge = bridge  # hold back a run that a later one may bridge over a dropout (step 5)
        self.carry = idle_code  # last matched label (step 3)
        self.min_duration = min_duration
        self.last_label: int | None = None  # label of the last frame fed (after step 3)
        self.cur: int | None = None  # accepted label of the open run (step 4)
        self.cur_start = 0.0
        self.pend: int | None = None  # candidate label not yet accepted, and its start
        self.pend_start = 0.0
        self.held: list[tuple[int, float, float]] = []  # accepted closed runs not yet emitted (step 5)

    def _fill(self, codes: np.ndarray) -> np.ndarray:
        matched = codes >= 0
        idx = np.where(matched, np.arange(codes.size), -1)
        last = np.maximum.accumulate(idx)
        filled = np.where(last >= 0, codes[np.clip(last, 0, None)], self.carry)
        out = np.where(codes == NO_MATCH, filled, codes)
        if matched.any():
            self.carry = int(codes[np.flatnonzero(matched)[-1]])
        return out

    def _accept(self, code: int, start: float) -> None:
        if self.cur is not None:
            self.held.append((self.cur, self.cur_start, start))
        self.cur, self.cur_start = code, start

    def feed(self, times: np.ndarray, codes: np.ndarray, next_time: float | None = None) -> list[tuple[int, float, float]]:
        """Take the next chunk of frames (their times and label codes); return the runs now final.
        ``next_time``: the time of the frame after the chunk when it is already known (the online
        parser); the chunk's last label then lasts until it, as it does when a run starts there, so a
        candidate is accepted when it would be anyway, only sooner (before the next frame is labelled)."""
        if times.size == 0:
            return []
        labels = self._fill(np.asarray(codes))
        prev = labels[0] if self.last_label is None else self.last_label
        starts = np.flatnonzero(np.diff(np.r_[prev, labels]))
        if self.last_label is None:
            starts = np.r_[0, starts[starts > 0]]
        for s in starts:
            self._run_starts(int(labels[s]), float(times[s]))
        self.last_label = int(labels[-1])
        self._check_pending(float(times[-1]) if next_time is None else next_time)
        return self._release()

    def _run_starts(self, code: int, t0: float) -> None:
        """A run of ``code`` starts at t0 (the previous run, if any, ended there)."""
        if self.cur is None:
            self.cur, self.cur_start = code, t0
            return
        if self.pend is not None:
            self._check_pending(t0)
            self.pend = None  # not accepted by t0: absorbed into the current run
        if code == self.cur:
            return
        if code == UNKNOWN or self.cur == UNKNOWN:
            self._accept(code, t0)
            return
        self.pend, self.pend_start = code, t0

    def _check_pending(self, now: float) -> None:
        if self.pend is not None and now - self.pend_start >= self.min_duration - 1e-9:
            code, start = self.pend, self.pend_start
            self.pend = None
            self._accept(code, start)

    def _release(self) -> list[tuple[int, float, float]]:
        """Step 5: merge and bridge the closed runs; emit them, keeping back what a later run may bridge."""
        merged: list[tuple[int, float, float]] = []
        for run in self.held:
            if merged and merged[-1][0] == run[0]:
                merged[-1] = (run[0], merged[-1][1], run[2])
            elif len(merged) >= 2 and merged[-1][0] == UNKNOWN and merged[-2][0] == run[0]:
                merged.pop()
                a = merged.pop()
                merged.append((a[0], a[1], run[2]))
            else:
                merged.append(run)
        keep = 0
        if self.bridge and self.cur is not None and merged:
            if self.cur == UNKNOWN and merged[-1][0] != UNKNOWN:
                keep = 1
            elif merged[-1][0] == UNKNOWN and len(merged) >= 2:
                keep = 2
        cut = len(merged) - keep
        out, self.held = merged[:cut], merged[cut:]
        return out

    def finish(self, end: float) -> list[tuple[int, float, float]]:
        """Close the open run at ``end`` (the recording is over); return every run still held."""
        if self.cur is None:
            return []
        self._check_pending(end)
        self.pend = None
        if end > self.cur_start:
            self.held.append((self.cur, self.cur_start, end))
        elif self.held:
            last = self.held[-1]
            self.held[-1] = (last[0], last[1], end)
        self.cur = None
        return self._release()


def _idle_code(table: RuleTable | PlainRuleTable, codec: LabelCodec) -> int:
    if "idle" in table.motions:
        return int(codec.encode(np.array(table.motions.index("idle")), np.array(-1), np.array(-1)))
    return UNKNOWN


class _TouchLog:
    """The labelled frames' ``intouch`` rows, kept until every hand's segments over them are out."""

    def __init__(self, n_objects: int, n_hands: int):
        self.t = np.zeros(0)
        self.rows = np.zeros((0, n_objects, n_objects), bool)
        self.done = np.full(n_hands, -np.inf)  # per hand: the end of its last segment out

    def append(self, t: np.ndarray, rows: np.ndarray) -> None:
        self.t = np.concatenate([self.t, t])
        self.rows = np.concatenate([self.rows, rows])

    def touching(self, obj: int, start: float, end: float, object_ids: list[str]) -> list[str] | None:
        """Objects in touch with ``obj`` on >= TOUCH_FRACTION of the frames in [start, end): the frames'
        times are increasing, so the interval is found by bisection. O(log n + m * O) for m frames in it."""
        lo, hi = np.searchsorted(self.t, (start, end))  # first frame >= start, first frame >= end
        if obj < 0 or hi <= lo:
            return None
        share = self.rows[lo:hi, obj, :].mean(axis=0)
        ids = [object_ids[j] for j in np.flatnonzero(share >= TOUCH_FRACTION)]
        return ids or None

    def trim(self, hand: int, end: float) -> None:
        """Hand ``hand`` has its segments out up to ``end``: drop the frames no hand needs any more."""
        if hand < 0:
            return  # offline: one pass over all frames, nothing to free
        self.done[hand] = max(self.done[hand], end)
        keep = self.t >= self.done.min()
        if not keep.all():
            self.t, self.rows = self.t[keep], self.rows[keep]


def _rows(runs: list[tuple[int, float, float]], hand: str, agent: str, object_ids: list[str],
          table: RuleTable | PlainRuleTable, codec: LabelCodec, touch: _TouchLog, h: int) -> list[dict[str, Any]]:
    """The segments of one hand's runs as ``segments/1`` rows (the fields of ``Segment`` in its order)."""
    out: list[dict[str, Any]] = []
    for code, start, end in runs:
        if code < 0 or end <= start:
            continue
        m, o, tg = codec.decode(code)
        out.append({"agent": agent, "hand": hand, "motion": table.motions[m], "object": object_ids[o] if o >= 0 else None,
                    "start": round(start, 6), "end": round(end, 6), "target": object_ids[tg] if tg >= 0 else None,
                    "touching": touch.touching(o, start, end, object_ids)})
    if runs:
        touch.trim(h, runs[-1][2])
    return out


def _to_segments(runs: list[tuple[int, float, float]], hand: str, agent: str, object_ids: list[str],
                 table: RuleTable | PlainRuleTable, codec: LabelCodec, touch: _TouchLog, h: int) -> list[Segment]:
    from ingest.formats import Segment

    return [Segment(**row) for row in _rows(runs, hand, agent, object_ids, table, codec, touch, h)]


def _header(tracks: Tracks) -> dict:
    """``demo_id``, ``task``, ``agents``, ``hands`` and ``objects`` of the ``segments/1`` document, as
    plain dicts in the models' field order (of a ``Tracks`` or a ``PlainTracks``)."""
    return {
        "demo_id": tracks.demo_id,
        "task": tracks.task,
        "agents": {k: {"role": v.role, "kind": v.kind} for k, v in tracks.agents.items()},
        "hands": {k: {"agent": h.agent, "side": h.side} for k, h in tracks.hands.items()},
        "objects": {k: {"type": o.type, "role": o.role} for k, o in tracks.objects.items()},
    }


def parser_record(config: ParserConfig, used: ParserConfig, table: RuleTable | PlainRuleTable, calibration: dict) -> dict:
    """What the parser records in ``segments/1`` (``parser``): how these segments were made.

    Parameters
    ----------
    config : ParserConfig
        The settings as given.
    used : ParserConfig
        The settings after :func:`~ingest.parser.state_variables.adapted` (the speed window).
    table : RuleTable
    calibration : dict
        :func:`~ingest.parser.comotion.calibrate_contact`'s report, per hand.

    Returns
    -------
    dict
        ``version``, ``settings``, ``speed_half_window`` (as used), ``rules`` (name and the sha256 of
        its canonical JSON) and ``contact`` (the calibration report).

    Examples
    --------
    >>> r = parser_record(ParserConfig(), ParserConfig(), default_rules(), {})
    >>> r["version"], r["rules"]["name"], r["settings"]["inhand_distance"]
    ('taskkb-parser/2', 'lack', 0.05)
    """
    import hashlib
    import json
    from dataclasses import asdict

    canon = json.dumps(table.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return {"version": PARSER_VERSION, "settings": asdict(config), "speed_half_window": used.speed_half_window,
            "rules": {"name": table.name, "sha256": hashlib.sha256(canon.encode()).hexdigest()},
            "contact": calibration}


def _document(header: dict, segments: list[Segment] | list[dict[str, Any]], record: dict | None = None) -> dict:
    """The ``segments/1`` document of the segments (objects or rows), sorted by agent, hand and
    start, its fields in the model's order; ValueError when there is none."""
    if segments and isinstance(segments[0], dict):
        segs: list[Any] = sorted(segments, key=lambda s: (s["agent"], s["hand"], s["start"]))
    else:
        segs = sorted(segments, key=lambda s: (s.agent, s.hand, s.start))
    if not segs:
        raise ValueError("no segment: every hand was lost for the whole recording")
    doc = {"format": "segments/1", "demo_id": header["demo_id"], "task": header["task"], "agents": header["agents"],
           "segments": segs, **{k: v for k, v in header.items() if k not in ("demo_id", "task", "agents")}}
    if record is not None:
        doc["parser"] = record
    return doc


def _validated(doc: dict, motions: list[str] | None = None) -> Segments:
    from ingest.formats import Segments

    return Segments.model_validate(doc, context={"motions": motions} if motions else None)


def _build(header: dict, segments: list[Segment], motions: list[str] | None = None,
           record: dict | None = None) -> Segments:
    return _validated(_document(header, segments, record), motions)


def _example_tracks() -> Tracks:
    """The recording of the docstring examples: 4 s at 30 fps, one hand reaches for a leg lying on
    the platform (from 0.3 m away, 1-1.5 s), stops on it and lifts it off (2.5-3.5 s)."""
    from ingest.formats import Tracks, parse_document

    t = np.arange(120) / 30
    x = 0.6 * np.clip(1.5 - t, 0, 0.5)
    z = 0.3 * np.clip(t - 2.5, 0, 1)
    hand = [[[xi, 0.0, zi + 0.02]] for xi, zi in zip(x, z, strict=True)]
    leg = [[[-0.2, 0.0, zi], [0.2, 0.0, zi]] for zi in z]
    platform = [[-1, -1, -0.01], [1, -1, -0.01], [1, 1, -0.01], [-1, 1, -0.01]]
    doc = parse_document({
        "format": "tracks/1", "demo_id": "d1", "task": "lack", "fps": 30,
        "agents": {"a": {"role": "main"}}, "time": t.tolist(),
        "hands": {"a.right": {"agent": "a", "side": "right", "keypoints": ["wrist"], "positions": hand}},
        "objects": {"leg": {"type": "table_leg", "role": "part", "shape": "segment", "positions": leg},
                    "platform": {"type": "platform", "role": "support", "shape": "rectangle", "static": True,
                                 "positions": platform}}})
    assert isinstance(doc, Tracks)
    return doc


def segment(tracks: Tracks, config: ParserConfig | None = None, rules: RuleTable | None = None) -> Segments:
    """Offline segmentation of a whole recording into per-hand action segments (steps 1-6).

    Parameters
    ----------
    tracks : ingest.formats.Tracks
    config : ParserConfig, optional
        The thresholds (the paper's by default), adapted to the recording's keypoint noise when
        ``adapt_to_noise`` (:func:`~ingest.parser.state_variables.adapted`).
    rules : RuleTable, optional
        The rule table (:func:`default_rules` by default).

    Returns
    -------
    ingest.formats.Segments
        Sorted by agent, hand and start; times rounded to 1e-6 s.

    Raises
    ------
    ValueError
        If no segment remains (every hand was lost for the whole recording).

    Notes
    -----
    O(N * H * O) numpy work, then O(N) per hand for steps 3-6. Paper III.A: "the segmentation points
    are set when the action status changes, and action segmentation is realized".

    Examples
    --------
    One hand reaches for a leg (idle), stops on it (grasp) and lifts it (move):

    >>> tracks = _example_tracks()  # one hand reaches for a leg, grasps it, lifts it (4 s)
    >>> [(s.motion, s.object, round(s.start, 2), round(s.end, 2)) for s in segment(tracks).segments]
    [('idle', None, 0.0, 1.57), ('grasp', 'leg', 1.57, 2.57), ('move', 'leg', 2.57, 3.97)]
    """
    return segment_scene(scene_from_tracks(tracks), _header(tracks), config, rules, tracks.source)


def segment_scene(scene: Scene, header: dict, config: ParserConfig | None = None, rules: RuleTable | None = None,
                  source: dict | None = None) -> Segments:
    """:func:`segment` on a scene's arrays: what it runs after :func:`scene_from_tracks
    <ingest.parser.state_variables.scene_from_tracks>`, and what the online parser's final pass runs
    on the frames it was pushed (:mod:`ingest.parser.online`).

    Parameters
    ----------
    scene : Scene
    header : dict
        ``demo_id``, ``task``, ``agents``, ``hands``, ``objects`` of the ``segments/1`` document.
    config : ParserConfig, optional
    rules : RuleTable, optional
        As for :func:`segment`.
    source : dict, optional
        The recording's ``source`` (an importer's record), copied into ``parser.source``.

    Returns
    -------
    ingest.formats.Segments

    Raises
    ------
    ValueError
        As :func:`segment`.

    Notes
    -----
    As :func:`segment`.

    Examples
    --------
    >>> tracks = _example_tracks()
    >>> segment_scene(scene_from_tracks(tracks), _header(tracks)) == segment(tracks)
    True
    """
    doc, motions = _scene_document(scene, header, config, rules, source)
    return _validated(doc, motions)


def _scene_document(scene: Scene, header: dict, config: ParserConfig | None = None, rules: RuleTable | None = None,
                    source: dict | None = None) -> tuple[dict, list[str]]:
    """:func:`segment_scene`'s document before the model validates it (plain dicts and lists), and
    the motions of the rule table."""
    table = rules or default_rules()
    given = config or ParserConfig()
    config = adapted(given, scene)
    codes, _, extra = frame_codes(scene, config, table)
    codec = LabelCodec(len(scene.object_ids))
    t = scene.time
    touch = _TouchLog(len(scene.object_ids), 0)
    touch.append(t, extra["intouch"])
    rows: list[dict[str, Any]] = []
    for h, hid in enumerate(scene.hand_ids):
        stream = _HandStream(_idle_code(table, codec), config.min_duration)
        runs = stream.feed(t, codes[:, h]) + stream.finish(float(t[-1]))
        rows += _rows(runs, hid, scene.hand_agents[h], scene.object_ids, table, codec, touch, -1)
    record = parser_record(given, config, table, extra["calibration"])
    if source:
        record["source"] = dict(source)
    return _document(header, rows, record), table.motions


def segment_json(tracks: Tracks, config: ParserConfig | None = None, rules: RuleTable | None = None) -> bytes:
    """:func:`segment` as ``segments/1`` JSON: the bytes of the validated model's
    ``model_dump_json(exclude_none=True, indent=1)`` and a newline, written by msgspec from the
    parser's rows, without building the pydantic models (what ``taskkb segment`` prints).

    Parameters
    ----------
    tracks : ingest.formats.Tracks or ingest.track_arrays.PlainTracks
    config : ParserConfig, optional
    rules : RuleTable, optional
        As for :func:`segment`.

    Returns
    -------
    bytes
        The document, indented by one space, newline-terminated.

    Raises
    ------
    ValueError
        As :func:`segment`, and the model's ``ValidationError`` (a ValueError) for what it refuses.

    Notes
    -----
    The parser makes valid documents by construction; what it cannot promise is checked here (a
    negative start time, a rule table's motion that is no id) and any such document, or one whose
    numbers msgspec would write otherwise than pydantic (an exponent of 16 or more: ``1e16``
    against ``1e+16``) or not at all (a numpy scalar), is validated and written by the model
    instead, so the bytes and the errors are always the model's. O(size of the document).

    Examples
    --------
    >>> from app.commands.segment import encode
    >>> tracks = _example_tracks()
    >>> segment_json(tracks) == encode(segment(tracks))
    True
    """
    import msgspec

    from ontology.ids import is_id

    doc, motions = _scene_document(scene_from_tracks(tracks), _header(tracks), config, rules, tracks.source)
    segs = doc["segments"]
    plain = (min(s["start"] for s in segs) >= 0 and max(s["end"] for s in segs) < _BIG
             and all(is_id(m) and "\n" not in m for m in motions) and _plain_json(doc["parser"]))
    if not plain:
        return _validated(doc, motions).model_dump_json(exclude_none=True, indent=1).encode() + b"\n"
    doc["segments"] = [{k: v for k, v in s.items() if v is not None} for s in segs]
    return msgspec.json.format(msgspec.json.encode(doc), indent=1) + b"\n"


def _plain_json(value: Any) -> bool:
    """Whether msgspec writes ``value`` (a parser record) as pydantic does: str, bool, int, None,
    finite floats below :data:`_BIG`, and lists and str-keyed dicts of them. O(size)."""
    if value is None or type(value) in (str, bool, int):
        return True
    if type(value) is float:
        return math.isfinite(value) and abs(value) < _BIG
    if type(value) in (list, tuple):
        return all(map(_plain_json, value))
    if type(value) is dict:
        return all(type(k) is str for k in value) and all(map(_plain_json, value.values()))
    return False

