"""A parser process's malloc settings: the parse of a big tracks/1 upload in a parser process started
as the ingest worker starts it (glibc's dynamic thresholds, a trim after each job:
``ontology.processes.writer_helper_start`` + ``ingest.prepare.prepare_in_parser``) against one with
the thresholds fixed at 128 KiB as every other taskkb process has them (``helper_process_start``),
side by side in one run.

    .venv/bin/python bench/bench_parser_memory.py [--seconds 193] [--repeat 4]

The upload is ``bench_input.recording`` (4-leg demonstrations back to back). Prints, per variant, the
best and median CPU seconds of a parse inside the process (its ``process_time``; start-up, pickling
and the pipe not counted) and the process's RSS after the last one.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_input import recording  # noqa: E402

from ingest.prepare import prepare_bytes, prepare_in_parser  # noqa: E402
from ontology.processes import helper_process_start, writer_helper_start  # noqa: E402


def _timed(trim: bool, payload: bytes) -> tuple[float, int]:
    """In the pool process: CPU seconds of one parse, and the RSS in MiB after it."""
    t = time.process_time()
    (prepare_in_parser if trim else prepare_bytes)(payload, "bench.tracks.json")
    cpu = time.process_time() - t
    with open("/proc/self/status") as f:
        rss = next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) // 1024
    return cpu, rss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=193.0)
    ap.add_argument("--repeat", type=int, default=4)
    args = ap.parse_args()
    payload = json.dumps(recording(args.seconds)).encode()
    print(f"upload: {args.seconds:.0f} s recording, {len(payload) / 2**20:.1f} MiB JSON")
    ctx = multiprocessing.get_context("spawn")
    variants = (("parser process (dynamic thresholds, trim after each job)", writer_helper_start, True),
                ("fixed 128 KiB thresholds (before)", helper_process_start, False))
    medians = {}
    for name, start, trim in variants:
        with ProcessPoolExecutor(1, mp_context=ctx, initializer=start, initargs=(os.getpid(),)) as pool:
            pool.submit(_timed, trim, payload).result()  # imports and first-touch pages: not counted
            runs = [pool.submit(_timed, trim, payload).result() for _ in range(args.repeat)]
        cpus = sorted(c for c, _ in runs)
        medians[name] = cpus[len(cpus) // 2]
        print(f"  {name}: best {cpus[0]:.3f} s, median {medians[name]:.3f} s CPU per parse; RSS after {runs[-1][1]} MiB")
    new, old = (medians[n] for n, _, _ in variants)
    print(f"  parse {old / new:.2f}x faster in a parser process (medians)")


if __name__ == "__main__":
    main()
