"""Planner lookups: the web process's CPU time per lookup and the latency percentiles, idle and while
uploads are ingested, for one or more checkouts side by side in one run (CPU per request is less
swayed by other load on a shared machine than wall-clock percentiles).

    .venv/bin/python bench/bench_lookup_cpu.py [--requests 2000] [--readers 4] [--code DIR ...] [--client processes]
        [--env K=V[,K=V...] ...]

e.g. ``--env TASKKB_HTTP_PARSER=h11,TASKKB_EVENT_LOOP=asyncio``: the pure-Python HTTP parser and event
loop beside the defaults (httptools, uvloop), in the same run.

``taskkb serve`` in a subprocess per checkout (``--code``, by PYTHONPATH; default this one) on a fresh
data directory; readers ask ``GET /primitives?motion=hold&object=table_top`` on keep-alive
connections. Under upload load one uploader posts segments/1 demonstrations with ``?wait=true``
(as ``bench_soak.py``). The CPU is the web process's own (``/proc/PID/stat`` user + system), its
parser processes not counted; under upload load it includes the writer thread's work.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from bench_soak import _uploader, timed_lookups
from bench_sparql_isolation import ROOT, _free_port, _start, env_variants

_TICK = os.sysconf("SC_CLK_TCK")


def _cpu(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def _reader(port: int, count: int) -> list[float]:
    """``count`` lookups on one keep-alive connection: their latencies in ms."""
    return timed_lookups(port, lambda done: done < count, timeout=120)


def _reader_args(args: tuple[int, int]) -> list[float]:
    return _reader(*args)


def _lookups(port: int, readers: int, total: int, processes: bool = False) -> list[float]:
    """``total`` lookups from ``readers`` threads of this process, or client processes (no shared GIL)."""
    per = total // readers
    if processes:
        import multiprocessing

        with multiprocessing.get_context("fork").Pool(readers) as pool:
            return [x for xs in pool.map(_reader_args, [(port, per)] * readers) for x in xs]
    out: list[float] = []

    def run() -> None:
        out.extend(_reader(port, per))

    threads = [threading.Thread(target=run) for _ in range(readers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--requests", type=int, default=2000)
    ap.add_argument("--readers", type=int, default=4)
    ap.add_argument("--code", type=Path, action="append")
    ap.add_argument("--client", choices=("threads", "processes"), default="threads",
                    help="readers as threads of this process (default) or as client processes")
    ap.add_argument("--env", action="append", default=[],
                    help="K=V[,K=V...]: one more server per value, with these settings (e.g. "
                    "TASKKB_SWITCH_INTERVAL_MS=5), beside the one without")
    args = ap.parse_args()
    procs = args.client == "processes"
    variants = env_variants(args.env)
    for code, extra in ((c, e) for c in args.code or [ROOT] for e in variants):
        with tempfile.TemporaryDirectory(prefix="bench-lookup-") as tmp:
            port = _free_port()
            proc = _start(os.path.join(tmp, "data"), port, code, 0, settings=extra)
            name = f"{code}{' ' + ','.join(f'{k}={v}' for k, v in extra.items()) if extra else ''}"
            try:
                _lookups(port, args.readers, 200)  # warm
                rows = []
                for load in ("idle", "uploads"):
                    stop, statuses = threading.Event(), []  # type: ignore[var-annotated]
                    up = threading.Thread(target=_uploader, args=(port, 0, stop, statuses))
                    if load == "uploads":
                        up.start()
                        time.sleep(1)
                    c0, n0, t0 = _cpu(proc.pid), len(statuses), time.perf_counter()
                    lat = _lookups(port, args.readers, args.requests, procs)
                    wall = time.perf_counter() - t0
                    cpu = _cpu(proc.pid) - c0
                    stop.set()
                    if load == "uploads":
                        up.join()
                    rows.append((load, cpu / len(lat) * 1000, np.percentile(lat, 50), np.percentile(lat, 99),
                                 len(statuses) - n0))
                    if load == "uploads":
                        print(f"{name}: uploads/s during the lookups {(len(statuses) - n0) / wall:.1f}")
                for load, cpu_ms, p50, p99, ups in rows:
                    print(f"{name}: {load:8} {cpu_ms:.2f} ms web CPU per lookup (incl. {ups} uploads' writes), "
                          f"p50 {p50:.1f} ms, p99 {p99:.1f} ms")
                print(f"{name}: p99 under uploads / idle x{rows[1][3] / rows[0][3]:.1f} ({args.readers} readers as "
                      f"{args.client})")
            finally:
                proc.terminate()
                proc.wait(30)


if __name__ == "__main__":
    main()
