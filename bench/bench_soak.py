"""Soak benchmark (not a test): the server's memory over a stream of uploads, and planner lookup
latency idle vs while uploads are ingested, side by side in one run.

    .venv/bin/python bench/bench_soak.py [--seconds 60] [--readers 4] [--uploaders 1] [--code DIR] [--client processes]
        [--env K=V[,K=V...] ...]

``taskkb serve`` in a subprocess on a fresh on-disk data directory (``--code``: another checkout,
by PYTHONPATH). Uploads are segments/1 demonstrations (the example truth files under new ids,
durations jittered), ``?wait=true`` one after another per uploader; readers ask
``GET /primitives`` on keep-alive connections. RSS of the web process (and with its children) is
read from /proc at the start, every 5 s and at the end. Then the server is restarted on the same data,
takes one more upload and 5 s of lookups (its caches filled as after any first write): the restart's
level, what the soak's end is compared with (``--extra-env K=V`` runs the soak's server with a setting,
e.g. ``TASKKB_STORE_FLUSH_MB=0`` for RocksDB's own unbounded memtables). Each ``--env`` is one more soak
after the one with the defaults, in the same run: e.g. ``--env TASKKB_LEARNER_PROCESS=false`` learns in the
writer thread.
"""

from __future__ import annotations

import argparse
import http.client
import json
import multiprocessing
import multiprocessing.pool
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sparql_isolation import LOOKUP, ROOT, TOKEN, _children, _free_port, _rss_mb, _start, env_variants  # noqa: E402


def _docs() -> list[dict]:
    paths = sorted((ROOT / "tests" / "data" / "examples").glob("*.truth.json"))
    return [json.loads(p.read_text()) for p in paths]


def _uploader(port: int, k: int, stop: threading.Event, done: list[int], limit: int = 0) -> None:
    docs, rng = _docs(), np.random.default_rng(k)
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=300)
    i = 0
    while not stop.is_set() and not (limit and i >= limit):
        d = json.loads(json.dumps(docs[i % len(docs)]))
        d["demo_id"] = f"soak-{k}-{i:05d}"
        scale = float(rng.uniform(0.9, 1.1))
        for s in d["segments"]:
            s["start"], s["end"] = round(s["start"] * scale, 4), round(s["end"] * scale, 4)
        conn.request("POST", "/demonstrations?wait=true", body=json.dumps(d).encode(),
                     headers={"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"})
        r = conn.getresponse()
        r.read()
        done.append(r.status)
        i += 1
    conn.close()


def timed_lookups(port: int, more: Callable[[int], bool], out: list[float] | None = None,
                  timeout: float = 300) -> list[float]:
    """Lookups on one keep-alive connection while ``more(lookups so far)``: their latencies in ms,
    appended to ``out`` as they come (a new list if None), which is returned."""
    out = [] if out is None else out
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    done = 0
    while more(done):
        t = time.perf_counter()
        conn.request("GET", LOOKUP)
        conn.getresponse().read()
        out.append((time.perf_counter() - t) * 1000)
        done += 1
    conn.close()
    return out


def _reader(port: int, stop: threading.Event, out: list[float]) -> None:
    timed_lookups(port, lambda _: not stop.is_set(), out)


def _reader_until(args: tuple[int, float]) -> list[float]:
    """A reader in a client process of its own: lookups until ``time.monotonic()`` (one clock for all
    processes) passes the deadline; their latencies in ms."""
    port, until = args
    return timed_lookups(port, lambda _: time.monotonic() < until)


def _reader_processes(port: int, readers: int, until: float) -> tuple[multiprocessing.pool.Pool, Any]:
    """``readers`` client processes reading until ``until`` (no GIL shared with this process's
    uploaders); the pool and its pending result (a list of latency lists)."""
    pool = multiprocessing.get_context("fork").Pool(readers)
    return pool, pool.map_async(_reader_until, [(port, until)] * readers)


