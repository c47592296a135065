"""Benchmark of the HTTP service (not a test): planner lookups vs /health on the same server in the
same run, planner latency while a slow SPARQL query runs, and /sparql vs the store in process vs
rdflib's in-memory graph on the same data and queries.

    .venv/bin/python bench/bench_api.py [--demos 1000] [--seconds 5] [--clients 8]

The server is ``taskkb serve`` in a subprocess on the on-disk store in a temporary data directory,
loaded with ``--demos`` segments/1 demonstrations (the bundled and example truth files under new ids,
times jittered). Load: ``--clients`` threads, each one keep-alive HTTP connection (http.client).
"""

from __future__ import annotations

import argparse
import glob
import http.client
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TOKEN = "bench-token"


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tree_cpu(pid: int) -> float:
    """CPU seconds (user + system) of process ``pid`` and every live descendant, with the children
    each has reaped, read from ``/proc`` (Linux): a server's own work, whichever of its processes
    (API, writer, parser) did it, and less swayed by other load on the machine than wall time.
    Resolution: one clock tick (usually 10 ms), so sum it over several requests."""
    parent: dict[int, int] = {}
    ticks: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # ended meanwhile
        parent[int(entry)] = int(fields[1])  # the fields after the name start at state (3rd)
        ticks[int(entry)] = sum(int(x) for x in fields[11:15])  # utime, stime, cutime, cstime
    tree, grew = {pid}, True
    while grew:
        more = {p for p, pp in parent.items() if pp in tree} - tree
        grew = bool(more)
        tree |= more
    return sum(ticks.get(p, 0) for p in tree) / os.sysconf("SC_CLK_TCK")


def _request(conn: http.client.HTTPConnection, method: str, path: str, body: bytes | None = None,
             headers: dict[str, str] | None = None) -> tuple[int, bytes]:
    conn.request(method, path, body=body, headers=headers or {})
    r = conn.getresponse()
    return r.status, r.read()


def _demos(n: int) -> list[bytes]:
    truths = sorted(glob.glob(str(ROOT / "ingest" / "bundled" / "*.truth.json")))
    truths += sorted(glob.glob(str(ROOT.parent / "shared" / "examples" / "*.truth.json")))
    docs = [json.loads(Path(p).read_text()) for p in truths]
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        d = json.loads(json.dumps(docs[i % len(docs)]))
        d["demo_id"] = f"bench-{i:05d}"
        scale = float(rng.uniform(0.9, 1.1))  # same order of actions, other durations
        for s in d["segments"]:
            s["start"], s["end"] = round(s["start"] * scale, 4), round(s["end"] * scale, 4)
        out.append(json.dumps(d).encode())
    return out


def _load(port: int, seconds: float, clients: int, path: str) -> dict[str, float]:
    lat: list[list[float]] = [[] for _ in range(clients)]
    errors = [0] * clients
    stop = time.perf_counter() + seconds

    def worker(k: int) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        while time.perf_counter() < stop:
            t = time.perf_counter()
            status, _ = _request(conn, "GET", path)
            lat[k].append(time.perf_counter() - t)
            errors[k] += status != 200
        conn.close()

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(clients)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    return _summary(np.array([x for xs in lat for x in xs]), wall, sum(errors))


def _summary(lat: np.ndarray, wall: float, errors: int) -> dict[str, float]:
    return {"rps": len(lat) / wall, "p50_ms": float(np.percentile(lat, 50) * 1000),
            "p99_ms": float(np.percentile(lat, 99) * 1000), "n": len(lat), "errors": errors}


def _client_process(args: tuple[int, str, float, float]) -> tuple[list[float], int]:
    """One load process: keep-alive GETs of ``path`` from ``start`` until ``stop`` (wall clock)."""
    port, path, start, stop = args
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    out, errors = [], 0
    while time.time() < start:
        time.sleep(0.001)
    while time.time() < stop:
        t = time.perf_counter()
        status, _ = _request(conn, "GET", path)
        out.append(time.perf_counter() - t)
        errors += status != 200
    conn.close()
    return out, errors


