"""The causal online parser: its final pass equals the offline parse, its provisional segments come
within 0.5 s of stream time (time stamps, dropped frames and dropouts included), and they depend only
on the past."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from testdata import KTH_SAMPLE

from ingest.formats import Tracks, parse_document, parse_file
from ingest.parser.importers.kth import load_kth
from ingest.parser.metrics import evaluate
from ingest.parser.online import OnlineParser, segment_online
from ingest.parser.segmentation import segment
from ingest.parser.simulate import simulate
from ingest.parser.state_variables import keypoint_noise, scene_from_tracks

#: The issue's conditions, one demonstration each (the bench replays more).
CONDITIONS = {
    "4 legs, flip, 10 mm": {"legs": 4, "noise_mm": 10.0, "flip": True},
    "8% tracker dropout": {"legs": 4, "noise_mm": 3.0, "lost_fraction": 0.08},
    "2 legs, 12 mm": {"legs": 2, "noise_mm": 12.0},
}


def _recording(name: str, example_pairs: list[tuple[Path, Path]]) -> Tracks:
    if name == "KTH":
        return load_kth(KTH_SAMPLE)
    if name.startswith("example"):
        tr = parse_file(str(example_pairs[int(name[-1])][0]))
    else:
        tr = parse_document(simulate(5, **CONDITIONS[name])[0])
    assert isinstance(tr, Tracks)
    return tr


#: The noisy conditions widen the speed window, so the parser labels every frame: 10-20 s each here.
SLOW = {"4 legs, flip, 10 mm", "2 legs, 12 mm"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in ["example 0", "example 1", *CONDITIONS, "KTH"]])
def test_final_pass_equals_offline_and_provisional_latency_is_half_a_second(
        name: str, example_pairs: list[tuple[Path, Path]]) -> None:
    """Default settings. Per demonstration: the result equals segment() exactly; every provisional
    segment came at most 0.5 s after its end, in stream seconds (the time stamp of the push that
    returned it) and in frames (15 at 30 fps, 60 at 120 fps); the provisional
    timeline agrees with the final one on >= 95% of the hand frames."""
    tr = _recording(name, example_pairs)
    replay = segment_online(tr)
    offline = segment(tr)
    assert [s.model_dump() for s in replay.segments.segments] == [s.model_dump() for s in offline.segments]
    assert replay.segments.parser == offline.parser  # the whole recording's noise and calibration
    assert len(replay.latency_frames) == len(replay.provisional) > 0
    assert max(replay.latency_frames) <= math.floor(0.5 * tr.fps + 1e-9), (name, max(replay.latency_frames))
    late = [(s.hand, s.end, round(lat, 3)) for s, lat in zip(replay.provisional, replay.latency, strict=True)
            if lat > 0.5 + 1e-9]
    assert not late, (name, late)  # in stream seconds: a frame the tracker dropped counts its interval
    agree = evaluate(replay.parser.provisional(), offline, tr.arrays.time).accuracy
    assert agree >= 0.95, (name, agree)


def _push_all(parser: OnlineParser, tr: Tracks, upto: int) -> list[tuple[int, dict]]:
    a = tr.arrays
    out = []
    for i in range(upto):
        for s in parser.push(float(a.time[i]), {h: a.hands[h][i] for h in parser.hand_ids},
                             {o: a.objects[o][i] for o in parser.object_ids}):
            out.append((i, s.model_dump()))
    return out


def test_provisional_segments_depend_only_on_the_frames_pushed_so_far() -> None:
    """Causal: a stream cut halfway returns, push by push, what the whole stream returned by then, and
    its running noise estimate is the one of the first half, not of the recording. The cut stream's
    parser is given a header whose frames are far noisier (20 mm): they are not used."""
    doc = simulate(9, legs=2, noise_mm=6.0)[0]
    tr = parse_document(doc)
    assert isinstance(tr, Tracks)
    rng = np.random.default_rng(0)
    for hand in doc["hands"].values():
        hand["positions"] = [None if p is None else (np.asarray(p) + rng.normal(0, 0.02, np.shape(p))).tolist()
                             for p in hand["positions"]]
    noisy = parse_document(doc)
    assert isinstance(noisy, Tracks)
    n = tr.arrays.time.size
    full, half = OnlineParser(tr), OnlineParser(noisy)
    got_full = _push_all(full, tr, n)
    got_half = _push_all(half, tr, n // 2)
    assert got_half and got_half == [g for g in got_full if g[0] < n // 2]
    scene = scene_from_tracks(tr)
    first = keypoint_noise(scene.time[: n // 2], [p[: n // 2] for p in scene.hand_points])
    assert half.noise.sigma() == pytest.approx(first, rel=0.02)
    full.finish()
    assert full.noise.sigma() == pytest.approx(keypoint_noise(scene.time, scene.hand_points), rel=0.02)


def test_a_dropout_shorter_than_max_gap_is_not_waited_for() -> None:
    """A hand lost for 0.4 s (< max_gap 0.5 s) from 0.15 s after a segment ends, while the next label
    is still to last min_duration: that segment still comes within 0.5 s (waiting for the dropout's end,
    as the parser did before, took 17 frames = 0.6 s here), and the final pass interpolates the
    dropout as offline does."""
    doc, _ = simulate(3, noise_mm=2.0, dropouts=False)
    tr = parse_document(doc)
    assert isinstance(tr, Tracks)
    segs = segment(tr).segments
    t = tr.arrays.time
    target = next(s for s in segs if s.end > 3.0 and s.end < t[-1] - 2.0 and s.motion != "idle")
    i0 = int(np.searchsorted(t, target.end + 0.15))
    lost = np.flatnonzero((t >= t[i0]) & (t < t[i0] + 0.4))
    for i in lost:
        doc["hands"][target.hand]["positions"][i] = None
    tr = parse_document(doc)
    assert isinstance(tr, Tracks)
    replay = segment_online(tr)
    assert [s.model_dump() for s in replay.segments.segments] == [s.model_dump() for s in segment(tr).segments]
    mine = [(s, f) for s, f in zip(replay.provisional, replay.latency_frames, strict=True)
            if s.hand == target.hand and abs(s.end - target.end) < 0.25]
    assert mine, (target, [s for s in replay.provisional if s.hand == target.hand])
    assert all(f <= 15 for _, f in mine), mine


def test_online_parser_rejects_time_going_back(example_pairs: list[tuple[Path, Path]]) -> None:
    tr = parse_file(str(example_pairs[0][0]))
    assert isinstance(tr, Tracks)
    p = OnlineParser(tr)
    frame = {h: tr.arrays.hands[h][0] for h in tr.hands}, {o: tr.arrays.objects[o][0] for o in tr.objects}
    p.push(0.0, *frame)
    with pytest.raises(ValueError, match="does not follow"):
        p.push(0.0, *frame)
    a = tr.arrays
    for i in range(1, 60):
        p.push(float(a.time[i]), {h: a.hands[h][i] for h in tr.hands}, {o: a.objects[o][i] for o in tr.objects})
    p.finish()
    with pytest.raises(ValueError, match="finished"):  # a finished parser takes no more frames
        p.push(float(a.time[60]), *frame)


def test_without_the_recording_memory_is_bounded_by_the_window() -> None:
    """keep_recording=False: the buffer stays a few windows long, and the result is the provisional
    segments (no final pass)."""
    tr = parse_document(simulate(11, legs=4, noise_mm=3.0)[0])
    assert isinstance(tr, Tracks)
    parser = OnlineParser(tr, keep_recording=False)
    got = _push_all(parser, tr, tr.arrays.time.size)
    rest = parser.finish()
    n = tr.arrays.time.size
    window = (2 * parser.config.speed_half_window + parser.config.onset_window + parser.config.max_gap) / float(
        np.median(np.diff(tr.arrays.time)))
    assert n > 1000 and parser._cap <= max(512, 8 * window) < n / 2, (parser._cap, window, n)
    assert parser.final is None
    assert [s.model_dump() for s in parser.result().segments] == sorted(
        [g[1] for g in got] + [s.model_dump() for s in rest], key=lambda s: (s["agent"], s["hand"], s["start"]))


def _without_frames(doc: dict, drop: np.ndarray) -> Tracks:
    keep = np.setdiff1d(np.arange(len(doc["time"])), drop)
    out = dict(doc, time=[doc["time"][i] for i in keep])
    out["hands"] = {h: dict(v, positions=[v["positions"][i] for i in keep]) for h, v in doc["hands"].items()}
    out["objects"] = {o: v if v.get("static") else dict(v, positions=[v["positions"][i] for i in keep])
                      for o, v in doc["objects"].items()}
    tr = parse_document(out)
    assert isinstance(tr, Tracks)
    return tr


def test_latency_holds_in_stream_seconds_when_frames_are_dropped() -> None:
    """Two frames in a row dropped (never pushed) 0.17 s after every segment end, where the next label's
    min_duration (0.2 s) runs out, and again 0.40 s after it, about when the segment is due: every
    provisional segment still comes within 0.5 s of stream time (time stamps, not frames), and the
    final pass equals the offline parse of the frames that came."""
    doc, _ = simulate(3, noise_mm=2.0, dropouts=False, drop_fraction=0.0)
    tr = parse_document(doc)
    assert isinstance(tr, Tracks)
    t = tr.arrays.time
    first = [int(np.searchsorted(t, s.end + d)) for s in segment(tr).segments for d in (0.17, 0.40)]
    drop = np.unique([i + k for i in first for k in (0, 1) if 0 < i + k < t.size - 1])
    thin = _without_frames(doc, drop)
    assert np.diff(thin.arrays.time).max() > 2.5 / 30  # the gaps are there
    replay = segment_online(thin)
    assert [s.model_dump() for s in replay.segments.segments] == [s.model_dump() for s in segment(thin).segments]
    assert len(replay.latency) > 10
    late = [(s.hand, s.motion, s.end, round(lat, 3)) for s, lat in zip(replay.provisional, replay.latency, strict=True)
            if lat > 0.5 + 1e-9]
    assert not late, late


def test_the_interval_percentile_is_numpys() -> None:
    """The per-push interval statistics skip numpy's dispatch but not its arithmetic: same bits."""
    from ingest.quantile import percentile_sorted

    rng = np.random.default_rng(2)
    for m in [*range(1, 66), *rng.integers(1, 65, 200)]:
        x = np.sort(rng.uniform(0.02, 0.1, int(m)))
        assert percentile_sorted(x, 90.0) == float(np.percentile(x, 90)), m
