"""Benchmark of researcher SPARQL against the server (not a test): what runaway queries cost the
server, planner lookup latency idle and while they run, and how many tiny queries are refused as busy
from 8 and 16 clients.

    .venv/bin/python bench/bench_sparql_isolation.py [--store disk|memory|remote] [--triples 2000] [--seconds 4]
                                                     [--code DIR] [--as-limit-gb 0] [--env K=V[,K=V...] ...]

The server is ``taskkb serve`` in a subprocess holding ``--triples`` triples: over the on-disk store in a
temporary data directory (``disk``), in memory (``memory``: ``--memory``), or over an ``oxigraph serve``
the benchmark starts (``remote``: ``--store oxigraph+http://...``, the server's own query timeout 60 s);
``--code`` runs another checkout's server (PYTHONPATH), to measure a commit before a change side by side
with this one; ``--as-limit-gb`` caps the whole server's address space (``prlimit``) so that an
unguarded server cannot take the machine. The runaway query, two at once, is ``SELECT * { ?a ?b ?c .
?d ?e ?f } ORDER BY ?c ?f`` (triples squared rows sorted before the first) on the embedded stores; on
the remote one an ORDER BY over an aggregate of triples cubed rows (minutes of the remote server's CPU,
little of its memory: what it costs the remote machine is not ours to bound). RSS is sampled every 50 ms
from /proc: the web process, and it with its children (the remote server not counted).
"""

from __future__ import annotations

import argparse
import http.client
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TOKEN = "bench-token"
RUNAWAY = "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f } ORDER BY ?c ?f"
RUNAWAY_REMOTE = ("SELECT ?c (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?a ?b ?c . ?d ?e ?f . ?x ?y ?z } } "
                  "GROUP BY ?c ORDER BY ?c")
TINY = "ASK { GRAPH ?g { ?s ?p 42 } }"
LOOKUP = "/primitives?motion=hold&object=table_top"


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(port: int, path: str, timeout: float = 120) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request("GET", path)
        r = conn.getresponse()
        r.read()
        return r.status
    except (OSError, http.client.HTTPException):
        return 0  # the server dropped the connection (or died)
    finally:
        conn.close()


def _sparql(q: str) -> str:
    return "/sparql?" + urllib.parse.urlencode({"query": q})


def _rss_mb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024
    except (OSError, StopIteration):
        return 0.0


def _children(pid: int) -> list[int]:
    try:
        out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    except OSError:
        return []
    return [int(p) for p in out.split()]


def _p99(ms: list[float]) -> float:
    return float(np.percentile(ms, 99)) if ms else float("nan")


def _lookups_until(port: int, stop: threading.Event) -> list[float]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    out: list[float] = []
    while not stop.is_set():
        t = time.perf_counter()
        try:
            conn.request("GET", LOOKUP)
            conn.getresponse().read()
        except (OSError, http.client.HTTPException):  # the server died: what was measured until then
            break
        out.append((time.perf_counter() - t) * 1000)
    conn.close()
    return out


def _await(proc: subprocess.Popen, port: int, path: str, timeout: float, within: float, what: str) -> None:
    """Poll ``path`` until it answers 200; after ``within`` s kill ``proc`` and stop the bench."""
    deadline = time.monotonic() + within
    while _get(port, path, timeout) != 200:
        if time.monotonic() > deadline:
            proc.kill()
            raise SystemExit(f"{what} did not start")
        time.sleep(0.2)


def env_variants(values: list[str]) -> list[dict[str, str]]:
    """The settings of each ``--env K=V[,K=V...]`` value, after the defaults (``{}``) first.

    >>> env_variants(["A=1,B=2", "C=3"])
    [{}, {'A': '1', 'B': '2'}, {'C': '3'}]
    """
    return [{}] + [dict(kv.split("=", 1) for kv in v.split(",") if kv) for v in values]


def _start(data: str, port: int, code: Path, as_limit_gb: float, store: list[str] | None = None,
           settings: dict[str, str] | None = None) -> subprocess.Popen:
    """``taskkb serve`` of the checkout ``code`` (``settings``: more environment, e.g. TASKKB_... = ...)."""
    store = store or []
    env = {**os.environ, "PYTHONPATH": str(code), "TASKKB_LOG_REQUESTS": "false", **(settings or {})}
    where = store if store == ["--memory"] else ["--data", data, *store]
    cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), *where, "--token", TOKEN]
    if as_limit_gb:
        cmd = ["prlimit", f"--as={int(as_limit_gb * 2**30)}", *cmd]
    proc = subprocess.Popen(cmd, cwd=code, env=env, stderr=subprocess.DEVNULL)
    _await(proc, port, "/health", 5, 120, "the server")
    return proc


def _load(port: int, triples: int) -> None:
    body = "".join(f"<http://x/s{i}> <http://x/p> {i} .\n" for i in range(triples)).encode()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    conn.request("PUT", "/rdf-graphs?graph=http://x/g", body=body,
                 headers={"Authorization": f"Bearer {TOKEN}", "Content-Type": "text/turtle"})
    assert conn.getresponse().status in (201, 204)
    conn.close()


