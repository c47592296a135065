"""Ingest throughput, end to end: upload bytes -> durable job -> worker pool -> store on disk.

Measures segments/1 and tracks/1 demonstrations per second side by side in one run, all of one
task (so every ingest also recomputes the task's skill library and task graph from all demos so far),
with the oxigraph store, the array store and the job table on disk. Prints the figures and the ratio.

    .venv/bin/python bench/bench_ingest.py [--segments 30] [--tracks 12] [--processes 1]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ingest.simulate import simulate  # noqa: E402
from ingest.worker import open_pool  # noqa: E402


def run(payloads: list[bytes], processes: int) -> tuple[float, float]:
    """Seconds to accept (validate + record) and to finish all jobs, on a fresh data directory."""
    with tempfile.TemporaryDirectory(prefix="taskkb-bench-") as data:
        pool = open_pool(data, processes=processes).start()
        try:
            t0 = time.perf_counter()
            jobs = [pool.queue.submit(p, filename="demo.json") for p in payloads]
            t1 = time.perf_counter()
            pool.notify()
            for j in jobs:
                got = pool.wait(j.job, timeout=3600)
                assert got.state == "done", got.error
            t2 = time.perf_counter()
        finally:
            pool.stop()
            pool.ingestor.store.close()
    return t1 - t0, t2 - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=30, help="segments/1 demonstrations")
    ap.add_argument("--tracks", type=int, default=12, help="tracks/1 demonstrations")
    ap.add_argument("--processes", type=int, default=1, help="parser processes of the pool")
    args = ap.parse_args()
    seg, trk = [], []
    n = max(args.segments, args.tracks)
    for seed in range(n):
        tracks, truth = simulate(seed, legs=2, demo_id=f"bench-{seed}")
        truth["demo_id"] = tracks["demo_id"]
        if seed < args.segments:
            seg.append(json.dumps(truth).encode())
        if seed < args.tracks:
            trk.append(json.dumps(tracks).encode())
    print(f"ingest end to end, store on disk, {args.processes} parser process(es), one task")
    rates = {}
    for name, payloads in (("segments/1", seg), ("tracks/1", trk)):
        accept, total = run(payloads, args.processes)
        mb = sum(map(len, payloads)) / len(payloads) / 1e6
        rates[name] = len(payloads) / total
        print(f"  {name:10s} {len(payloads):3d} demos ({mb:.2f} MB each): accept {len(payloads) / accept:7.1f}/s, "
              f"done {rates[name]:6.2f} demos/s ({1000 * total / len(payloads):.0f} ms each)")
    print(f"  ratio segments/1 : tracks/1 = {rates['segments/1'] / rates['tracks/1']:.1f} : 1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
