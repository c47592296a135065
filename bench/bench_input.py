"""The input path: ``taskkb segment`` on a 3-minute, 16-leg recording, JSON in and out, and the
segments/1 upload path (``parse_bytes``) per document.

    .venv/bin/python bench/bench_input.py [--seconds 193]

The recording: simulated 4-leg LACK demonstrations back to back (``ingest.parser.simulate``), each
with legs of its own (``table_leg1`` .. ``table_leg16`` for four tables, 18 objects with the top and
the platform), a table's legs kept far away (10 m) outside its own demonstration; cut to
``--seconds``. Prints the size, the seconds of each step (best of 3, in process: start-up is not
counted) and the real-time factor of the whole (recording seconds per second of decode + validate +
segment + encode), which the issue's target (>= 500x) is about, by the wall clock and by the
process's CPU time (the same work, without the time other processes took the cores).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from ingest.parser.simulate import simulate  # noqa: E402

FAR = 10.0  # m: where a table's legs wait outside its own demonstration


def recording(seconds: float, fps: float = 30.0) -> dict:
    """A tracks/1 document of ``seconds``: 4-leg demonstrations back to back, legs renamed per table."""
    docs = []
    total, seed = 0.0, 200
    while total < seconds:
        d, _ = simulate(seed, legs=4, noise_mm=3.0, fps=fps)
        docs.append(d)
        total += d["time"][-1] + 1 / fps
        seed += 1
    out = {k: v for k, v in docs[0].items() if k not in ("time", "hands", "objects")}
    out["demo_id"] = "bench-input"
    times, spans, offset = [], [], 0.0
    for d in docs:
        t = np.asarray(d["time"]) + offset
        spans.append((len(times), len(times) + t.size))
        times.extend(t.tolist())
        offset = times[-1] + 1 / fps
    n = int(np.searchsorted(np.asarray(times), seconds))
    out["time"] = times[:n]
    out["hands"] = {}
    for h, h0 in docs[0]["hands"].items():
        out["hands"][h] = {**h0, "positions": [p for d in docs for p in d["hands"][h]["positions"]][:n]}
    out["objects"] = {}
    for oid, o0 in docs[0]["objects"].items():
        if not oid.startswith("table_leg"):  # the top and the platform: shared
            if o0.get("static"):
                out["objects"][oid] = o0
            else:
                out["objects"][oid] = {**o0, "positions": [p for d in docs for p in d["objects"][oid]["positions"]][:n]}
    for j, d in enumerate(docs):
        a, b = spans[j]
        for oid, o in d["objects"].items():
            if not oid.startswith("table_leg"):
                continue
            k = int(oid.removeprefix("table_leg"))
            pos = np.broadcast_to(np.asarray(o["positions"], float), (b - a, 2, 3)) if o.get("static") \
                else np.asarray(o["positions"], float)
            full = np.empty((len(times), 2, 3))
            full[:a], full[b:] = pos[0] + FAR, pos[-1] + FAR
            full[a:b] = pos
            out["objects"][f"table_leg{4 * j + k}"] = {**o, "static": False,
                                                       "positions": np.round(full[:n], 5).tolist()}
    return out


def best(f, repeat: int = 3, clock=time.perf_counter) -> float:
    """Best of ``repeat`` seconds of ``f()`` by ``clock`` (wall by default)."""
    runs = []
    for _ in range(repeat):
        t0 = clock()
        f()
        runs.append(clock() - t0)
    return min(runs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=193.0)
    args = ap.parse_args()
    from app.commands.segment import encode
    from ingest.formats import parse_file
    from ingest.parser.segmentation import segment

    doc = recording(args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "rec.tracks.json")
        with open(path, "w") as f:
            json.dump(doc, f, separators=(",", ":"))
        size = os.path.getsize(path)
        tracks = parse_file(path)
        duration = float(tracks.arrays.time[-1] - tracks.arrays.time[0])
        segs = segment(tracks)
        t_in = best(lambda: parse_file(path))
        t_seg = best(lambda: segment(tracks))
        t_out = best(lambda: encode(segs))
        t_all = best(lambda: encode(segment(parse_file(path))))
        cpu_all = best(lambda: encode(segment(parse_file(path))), clock=time.process_time)
    print(f"recording: {duration:.0f} s, {tracks.arrays.time.size} frames, {len(tracks.hands)} hands, "
          f"{len(tracks.objects)} objects, {size / 1e6:.1f} MB JSON, {len(segs.segments)} segments")
    print(f"decode+validate {t_in:.3f} s, segment {t_seg:.3f} s, encode {t_out:.3f} s; whole {t_all:.3f} s")
    print(f"taskkb segment real-time factor incl. JSON in and out: {duration / t_all:.0f}x wall, "
          f"{duration / cpu_all:.0f}x by this process's CPU time ({cpu_all:.3f} s; what other processes on "
          "the machine do not change) (target >= 500x)")


if __name__ == "__main__":
    main()