def _oxigraph(location: str) -> tuple[subprocess.Popen, str]:
    """An ``oxigraph serve`` on a free port (its own query timeout 60 s), and its URL."""
    port = _free_port()
    exe = str(Path(sys.executable).with_name("oxigraph"))
    proc = subprocess.Popen([exe, "serve", "--location", location, "--bind", f"127.0.0.1:{port}", "--timeout-s", "60"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _await(proc, port, "/query?query=ASK%7B%7D", 2, 30, "oxigraph serve")
    return proc, f"http://127.0.0.1:{port}"


def _runaways(port: int, pid: int, runaway: str = RUNAWAY) -> dict[str, float]:
    stop = threading.Event()
    lat: list[list[float]] = []
    looker = threading.Thread(target=lambda: lat.append(_lookups_until(port, stop)))
    statuses: list[int] = []
    runs = [threading.Thread(target=lambda: statuses.append(_get(port, _sparql(runaway)))) for _ in range(2)]
    web_peak = tree_peak = 0.0
    base = _rss_mb(pid)
    t0 = time.monotonic()
    looker.start()
    for r in runs:
        r.start()
    while any(r.is_alive() for r in runs):
        web = _rss_mb(pid)
        web_peak = max(web_peak, web)
        tree_peak = max(tree_peak, web + sum(_rss_mb(c) for c in _children(pid)))
        time.sleep(0.05)
    answered = time.monotonic() - t0
    while _get(port, _sparql(TINY), 120) != 200 and time.monotonic() - t0 < 300:  # until /sparql answers again
        if _get(port, "/health", 5) == 0:  # the server itself is gone
            break
        time.sleep(0.1)
    free_again = time.monotonic() - t0
    stop.set()
    looker.join()
    return {"web_base_mb": base, "web_peak_mb": web_peak, "tree_peak_mb": tree_peak, "answered_s": answered,
            "sparql_free_again_s": free_again, "lookup_p99_ms": _p99(lat[0]),
            "runaway_statuses": Counter(statuses)}  # type: ignore[dict-item]


def _busy_rate(port: int, clients: int, seconds: float) -> tuple[Counter, float]:
    counts: Counter = Counter()
    lock = threading.Lock()
    end = time.monotonic() + seconds

    def client() -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
        path = _sparql(TINY)
        while time.monotonic() < end:
            try:
                conn.request("GET", path)
                r = conn.getresponse()
                r.read()
                status = r.status
            except (OSError, http.client.HTTPException):
                status, conn = 0, http.client.HTTPConnection("127.0.0.1", port, timeout=120)
            with lock:
                counts[status] += 1
        conn.close()

    threads = [threading.Thread(target=client) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    total = sum(counts.values())
    return counts, counts[503] / total if total else float("nan")


def _measure(args: argparse.Namespace, extra: dict[str, str]) -> None:
    """One server (with the settings ``extra`` in its environment) through the whole sequence."""
    name = f"code {args.code}  store {args.store}  triples {args.triples}" + \
        (f"  {','.join(f'{k}={v}' for k, v in extra.items())}" if extra else "")
    with tempfile.TemporaryDirectory(prefix="bench-sparql-") as tmp:
        port = _free_port()
        remote = None
        store: list[str] = {"disk": [], "memory": ["--memory"]}.get(args.store, [])
        if args.store == "remote":
            remote, url = _oxigraph(os.path.join(tmp, "oxigraph"))
            store = ["--store", f"oxigraph+{url}"]
        proc = _start(os.path.join(tmp, "data"), port, args.code, args.as_limit_gb, store, extra)
        try:
            _load(port, args.triples)
            assert _get(port, _sparql(TINY)) == 200  # the SPARQL side is up (worker processes started)
            stop = threading.Event()
            timer = threading.Timer(args.seconds, stop.set)
            timer.start()
            idle = _lookups_until(port, stop)
            print(name)
            print(f"lookup p99 idle: {_p99(idle):.1f} ms")
            for clients in (8, 16):
                counts, rate = _busy_rate(port, clients, args.seconds)
                print(f"tiny queries, {clients} clients, {args.seconds:g} s: {dict(counts)}  503 rate {rate:.1%}")
            r = _runaways(port, proc.pid, RUNAWAY_REMOTE if args.store == "remote" else RUNAWAY)
            print(f"2 runaway ORDER BY: answers {dict(r['runaway_statuses'])} after {r['answered_s']:.1f} s; "
                  f"/sparql answers again after {r['sparql_free_again_s']:.1f} s")
            print(f"  web process RSS {r['web_base_mb']:.0f} -> peak {r['web_peak_mb']:.0f} MB; "
                  f"with its children peak {r['tree_peak_mb']:.0f} MB")
            print(f"  lookup p99 meanwhile: {r['lookup_p99_ms']:.1f} ms")
            print(f"server alive after: {proc.poll() is None}")
        finally:
            for p in (proc, remote):
                if p is None:
                    continue
                p.terminate()
                try:
                    p.wait(30)
                except subprocess.TimeoutExpired:
                    p.kill()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--triples", type=int, default=2000)
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--code", type=Path, default=ROOT, help="the checkout whose server runs")
    ap.add_argument("--as-limit-gb", type=float, default=0.0)
    ap.add_argument("--store", choices=["disk", "memory", "remote"], default="disk")
    ap.add_argument("--env", action="append", default=[],
                    help="K=V[,K=V...]: one more server per value, with these settings (e.g. "
                    "TASKKB_SPARQL_NICE=0), after the one without")
    args = ap.parse_args()
    for extra in env_variants(args.env):
        _measure(args, extra)


if __name__ == "__main__":
    main()