def _read_for(port: int, readers: int, seconds: float, processes: bool = False) -> list[float]:
    if processes:
        pool, pending = _reader_processes(port, readers, time.monotonic() + seconds)
        with pool:
            return [x for xs in pending.get() for x in xs]
    stop, out = threading.Event(), []  # type: ignore[var-annotated]
    threads = [threading.Thread(target=_reader, args=(port, stop, out)) for _ in range(readers)]
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--readers", type=int, default=4)
    ap.add_argument("--uploaders", type=int, default=1)
    ap.add_argument("--code", type=Path, default=ROOT)
    ap.add_argument("--extra-env", action="append", default=[], help="K=V for the soak's server")
    ap.add_argument("--env", action="append", default=[],
                    help="K=V[,K=V...]: one more soak with these settings, after the one with the defaults")
    ap.add_argument("--client", choices=("threads", "processes"), default="threads",
                    help="readers as threads of this process (default) or as client processes")
    args = ap.parse_args()
    base = env_variants([",".join(args.extra_env)])[1]
    for label, variant in zip(["defaults", *args.env], env_variants(args.env), strict=True):
        print(f"== settings: {label}", flush=True)
        _soak(args, {**base, **variant})


def _soak(args: argparse.Namespace, extra: dict[str, str]) -> None:
    """One soak and restart (the module docstring), its server with the settings ``extra``."""
    procs = args.client == "processes"
    with tempfile.TemporaryDirectory(prefix="bench-soak-") as tmp:
        port = _free_port()
        os.environ.update(extra)  # the soak's server inherits them; the restart below does not
        proc = _start(os.path.join(tmp, "data"), port, args.code, 0)
        for k in extra:
            del os.environ[k]
        try:
            idle = _read_for(port, args.readers, 5, procs)
            rss0 = _rss_mb(proc.pid)
            stop, statuses, lat = threading.Event(), [], []  # type: ignore[var-annotated]
            t0, samples = time.monotonic(), []
            readers = _reader_processes(port, args.readers, t0 + args.seconds) if procs else None  # forked first
            ups = [threading.Thread(target=_uploader, args=(port, k, stop, statuses)) for k in range(args.uploaders)]
            reads = [] if procs else [threading.Thread(target=_reader, args=(port, stop, lat))
                                      for _ in range(args.readers)]
            for t in ups + reads:
                t.start()
            while time.monotonic() - t0 < args.seconds:
                time.sleep(5)
                web = _rss_mb(proc.pid)
                samples.append((round(time.monotonic() - t0), round(web), len(statuses)))
            stop.set()
            for t in ups + reads:
                t.join()
            if readers is not None:
                with readers[0]:
                    lat = [x for xs in readers[1].get() for x in xs]
            web = _rss_mb(proc.pid)
            tree = web + sum(_rss_mb(c) for c in _children(proc.pid))
            n = len(statuses)
            print(f"code {args.code}: {n} uploads in {args.seconds:g} s ({dict((s, statuses.count(s)) for s in set(statuses))}), "
                  f"{args.readers} readers as {args.client}")
            print(f"web RSS {rss0:.0f} -> {web:.0f} MB ({(web - rss0) / max(n, 1):.2f} MB per upload); with children {tree:.0f} MB")
            print("samples (s, web MB, uploads):", samples)
            print(f"lookup p99 idle {np.percentile(idle, 99):.1f} ms, under uploads {np.percentile(lat, 99):.1f} ms "
                  f"(x{np.percentile(lat, 99) / np.percentile(idle, 99):.1f})")
        finally:
            _stop(proc)
        proc = _start(os.path.join(tmp, "data"), port, args.code, 0)
        try:
            statuses = []
            _uploader(port, 99, threading.Event(), statuses, limit=1)
            _read_for(port, args.readers, 5)
            again = _rss_mb(proc.pid)
            print(f"restarted on the same data, after one upload ({statuses}) and 5 s of lookups: web RSS {again:.0f} MB "
                  f"(the soak ended {web - again:+.0f} MB from it)")
        finally:
            _stop(proc)


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()


if __name__ == "__main__":
    main()