def _load_processes(port: int, seconds: float, clients: int, path: str) -> dict[str, float]:
    """As :func:`_load`, with one client process per connection (no client-side GIL between them)."""
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(clients) as pool:
        start = time.time() + 0.5  # every process started and connected before the clock runs
        parts = pool.map(_client_process, [(port, path, start, start + seconds)] * clients)
    lat = np.array([x for xs, _ in parts for x in xs])
    return _summary(lat, seconds, sum(e for _, e in parts))


_UNIT = {"us": 1e-3, "ms": 1.0, "s": 1000.0}


def _load_wrk(port: int, seconds: float, clients: int, path: str) -> dict[str, float]:
    """As :func:`_load`, with ``wrk`` (C, 2 threads, ``clients`` keep-alive connections)."""
    import re
    import shutil

    cmd = [shutil.which("wrk") or "wrk", "-t2", f"-c{clients}", f"-d{seconds:g}s", "--latency",
           f"http://127.0.0.1:{port}{path}"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout

    def ms(label: str) -> float:
        m = re.search(rf"^\s*{label}%\s+([\d.]+)(us|ms|s)\s*$", out, re.M)
        assert m, out
        return float(m.group(1)) * _UNIT[m.group(2)]

    n = int(re.search(r"(\d+) requests in", out).group(1))  # type: ignore[union-attr]
    bad = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    errs = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", out)
    errors = (int(bad.group(1)) if bad else 0) + (sum(int(g) for g in errs.groups()) if errs else 0)
    return {"rps": float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),  # type: ignore[union-attr]
            "p50_ms": ms("50"), "p99_ms": ms("99"), "n": n, "errors": errors}


#: The load generators, by name: ``threads`` (this process, one GIL for every client: it inflates the
#: tail on a 2-core machine), ``processes`` (one process per connection), ``wrk`` (C; when installed).
CLIENTS = {"threads": _load, "processes": _load_processes, "wrk": _load_wrk}


def clients_available() -> list[str]:
    """The load generators this machine has: threads and processes always, wrk when on PATH."""
    import shutil

    return ["threads", "processes"] + (["wrk"] if shutil.which("wrk") else [])


def _row(name: str, r: dict[str, float], floor: dict[str, float] | None = None) -> str:
    ratio = f"{r['rps'] / floor['rps']:6.2f}" if floor else "  1.00"
    return f"{name:<44} {r['rps']:9.0f} {r['p50_ms']:8.2f} {r['p99_ms']:8.2f} {ratio}  (n={r['n']}, errors={r['errors']})"


