"""The online parser: frames pushed one at a time, provisional segments within half a second of their
end, and the offline parse once the recording is over (paper section I: the parser is "capable of
real-time segment[ing]" demonstrations).

**Causal.** What the offline parser measures on the whole recording, the online one estimates from
the frames pushed so far, updated at every labelled batch (:mod:`ingest.parser.running`): the keypoint
noise, hence the speed window (:func:`~ingest.parser.state_variables.noise_window`; the configured
floor until 10 wrist differences are in), and each hand's contact distance (the co-motion calibration
of :mod:`ingest.parser.comotion`; the paper's ``inhand_distance`` until a hand has carried something).

**Provisional segments.** A frame is ready once ``speed_half_window + onset_window`` of stream time
is past it (the speed regression needs that future). Ready frames are labelled in batches, over a
window of the frames around them (``2 * speed_half_window + onset_window + max_gap``), by the offline
functions (:func:`~ingest.parser.segmentation.frame_codes`, then the per-hand stream of steps 3-7 of
:mod:`ingest.parser.segmentation`, the grip state carried across batches). A segment is returned
once the label after it has lasted ``min_duration``: up to the time of the frame after the batch,
which has come (a label lasts until the next frame, as offline). A dropout is not waited for: while
a hand has been lost for less than ``max_gap``, its track is extrapolated at its last velocity (a
least-squares line through its last ``2 * speed_half_window`` seconds) for these labels, and a run
before a longer dropout is returned without waiting to see whether the same action follows it.

**Latency, in stream seconds.** When to label is decided on the time stamps, not on frame counts.
A segment the ready frames may confirm ends after ``t[first ready] - min_duration`` (else the
previous batch had confirmed it), so its deadline is ``max_latency`` (0.5 s) after that. The ready
frames wait for the next push only if it would still come before the deadline were it two frame
intervals away (their 90th percentile over the last 64 frames: jitter and one dropped frame). So a
segment is returned within ``max_latency`` of stream time (the time stamp of the push that returns
it) unless two frames in a row are missing just where the parser waits, or the frames are too far
apart for the deadline at all: the readiness alone takes ``speed_half_window + onset_window +
min_duration`` plus the interval around the first ready frame's readiness, which at 30 fps fits in
0.5 s up to the 0.2 s window of 12 mm noise even with two frames in a row dropped there (jitter
aside). A gap while the next label's ``min_duration`` runs out adds nothing (the label lasts until
the next frame). Batches are then about 0.1 s with the default window at 30 fps and a frame or two
when 10 mm of noise widens the window to 0.18 s. ``batch`` instead labels every ``batch`` seconds of
ready frames (no deadline).

**Final pass.** Estimates from a stream's past are not the whole recording's, and a dropout's
extrapolation is not its interpolation, so provisional labels can differ from the offline ones. When
the recording ends, :meth:`OnlineParser.finish` re-segments it with the whole recording's estimates
(:func:`~ingest.parser.segmentation.segment_scene` on the frames pushed): :meth:`OnlineParser.result`
is then exactly :func:`~ingest.parser.segmentation.segment` of the same frames. The provisional
segments are what a live consumer acts on, the final ones what is stored. This keeps every frame
(memory grows with the recording); ``keep_recording=False`` keeps only the window (memory bounded by
it) and :meth:`OnlineParser.result` is then the provisional segments.

Examples
--------
>>> from ingest.parser.segmentation import _example_tracks, segment
>>> tracks = _example_tracks()  # one hand reaches for a leg, grasps it, lifts it (4 s)
>>> replay = segment_online(tracks)
>>> [(s.motion, round(s.end, 2), round(lat, 2)) for s, lat in zip(replay.provisional, replay.latency)]
[('idle', 1.57, 0.33), ('grasp', 2.57, 0.33), ('move', 3.97, 0.0)]
>>> replay.segments == segment(tracks)
True
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ingest.formats import Segment, Segments, Tracks
from ingest.parser.rule_models import RuleTable
from ingest.parser.running import RunningContact, RunningNoise
from ingest.parser.segmentation import (
    LabelCodec,
    _build,
    _HandStream,
    _header,
    _idle_code,
    _to_segments,
    _TouchLog,
    default_rules,
    frame_codes,
    parser_record,
    segment_scene,
)
from ingest.parser.state_variables import ParserConfig, Scene, noise_window, scene_from_tracks
from ingest.quantile import percentile_sorted

__all__ = ["OnlineParser", "OnlineReplay", "segment_online", "extrapolate_dropout"]


def extrapolate_dropout(t: np.ndarray, x: np.ndarray, last: int, fit: float) -> np.ndarray:
    """A track lost after frame ``last``, continued at its last velocity up to the newest frame.

    The velocity is the least-squares slope of the valid frames within ``fit`` seconds before
    ``last`` (zero with fewer than 3); frames ``last + 1`` on become ``x[last] + v (t - t[last])``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps, seconds.
    x : ndarray, shape (N, K, 3)
        Keypoints, NaN where lost; ``x[last]`` valid, every frame after it lost.
    last : int
        The last valid frame.
    fit : float
        Seconds of track before ``last`` the velocity is fitted on.

    Returns
    -------
    ndarray, shape (N, K, 3)
        A copy with the frames after ``last`` filled.

    Notes
    -----
    O(N * K). The online parser labels a lost hand's frames from this instead of waiting for the
    dropout to end (an interpolation needs the frame after it); its final pass interpolates.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(6) / 10
    >>> x = np.array([[[0.0, 0, 0]], [[0.1, 0, 0]], [[0.2, 0, 0]], [[0.3, 0, 0]], [[np.nan] * 3], [[np.nan] * 3]])
    >>> extrapolate_dropout(t, x, 3, 0.3)[:, 0, 0].round(3).tolist()  # 1 m/s along x
    [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    """
    out = x.copy()
    js = np.flatnonzero((t >= t[last] - fit - 1e-9) & (np.arange(t.size) <= last)
                        & np.isfinite(x.reshape(t.size, -1)).all(axis=1))
    v = np.zeros(x.shape[1:])
    if js.size >= 3:
        dt = t[js] - t[js].mean()
        v = np.tensordot(dt, x[js] - x[js].mean(axis=0), axes=(0, 0)) / float(dt @ dt)
    out[last + 1:] = x[last] + (t[last + 1:] - t[last])[:, None, None] * v
    return out


class OnlineParser:
    """Incremental, causal parser: :meth:`push` one frame at a time, get back the provisional segments
    that finished; :meth:`finish` at the end, then :meth:`result` is the offline parse.

    Parameters
    ----------
    tracks_header : ingest.formats.Tracks
        Gives the agents, hands (with their keypoint counts) and objects; its frames are not used
        (noise and contact distances are estimated from the frames pushed).
    config : ParserConfig, optional
        As for :func:`~ingest.parser.segmentation.segment`.
    rules : RuleTable, optional
        As for :func:`~ingest.parser.segmentation.segment`.
    batch : float, optional
        Seconds: label the ready frames once they span this long (fewer window passes, more latency,
        no deadline). By default they are labelled when the next push could come after the deadline
        ``max_latency`` after the end of a segment they may confirm (stream time; see the module
        docstring).
    max_latency : float
        Seconds of stream time: the provisional latency the default labelling keeps to.
    keep_recording : bool
        Keep every frame for the final pass (the default); off, memory is bounded by the window and
        :meth:`result` is the provisional segments.

    Notes
    -----
    Amortised O(window * H * O) per labelled batch; the final pass is one offline parse. See the
    module docstring for the latency bound.

    Examples
    --------
    >>> from ingest.parser.segmentation import _example_tracks
    >>> tracks = _example_tracks()  # one hand reaches for a leg, grasps it, lifts it (4 s)
    >>> parser = OnlineParser(tracks)
    >>> a = tracks.arrays
    >>> done = []
    >>> for i, ti in enumerate(a.time):
    ...     new = parser.push(float(ti), {"a.right": a.hands["a.right"][i]}, {o: a.objects[o][i] for o in a.objects})
    ...     done += [(round(float(ti), 2), s.motion, round(s.end, 2)) for s in new]
    >>> done  # (time of the push that returned it, motion, end)
    [(1.9, 'idle', 1.57), (2.9, 'grasp', 2.57)]
    >>> [s.motion for s in parser.finish()], [s.motion for s in parser.result().segments]
    (['move'], ['idle', 'grasp', 'move'])
    """

    def __init__(self, tracks_header: Tracks, config: ParserConfig | None = None, rules: RuleTable | None = None,
                 batch: float | None = None, max_latency: float = 0.5, keep_recording: bool = True):
        base = scene_from_tracks(tracks_header)
        self.given = config or ParserConfig()
        self.config = replace(self.given, adapt_to_noise=False)  # the floor window until noise is measured
        self.batch, self.max_latency = batch, max_latency
        self.keep_recording = keep_recording
        self.table = rules or default_rules()
        self.header = _header(tracks_header)
        self.source = dict(tracks_header.source) if tracks_header.source else None
        self.hand_ids, self.hand_agents = base.hand_ids, base.hand_agents
        self.object_ids, self.roles, self.shapes = base.object_ids, base.object_roles, base.object_shapes
        self.n_kp = [p.shape[1] for p in base.hand_points]
        self.n_pts = [g.shape[1] for g in base.object_geoms]
        self.noise = RunningNoise()
        self.contact = RunningContact(self.hand_ids, self.given.inhand_distance, self.given.contact_margin,
                                      self.given.contact_max)
        self.codec = LabelCodec(len(self.object_ids))
        idle = _idle_code(self.table, self.codec)
        self.streams = [_HandStream(idle, self.given.min_duration, bridge=False) for _ in self.hand_ids]
        self.touch = _TouchLog(len(self.object_ids), len(self.hand_ids))
        self.emitted: list[Segment] = []  # every provisional segment returned so far
        self.final: Segments | None = None
        self._cap = 256
        self._n = 0
        self._t = np.zeros(self._cap)
        self._hands = [np.full((self._cap, k, 3), np.nan) for k in self.n_kp]
        self._objs = [np.zeros((self._cap, p, 3)) for p in self.n_pts]
        self._ready = 0  # frames [0, _ready) are labelled
        self._last_valid = [-1] * len(self.hand_ids)
        self._carry: np.ndarray | None = None  # grip state after the last labelled frame
        self._finished = False
        self._configs: dict[float, ParserConfig] = {}

    def _grow(self) -> None:
        self._cap *= 2
        self._t = np.resize(self._t, self._cap)
        self._hands = [np.concatenate([h, np.full_like(h, np.nan)]) for h in self._hands]
        self._objs = [np.concatenate([o, np.zeros_like(o)]) for o in self._objs]

    def push(self, t: float, hands: dict[str, np.ndarray | None], objects: dict[str, np.ndarray]) -> list[Segment]:
        """Add one frame; returns the provisional segments it finished.

        Parameters
        ----------
        t : float
            The frame's time, seconds, after the previous frame's.
        hands : dict of str to ndarray or None
            Hand id -> keypoints (K, 3); NaN, None or a missing id when lost.
        objects : dict of str to ndarray
            Object id -> points (P, 3), for every object of the header.

        Returns
        -------
        list of ingest.formats.Segment
            The segments whose provisional labels became final in the stream (often none).

        Raises
        ------
        ValueError
            If ``t`` does not follow the previous frame's time, or :meth:`finish` was called.
        KeyError
            If an object of the header is missing from ``objects``.
        """
        if self._finished:
            raise ValueError("the recording is finished: start a new OnlineParser for the next one")
        if self._n and not t > self._t[self._n - 1]:
            raise ValueError(f"time {t} does not follow {self._t[self._n - 1]}")
        if self._n == self._cap:
            self._grow()
        i = self._n
        self._t[i] = t
        for h, hid in enumerate(self.hand_ids):
            p = hands.get(hid)
            self._hands[h][i] = np.nan if p is None else np.asarray(p, dtype=float)
            if p is not None and not np.isnan(self._hands[h][i, 0]).any():
                self._last_valid[h] = i
                if i >= 2:  # the wrist's second difference, for the running noise estimate
                    w = self._hands[h][i - 2 : i + 1, 0]
                    self.noise.add(np.abs(w[2] - 2 * w[1] + w[0]))
        for o, oid in enumerate(self.object_ids):
            self._objs[o][i] = np.asarray(objects[oid], dtype=float)
        self._n += 1
        return self._advance(final=False)

    def _estimated(self) -> tuple[ParserConfig, float]:
        """The settings with the speed window for the noise measured so far, and the longest wait (s)
        expected before the next push: two frame intervals (their 90th percentile over the last 64
        frames: jitter and one dropped frame counted)."""
        dts = np.sort(np.diff(self._t[max(0, self._n - 64) : self._n]))
        if dts.size == 0:
            return self.config, 2 / 30
        m = dts.size  # median and 90th percentile as numpy computes them, without its per-call dispatch
        dt = float(dts[m // 2]) if m % 2 else float((dts[m // 2 - 1] + dts[m // 2]) / 2)
        gap = 2 * percentile_sorted(dts, 90.0)
        config = self.config
        if self.given.adapt_to_noise:
            h = noise_window(self.noise.sigma(), 1.0 / dt, self.given)
            if h != config.speed_half_window:  # a settings object per window, not per push
                config = self._configs.get(h) or self._configs.setdefault(
                    h, replace(self.given, speed_half_window=h, adapt_to_noise=False))
        return config, gap

    def _wait(self, t: np.ndarray, r0: int, r1: int, config: ParserConfig, gap: float) -> bool:
        """Whether the ready frames [r0, r1) can wait for the next push (decided in stream time).

        With ``batch`` set: until they span ``batch`` seconds. By default: while the next push, within
        ``gap``, still comes before the deadline of every segment they may confirm. Each batch's
        labels last until the next frame's time (``_HandStream.feed``'s ``next_time``), so a segment
        not confirmed by the previous batch had its next label start after ``t[r0] - min_duration``:
        its end is after that, and its deadline after ``t[r0] - min_duration + max_latency``."""
        if self.batch is not None:
            return bool(t[r1 - 1] - t[r0] < self.batch - 1e-9)
        deadline = t[r0] - config.min_duration + self.max_latency
        return bool(t[-1] + gap < deadline - 1e-9)

    def _hand_window(self, h: int, w0: int, n: int, config: ParserConfig) -> np.ndarray:
        """Hand h's frames [w0, n), a dropout shorter than ``max_gap`` so far extrapolated (not waited for)."""
        x = self._hands[h][w0:n]
        p = self._last_valid[h]
        t = self._t[:n]
        if p < w0 or p >= n - 1 or t[n - 1] - t[p] > config.max_gap + 1e-9:
            return x
        return extrapolate_dropout(t[w0:n], x, p - w0, 2 * config.speed_half_window)

    def _advance(self, final: bool) -> list[Segment]:
        n = self._n
        t = self._t[:n]
        config, gap = self._estimated()
        if final:
            r1 = n
        else:
            horizon = t[-1] - config.speed_half_window - config.onset_window
            r1 = int(np.searchsorted(t, horizon + 1e-9, side="right"))
        r0 = self._ready
        if r1 <= r0 or (not final and self._wait(t, r0, r1, config, gap)):
            return []
        self.config = config
        margin = 2 * config.speed_half_window + config.onset_window + config.max_gap + 1e-6
        w0 = max(0, int(np.searchsorted(t, t[r0] - margin, side="left")) - 1)
        scene = Scene(
            time=t[w0:n].copy(), hand_ids=self.hand_ids, hand_agents=self.hand_agents,
            hand_points=[self._hand_window(h, w0, n, config) for h in range(len(self.hand_ids))],
            object_ids=self.object_ids, object_roles=self.roles, object_shapes=self.shapes,
            object_geoms=[o[w0:n] for o in self._objs],
        )
        if self.given.calibrate_contact:
            contact = self.contact.estimate()[0]
        else:
            contact = np.full(len(self.hand_ids), self.given.inhand_distance)
        codes, self._carry, extra = frame_codes(scene, config, self.table, slice(r0 - w0, r1 - w0), self._carry,
                                                contact)
        self.contact.add(extra["hand_object"], extra["carried"])
        self.touch.append(t[r0:r1].copy(), extra["intouch"])
        self._ready = r1
        if not self.keep_recording:
            self._compact(margin)
        out: list[Segment] = []
        for h, hid in enumerate(self.hand_ids):
            runs = self.streams[h].feed(t[r0:r1], codes[:, h], float(t[r1]) if r1 < n else None)
            if final:
                runs += self.streams[h].finish(float(t[-1]))
            out += _to_segments(runs, hid, self.hand_agents[h], self.object_ids, self.table, self.codec,
                                self.touch, h)
        self.emitted += out
        return out

    def _compact(self, margin: float) -> None:
        """Drop the frames before the next window's start (amortised: only once they fill half the buffer)."""
        n, ready = self._n, self._ready
        start = self._t[min(ready, n - 1)] - margin  # the next window starts at or after this
        k = max(0, int(np.searchsorted(self._t[:n], start, side="left")) - 1)
        if k <= self._cap // 2:
            return
        self._t[: n - k] = self._t[k:n]
        for arr in self._hands + self._objs:
            arr[: n - k] = arr[k:n]
        self._n, self._ready = n - k, ready - k
        # A hand last seen before the kept frames is in a long gap: the same as never seen (-1).
        self._last_valid = [p - k if p >= k else -1 for p in self._last_valid]

    def finish(self) -> list[Segment]:
        """End of the recording: label the remaining frames, return every provisional segment not yet
        returned, and (``keep_recording``) re-segment the whole recording for :meth:`result`.

        Returns
        -------
        list of ingest.formats.Segment
            Empty when no frame was pushed.

        Raises
        ------
        ValueError
            As :func:`~ingest.parser.segmentation.segment` (every hand lost for the whole recording).
        """
        if self._n == 0:
            return []
        self._finished = True
        if self._ready >= self._n:
            out: list[Segment] = []
            for h, hid in enumerate(self.hand_ids):
                runs = self.streams[h].finish(float(self._t[self._n - 1]))
                out += _to_segments(runs, hid, self.hand_agents[h], self.object_ids, self.table, self.codec,
                                    self.touch, h)
            self.emitted += out
        else:
            out = self._advance(final=True)
        if self.keep_recording:
            n = self._n
            scene = Scene(time=self._t[:n].copy(), hand_ids=self.hand_ids, hand_agents=self.hand_agents,
                          hand_points=[h[:n] for h in self._hands], object_ids=self.object_ids,
                          object_roles=self.roles, object_shapes=self.shapes, object_geoms=[o[:n] for o in self._objs])
            self.final = segment_scene(scene, self.header, self.given, self.table, self.source)
        return out

    def provisional(self) -> Segments:
        """The provisional segments returned so far, as a ``segments/1`` document (the running estimates
        recorded in ``parser``).

        Raises
        ------
        ValueError
            If none was returned yet.
        """
        calibration = self.contact.estimate()[1] if self.given.calibrate_contact else {}
        return _build(self.header, self.emitted, self.table.motions,
                      parser_record(self.given, self.config, self.table, calibration))

    def result(self) -> Segments:
        """The ``segments/1`` document: after :meth:`finish` with ``keep_recording``, the final pass
        (equal to :func:`~ingest.parser.segmentation.segment` of the frames pushed); otherwise the
        provisional segments (:meth:`provisional`).

        Raises
        ------
        ValueError
            If there is no segment.
        """
        return self.final if self.final is not None else self.provisional()


