"""Parser speed: frames per second on a 10-minute, 4-hand recording, offline and online, one core; and
the online parser's latency per demonstration.

The recording is simulated LACK demonstrations (4 legs, so 6 objects: 4 legs, the top and the
platform; the brief's 5 is exceeded) played back to back to 10 minutes at 30 fps. Prints the frame
rates and the real-time factors (recording seconds per processing second), measured in this run.
Online is measured on the first 2 minutes (the per-frame work does not depend on the length).

Latency (``--latency`` runs only this part): the causal online parser replayed on the issue's
conditions (seeds 100-101) and the KTH handover, default settings. Per condition: the worst
demonstration's largest provisional latency in frames and in seconds of stream time (not wall time),
the median, the worst agreement of the provisional timeline with the final one (frame accuracy),
whether every final pass equals the offline parse, and the replay's speed (frames per wall-clock
second, final pass included: noisier trackers label in smaller batches).
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from ingest.formats import Tracks, parse_document  # noqa: E402
from ingest.parser.metrics import evaluate  # noqa: E402
from ingest.parser.online import segment_online  # noqa: E402
from ingest.parser.segmentation import segment  # noqa: E402
from ingest.parser.simulate import simulate  # noqa: E402

CONDITIONS = {
    "4 legs, flip, 10 mm": {"legs": 4, "noise_mm": 10.0, "flip": True},
    "8% tracker dropout": {"legs": 4, "noise_mm": 3.0, "lost_fraction": 0.08},
    "2 legs, 12 mm": {"legs": 2, "noise_mm": 12.0},
}
KTH = Path(__file__).resolve().parents[1] / "tests" / "data" / "kth_handovers_sample" / "handover_sample"


def long_recording(minutes: float = 10.0) -> Tracks:
    """Simulated demonstrations concatenated in time until ``minutes`` long."""
    docs = []
    total = 0.0
    seed = 100
    while total < minutes * 60:
        doc, _ = simulate(seed, legs=4, noise_mm=3.0)
        docs.append(doc)
        total += doc["time"][-1] + 1 / 30
        seed += 1
    out = docs[0]
    time_all: list[float] = []
    offset = 0.0
    for d in docs:
        time_all += [offset + t for t in d["time"]]
        offset = time_all[-1] + 1 / 30
    out["time"] = time_all
    for h in out["hands"]:
        out["hands"][h]["positions"] = [p for d in docs for p in d["hands"][h]["positions"]]
    for o, obj in out["objects"].items():
        if not obj.get("static"):
            obj["positions"] = [p for d in docs for p in d["objects"][o]["positions"]]
    keep = int(np.searchsorted(np.array(time_all), minutes * 60))
    out["time"] = out["time"][:keep]
    for h in out["hands"]:
        out["hands"][h]["positions"] = out["hands"][h]["positions"][:keep]
    for obj in out["objects"].values():
        if not obj.get("static"):
            obj["positions"] = obj["positions"][:keep]
    out["demo_id"] = "bench-10min"
    tracks = parse_document(out)
    assert isinstance(tracks, Tracks)
    return tracks


def cut(tracks: Tracks, seconds: float) -> Tracks:
    doc = tracks.model_dump(mode="json")
    n = int(np.searchsorted(tracks.arrays.time, seconds))
    doc["time"] = doc["time"][:n]
    for h in doc["hands"].values():
        h["positions"] = h["positions"][:n]
    for o in doc["objects"].values():
        if not o.get("static"):
            o["positions"] = o["positions"][:n]
    out = parse_document(doc)
    assert isinstance(out, Tracks)
    return out


def main() -> None:
    tracks = long_recording(10.0)
    n = tracks.arrays.time.size
    duration = float(tracks.arrays.time[-1])
    segment(cut(tracks, 20.0))  # warm-up
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        segs = segment(tracks)
        runs.append(time.perf_counter() - t0)
    off = min(runs)
    short = cut(tracks, 120.0)
    t0 = time.perf_counter()
    segment_online(short)
    on = time.perf_counter() - t0
    n_on, dur_on = short.arrays.time.size, float(short.arrays.time[-1])
    print(f"recording: {duration:.0f} s, {n} frames, {len(tracks.hands)} hands, {len(tracks.objects)} objects, "
          f"{len(segs.segments)} segments")
    print(f"offline: {n / off:,.0f} frames/s, {duration / off:,.0f}x real time ({off:.3f} s, best of 3)")
    print(f"online:  {n_on / on:,.0f} frames/s, {dur_on / on:,.1f}x real time (first {dur_on:.0f} s)")
    print(f"offline / online speed ratio: {(n / off) / (n_on / on):.1f}")


def latency_row(name: str, recordings: list[Tracks]) -> None:
    worst_f, worst_s, agree, lats, same, frames, took = 0, 0.0, 1.0, [], True, 0, 0.0
    for tr in recordings:
        t0 = time.perf_counter()
        replay = segment_online(tr)
        took += time.perf_counter() - t0
        frames += tr.arrays.time.size
        offline = segment(tr)
        same &= [s.model_dump() for s in replay.segments.segments] == [s.model_dump() for s in offline.segments]
        worst_f = max(worst_f, max(replay.latency_frames))
        worst_s = max(worst_s, max(replay.latency))
        lats += replay.latency
        agree = min(agree, evaluate(replay.parser.provisional(), offline, tr.arrays.time).accuracy)
    print(f"{name:<22} {len(recordings):>5} {worst_f:>10} {worst_s:>10.3f} {np.median(lats):>9.3f} "
          f"{agree:>11.3f} {str(same):>10} {frames / took:>8,.0f}")


def latency() -> None:
    from ingest.parser.importers.kth import load_kth

    print(f"online latency         {'demos':>5} {'max frames':>10} {'max s':>10} {'median s':>9} "
          f"{'prov. agree':>11} {'== offline':>10} {'frames/s':>8}")
    for name, kw in CONDITIONS.items():
        docs = [parse_document(simulate(seed, **kw)[0]) for seed in (100, 101)]
        latency_row(name, [d for d in docs if isinstance(d, Tracks)])
    latency_row("KTH handover (120 Hz)", [load_kth(KTH)])


if __name__ == "__main__":
    if "--latency" not in sys.argv:
        main()
    latency()