SPARQL = {
    "primitives by motion": "PREFIX tkb: <https://taskkb.org/ont/taskkb#> SELECT ?name ?n WHERE { ?p a tkb:ActionPrimitive ; tkb:name ?name ; tkb:motion tkb:hold ; tkb:occurrenceCount ?n }",
    "screw occurrences (LIMIT 1000)": "PREFIX tkb: <https://taskkb.org/ont/taskkb#> SELECT ?o ?s ?e WHERE { ?o tkb:motion tkb:screw ; tkb:startTime ?s ; tkb:endTime ?e } LIMIT 1000",
    "count per motion": "PREFIX tkb: <https://taskkb.org/ont/taskkb#> SELECT ?m (COUNT(?o) AS ?n) WHERE { ?o a tkb:ActionOccurrence ; tkb:motion ?m } GROUP BY ?m",
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--demos", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=20, help="runs of each SPARQL query per engine")
    args = ap.parse_args()
    data = tempfile.mkdtemp(prefix="taskkb-bench-")
    port = _free_port()
    env = {**os.environ, "TASKKB_TOKEN": TOKEN}
    server = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data", data,
                               "--workers", "1", "--sparql-timeout", "3"], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while True:
            try:
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
                if _request(conn, "GET", "/health")[0] == 200:
                    break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.2)
        auth = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}
        t0 = time.perf_counter()
        for body in _demos(args.demos):
            status, out = _request(conn, "POST", "/demonstrations", body, auth)
            assert status == 202, out
        while json.loads(_request(conn, "GET", "/health")[1])["queue_depth"]:
            time.sleep(0.5)
        ingest_s = time.perf_counter() - t0
        tasks = json.loads(_request(conn, "GET", "/tasks")[1])
        print(f"ingested {args.demos} demonstrations in {ingest_s:.1f} s ({args.demos / ingest_s:.1f}/s); tasks: "
              f"{[(t['task'], t['demonstrations']) for t in tasks]}")
        print(f"\n{args.clients} concurrent clients, {args.seconds:g} s each; on-disk store\n")
        print(f"{'endpoint':<44} {'req/s':>9} {'p50 ms':>8} {'p99 ms':>8} {'/health'}")
        paths = {"/health": "/health",
                 "/primitives?motion=hold&object=table_top": "/primitives?motion=hold&object=table_top",
                 "/actions/screw_table_leg1/assistive": "/actions/screw_table_leg1/assistive",
                 "/tasks/ikea_lack/next?done=": "/tasks/ikea_lack/next?done="}
        floor = _load(port, args.seconds, args.clients, "/health")
        print(_row("/health", floor))
        results = {}
        for name, path in list(paths.items())[1:]:
            results[name] = _load(port, args.seconds, args.clients, path)
            print(_row(name, results[name], floor))

        # planner latency while slow researcher queries hold the SPARQL workers
        slow = urllib.parse.quote("SELECT * { ?a ?p ?b . ?c ?q ?d . ?e ?r ?f }")
        stop = threading.Event()

        def hog() -> None:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
            while not stop.is_set():
                _request(c, "GET", f"/sparql?query={slow}")

        hogs = [threading.Thread(target=hog) for _ in range(2)]
        for h in hogs:
            h.start()
        time.sleep(0.5)
        busy = _load(port, args.seconds, args.clients, paths["/primitives?motion=hold&object=table_top"])
        stop.set()
        for h in hogs:
            h.join()
        print(_row("/primitives ... while slow SPARQL runs", busy, floor))

        # SPARQL: our endpoint vs the same queries in process
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        sparql_http = {}
        for name, q in SPARQL.items():
            path = "/sparql?query=" + urllib.parse.quote(q)
            _request(conn, "GET", path)
            ts = []
            for _ in range(args.repeat):
                t = time.perf_counter()
                status, _ = _request(conn, "GET", path, headers={"Accept": "application/sparql-results+json"})
                ts.append(time.perf_counter() - t)
                assert status == 200
            sparql_http[name] = statistics.median(ts)
        conn.close()
    finally:
        server.terminate()
        server.wait(30)

    import pyoxigraph as ox
    from rdflib import Dataset

    store = ox.Store(os.path.join(data, "store"))
    nq = store.dump(format=ox.RdfFormat.N_QUADS)
    ds = Dataset(default_union=True)
    ds.parse(data=nq, format="nquads")
    print(f"\nSPARQL, median of {args.repeat} runs (ms); the same {len(nq) // 1024} KiB dataset "
          f"({sum(1 for _ in store)} quads), union default graph\n")
    print(f"{'query':<34} {'/sparql':>9} {'in-process':>11} {'rdflib mem':>11} {'/sparql vs in-process':>22}")
    for name, q in SPARQL.items():
        ts = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            res = store.query(q, use_default_graph_as_union=True)
            res.serialize(format=ox.QueryResultsFormat.JSON)
            ts.append(time.perf_counter() - t)
        inproc = statistics.median(ts)
        ts = []
        for _ in range(max(3, args.repeat // 5)):
            t = time.perf_counter()
            ds.query(q).serialize(format="json")
            ts.append(time.perf_counter() - t)
        rd = statistics.median(ts)
        print(f"{name:<34} {sparql_http[name] * 1000:9.2f} {inproc * 1000:11.2f} {rd * 1000:11.2f} "
              f"{sparql_http[name] / inproc:21.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