@dataclass
class OnlineReplay:
    """What :func:`segment_online` measured on a recording replayed frame by frame.

    Attributes
    ----------
    segments : ingest.formats.Segments
        The final pass: equal to :func:`~ingest.parser.segmentation.segment`.
    provisional : list of ingest.formats.Segment
        The provisional segments, in the order returned.
    latency : list of float
        For each provisional segment: stream time (the time stamp of the frame whose push returned
        it, not wall time) minus the segment's end, s; those returned by ``finish`` count from the
        last frame.
    latency_frames : list of int
        The same in frames: pushes after the first frame at or past the segment's end.
    parser : OnlineParser
        The parser, finished.
    """

    segments: Segments
    provisional: list[Segment]
    latency: list[float]
    latency_frames: list[int]
    parser: OnlineParser


def segment_online(tracks: Tracks, config: ParserConfig | None = None, rules: RuleTable | None = None,
                   batch: float | None = None) -> OnlineReplay:
    """Replay a recording through :class:`OnlineParser` frame by frame.

    Parameters
    ----------
    tracks : ingest.formats.Tracks
    config : ParserConfig, optional
    rules : RuleTable, optional
        As for :func:`~ingest.parser.segmentation.segment`.
    batch : float, optional
        As for :class:`OnlineParser`.

    Returns
    -------
    OnlineReplay
        The final segments, the provisional ones and their latencies.

    Raises
    ------
    ValueError
        As :func:`~ingest.parser.segmentation.segment`.

    Notes
    -----
    O(N * window * H * O) numpy work in batches, plus one offline parse (see :class:`OnlineParser`).

    Examples
    --------
    >>> from ingest.parser.segmentation import _example_tracks
    >>> replay = segment_online(_example_tracks())
    >>> replay.latency_frames, replay.segments.segments[-1].motion
    ([10, 10, 0], 'move')
    """
    parser = OnlineParser(tracks, config, rules, batch)
    a = tracks.arrays
    t = a.time
    provisional: list[Segment] = []
    latency: list[float] = []
    frames: list[int] = []

    def at(end: float) -> int:  # the first frame at or past a segment's end (ends are rounded to 1e-6 s)
        return int(np.searchsorted(t, end - 1e-6, side="left"))

    for i, ti in enumerate(t):
        got = parser.push(float(ti), {h: a.hands[h][i] for h in parser.hand_ids},
                          {o: a.objects[o][i] for o in parser.object_ids})
        provisional += got
        latency += [float(ti) - s.end for s in got]
        frames += [i - at(s.end) for s in got]
    last = parser.finish()
    provisional += last
    latency += [max(0.0, float(t[-1]) - s.end) for s in last]
    frames += [max(0, t.size - 1 - at(s.end)) for s in last]
    return OnlineReplay(parser.result(), provisional, latency, frames, parser)
