"""Ingest throughput, end to end: upload bytes -> durable job -> worker pool -> store on disk.

Measures segments/1 and tracks/1 demonstrations per second side by side in one run, all of one
task (so every write batch also recomputes the task's skill library and task graph from all demos
so far), with the oxigraph store, the array store and the job table on disk; then ``--many``
segments/1 demonstrations of one task, reporting the overall rate and the rate over the last 10%
(the throughput at that size). Prints the figures and the ratios.

    .venv/bin/python bench/bench_ingest.py [--segments 30] [--tracks 12] [--many 1000] [--processes 1] [--nice 0,10]

All jobs are submitted before the pool starts, so the writer coalesces ready jobs into batches (up
to ``ingest.worker.BATCH``); ``--batch 1`` gives the one-job-per-write figure for comparison.

What each figure counts: *accept* is submitting the jobs (the web side's work: header, durable job
row and spool file); *done* is from the first submit to the last job done (accept, the pool's
start-up and every write); *start-up* is from the pool's start to its first finished job (parser
processes spawned and importing, the first parse and write: paid once per worker, not per
demonstration); *then* is the steady state, the jobs finished after the first write batch over the
time from that batch to the last (:meth:`IngestRun.steady`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from typing import NamedTuple

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ingest.parser.simulate import simulate  # noqa: E402
from ingest.worker import BATCH, open_pool  # noqa: E402
from ontology.settings import Settings  # noqa: E402

SERVED_NICE: int = Settings.model_fields["writer_nice"].default  # what taskkb serve's ingest runs at


class IngestRun(NamedTuple):
    """What :func:`run` measured, in seconds from the first submit (``time.perf_counter``)."""

    accept: float  #: submitting every job (validate the header, durable job row and spool file, fsync)
    started: float  #: when the pool was started (all jobs submitted)
    total: float  #: when the last job read done
    finished: list[float]  #: each job's finish (its job row's ``updated``), sorted
    writer_cpu: float  #: CPU seconds of this process from the pool's start to the last job done (the writer)
    parser_cpu: float  #: CPU seconds of the parser processes (counted once they have ended)

    def cpu_bound(self, processes: int, cores: int = 2) -> float:
        """Demonstrations per second the CPU work alone allows on ``cores`` idle cores: the writer
        (one thread) and the parsers (``processes``) in parallel, whichever is slower, and no more
        than the CPU of both spread over the cores. A figure the other processes of a shared
        machine do not change; the wall-clock rates are what this machine gave."""
        n = len(self.finished)
        w, p = self.writer_cpu / n, self.parser_cpu / n
        return 1.0 / max(w, p / max(1, min(processes, cores)), (w + p) / cores)

    def startup(self) -> float:
        """Seconds from the pool's start to its first finished job: parser processes spawned and
        importing, the first parse and the first write batch (a one-off, not a throughput)."""
        return self.finished[0] - self.started

    def steady(self) -> tuple[int, float]:
        """(jobs, seconds) of the steady state: the jobs finished after the first write batch, over
        the time from that batch's finish to the last finish (the start-up and the accept excluded)."""
        first = self.finished[0]
        later = [f for f in self.finished if f > first + 1e-3]  # one batch finishes in one transaction
        return len(later), (later[-1] - first) if later else 0.0


def run(payloads: list[bytes], processes: int, batch: int, nice: int = SERVED_NICE) -> IngestRun:
    """Ingest ``payloads`` through a fresh pool on a fresh data directory.

    Every job is submitted first (timed: ``accept``), then the pool is started and each job waited
    for. ``finished`` comes from the job table (each job's completion time), so the start-up (the
    parser processes' spawn and imports, the first write) and the steady state can be told apart;
    the CPU time of the writer (this process while the pool runs) and of the parser processes
    (their spawn and imports included) is counted beside the wall clock.

    Parameters
    ----------
    payloads : list of bytes
        The uploads, submitted before the pool starts.
    processes : int
        Parser processes of the pool.
    batch : int
        Most jobs per write batch (and claimed ahead of the writer).
    nice : int, optional
        The writer thread's and parser processes' niceness (default: ``taskkb serve``'s).

    Returns
    -------
    IngestRun
        The timings.
    """
    with tempfile.TemporaryDirectory(prefix="taskkb-bench-") as data:
        pool = open_pool(data, processes=processes)
        pool.batch = pool.claim_ahead = batch
        pool.nice = nice
        children0 = _children_cpu()
        try:
            wall0, t0 = time.time(), time.perf_counter()
            jobs = [pool.queue.submit(p, filename="demo.json") for p in payloads]
            t1, c1 = time.perf_counter(), time.process_time()
            pool.start()
            for j in jobs:
                got = pool.wait(j.job, timeout=3600)
                assert got.state == "done", got.error
            t2, c2 = time.perf_counter(), time.process_time()
            finished = sorted(pool.queue.get(j.job).updated - wall0 for j in jobs)
        finally:
            pool.stop()
            pool.ingestor.store.close()
    return IngestRun(t1 - t0, t1 - t0, t2 - t0, finished, c2 - c1, _children_cpu() - children0)


def _children_cpu() -> float:
    """User + system CPU seconds of this process's ended children."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def jittered(truths: list[dict], n: int) -> list[bytes]:
    """``n`` segments/1 documents: the simulated truths under new ids with durations scaled by 0.9-1.1.

    Parameters
    ----------
    truths : list of dict
        ``segments/1`` documents to cycle through.
    n : int
        How many documents.

    Returns
    -------
    list of bytes
        Their JSON, ids ``many-00000`` ... (seeded: the same every run).
    """
    import numpy as np

    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        d = json.loads(json.dumps(truths[i % len(truths)]))
        d["demo_id"] = f"many-{i:05d}"
        scale = float(rng.uniform(0.9, 1.1))
        for s in d["segments"]:
            s["start"], s["end"] = round(s["start"] * scale, 4), round(s["end"] * scale, 4)
        out.append(json.dumps(d).encode())
    return out


def main() -> int:
    """Run the configurations the command line asks for and print their rates.

    Returns
    -------
    int
        The exit status (0).
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=30, help="segments/1 demonstrations")
    ap.add_argument("--tracks", type=int, default=12, help="tracks/1 demonstrations")
    ap.add_argument("--many", type=int, default=1000, help="segments/1 demonstrations of one task (0: skip)")
    ap.add_argument("--processes", type=int, default=1, help="parser processes of the pool")
    ap.add_argument("--batch", type=int, default=BATCH, help="most jobs per write batch")
    ap.add_argument("--nice", default=str(SERVED_NICE),
                    help=f"niceness of the writer thread and parser processes, comma-separated to compare "
                    f"(default {SERVED_NICE}, taskkb serve's; 0: the process's own)")
    args = ap.parse_args()
    nices = [int(v) for v in args.nice.split(",")]
    seg, trk, truths = [], [], []
    n = max(args.segments, args.tracks, 30)
    for seed in range(n):
        tracks, truth = simulate(seed, legs=2, demo_id=f"bench-{seed}")
        truth["demo_id"] = tracks["demo_id"]
        truths.append(truth)
        if seed < args.segments:
            seg.append(json.dumps(truth).encode())
        if seed < args.tracks:
            trk.append(json.dumps(tracks).encode())
    print(f"ingest end to end, store on disk, {args.processes} parser process(es), batches of up to "
          f"{args.batch}, one task")
    rates = {}
    runs = [("segments/1", seg), ("tracks/1", trk)]
    if args.many:
        runs.append((f"segments/1 x{args.many}", jittered(truths, args.many)))
    for (name, payloads), nice in ((r, n) for r in runs for n in nices):
        if len(nices) > 1:
            name = f"{name} nice {nice}"
        r = run(payloads, args.processes, args.batch, nice)
        accept, total, finished = r.accept, r.total, r.finished
        mb = sum(map(len, payloads)) / len(payloads) / 1e6
        rates[name] = len(payloads) / total
        n_steady, t_steady = r.steady()
        line = (f"  {name:16s} {len(payloads):5d} demos ({mb:.3f} MB each): accept {len(payloads) / accept:7.1f}/s, "
                f"done {rates[name]:7.2f} demos/s ({1000 * total / len(payloads):.0f} ms each; start-up "
                f"{r.startup():.2f} s, then " + (f"{n_steady / t_steady:.2f} demos/s" if t_steady > 0 else "one batch")
                + f"); CPU per demo: writer {1000 * r.writer_cpu / len(payloads):.0f} ms, parsers "
                f"{1000 * r.parser_cpu / len(payloads):.0f} ms: {r.cpu_bound(args.processes):.1f} demos/s on 2 idle cores")
        if len(payloads) >= 100:
            k = len(payloads) // 10
            tail = finished[-1] - finished[-k - 1]
            line += f"; last {k}: {k / tail:.2f} demos/s" if tail > 0 else f"; last {k}: in one batch"
        print(line)
    for nice in nices:
        at = f" nice {nice}" if len(nices) > 1 else ""
        print(f"  ratio segments/1 : tracks/1{at} = {rates['segments/1' + at] / rates['tracks/1' + at]:.1f} : 1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
