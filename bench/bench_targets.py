"""The speed targets of issue 15, each as a ratio against its baseline, measured side by side in
one run (``make bench``; 2-3 minutes on the shared 2-core machine, 75 s of it the graph ratio, whose
word-for-word baseline alone takes 20 s of CPU):

1. upload with wait: median ``POST /demonstrations?wait=true`` of one segments/1 LACK demonstration
   into a task holding ``--demos`` (300) against into an empty task, on a ``taskkb serve`` with an
   on-disk store (target <= 2x), ``--upload-runs`` (9) each after two not counted, each upload
   deleted again after it (so the task stays at its size); and the same as the server's CPU time
   (all its processes, from ``/proc``; the mean, as a clock tick is 10 ms), which other load on a
   shared machine sways less than the wall time;
2. ``taskkb segment`` on a 193 s, 20-leg, 4-hand recording (``bench_input.recording``): real-time
   factor, JSON decoded, validated, segmented and encoded, in process (start-up not counted: the
   issue's measure, target >= 500x; its 182x baseline was 1.06 s, of which 0.83 s JSON decoding,
   which cannot have held the 0.71 s start-up its ``--help`` row measured) and end to end as a
   command (start-up included, stricter than the target), by the wall clock and by the command's CPU
   time (what the other processes of a shared machine do not change), its bytecode cached as when
   installed;
3. ``taskkb graph`` over ``--graph-m`` (1000) segments/1 files x 100 nodes (random series-parallel orders), start-up removed
   (the command's own work: read, validate, learn the whole model, encode JSON), against the
   paper's Algorithm 1 in plain Python on the same files: read with ``json``, generationPRM as the
   paper describes it (``paper_literal``), then Algorithm 1 (target >= 30x); and against the same
   with a position map per sequence (``paper_baseline``), a faster baseline than the paper's text;
4. ``taskkb --help`` and ``taskkb segment --help`` against ``python -c "import numpy"`` (medians of
   7 runs; target <= 3x);
5. tracks/1 ingest end to end (durable job -> worker -> on-disk store), ``--tracks`` (60)
   demonstrations: the steady state in demonstrations per second (target >= 15/s), with the accept
   rate, the pool's one-off start-up and the overall rate beside it;
6. planner lookups (``/primitives``) under 8 clients against ``/health`` on the server of 1
   (target >= 0.5x, p99 <= 10 ms), once per load generator this machine has (``bench_api.CLIENTS``):
   8 threads of this process (their one GIL inflates the tail), 8 client processes, and ``wrk``
   when it is installed (``apt-get install wrk``); each line names its generator.

    .venv/bin/python bench/bench_targets.py [--demos 300] [--graph-m 1000] [--tracks 60] [--processes 1] [--seconds 2]
        [--only start-up,segment,graph,tracks,server] [--upload-runs 9]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402
from bench_api import CLIENTS, TOKEN, _demos, _free_port, _request, clients_available, tree_cpu  # noqa: E402

TASKKB = [sys.executable, "-m", "app.cli"]


def _median_run(cmd: list[str], runs: int = 7, **kw: object) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT, **kw)  # type: ignore[call-overload]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def startup() -> list[str]:
    base = _median_run([sys.executable, "-c", "import numpy"])
    helps = {name: _median_run([*TASKKB, *argv]) for name, argv in
             (("taskkb --help", ["--help"]), ("taskkb segment --help", ["segment", "--help"]))}
    out = [f"python -c 'import numpy': {base * 1000:.0f} ms"]
    out += [f"{name}: {t * 1000:.0f} ms = {t / base:.2f}x (target <= 3x)" for name, t in helps.items()]
    return out


def segment_rtf(tmp: str) -> list[str]:
    from bench_input import best, recording

    from ingest.parser.segmentation import segment_json
    from ingest.track_arrays import read_tracks

    path = os.path.join(tmp, "rec.tracks.json")
    with open(path, "w") as f:
        json.dump(recording(193.0), f, separators=(",", ":"))
    tracks = read_tracks(path)  # what the command runs: msgspec in (None would be a recording the model must read)
    assert tracks is not None
    duration = float(tracks.arrays.time[-1] - tracks.arrays.time[0])
    t_in = best(lambda: read_tracks(path), repeat=2)
    t_all = best(lambda: segment_json(read_tracks(path)), repeat=2)
    cpu_all = best(lambda: segment_json(read_tracks(path)), repeat=2, clock=time.process_time)
    t_cmd, cpu_cmd = _command_run([*TASKKB, "segment", path], tmp)
    return [f"recording {duration:.0f} s, {os.path.getsize(path) / 1e6:.1f} MB JSON, {len(tracks.objects)} objects: "
            f"decode+validate {t_in:.3f} s, whole {t_all:.3f} s ({cpu_all:.3f} s of CPU)",
            f"taskkb segment real-time factor, JSON in and out, in process: {duration / t_all:.0f}x wall, "
            f"{duration / cpu_all:.0f}x by its CPU time (target >= 500x)",
            f"as a command (start-up included too; {t_cmd:.3f} s wall, {cpu_cmd:.3f} s CPU, medians of 3): "
            f"{duration / t_cmd:.0f}x wall, {duration / cpu_cmd:.0f}x by its CPU time (no target: the issue's baseline "
            "left start-up out)"]


def _command_run(cmd: list[str], tmp: str, runs: int = 3) -> tuple[float, float]:
    """Median wall and CPU seconds (user + system, of the child) of ``cmd``, run as an installed
    command runs: with its modules' bytecode cached (pip compiles a package's modules when it
    installs it; here one run first writes the cache under ``tmp``, even where
    ``PYTHONDONTWRITEBYTECODE`` is set, and the tree is not touched)."""
    import resource

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = os.path.join(tmp, "pycache")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT, env=env)
    walls, cpus = [], []
    for _ in range(runs):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT, env=env)
        walls.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def _graph_files(tmp: str, m: int, n: int = 100) -> tuple[list[str], list[list[str]]]:
    """m segments/1 files of one main agent doing n actions (``move part<k>``) in random
    series-parallel orders, and their node sequences."""
    from bench_taskgraph import random_sp_tree

    from ingest.taskgraph.htn import random_execution

    rng = np.random.default_rng(0)
    tree = random_sp_tree(n, rng)
    paths, seqs = [], []
    for i in range(m):
        order = random_execution(tree, rng)
        segs = [{"agent": "m", "hand": "m.right", "motion": "move", "object": f"part{v[1:]}",
                 "start": float(k), "end": k + 0.5} for k, v in enumerate(order)]
        doc = {"format": "segments/1", "demo_id": f"g{i:04d}", "task": "bench", "agents": {"m": {"role": "main"}},
               "segments": segs}
        p = os.path.join(tmp, f"g{i:04d}.json")
        with open(p, "w") as f:
            json.dump(doc, f)
        paths.append(p)
        seqs.append([f"move_part{v[1:]}" for v in order])
    return paths, seqs


def _paper_sequences(paths: list[str]) -> list[list[str]]:
    """The baseline's reading, plain Python: each file by the standard library's ``json``, its
    segments by start, idle left out, each action unit ``motion_object`` (the paper's
    ``[motion, object]``): the sequences Xi of section III.B."""
    seqs = []
    for path in paths:
        with open(path) as f:
            doc = json.load(f)
        segs = sorted(doc["segments"], key=lambda s: s["start"])
        seqs.append([f"{s['motion']}_{s['object']}" for s in segs if s["motion"] != "idle"])
    return seqs


def graph_ratio(tmp: str, m: int) -> list[str]:
    """``taskkb graph`` on m files (its own work: read, validate, learn the whole model, encode
    JSON; start-up removed) against the paper's Algorithm 1 in plain Python on the same files
    (read as :func:`_paper_sequences` does, then ``paper_literal``: generationPRM looking every
    action up in every sequence, as the paper describes it, then Algorithm 1), and against the
    same with one position map per sequence built first (``paper_baseline``)."""
    import argparse as ap

    from app.commands import graph as cmd
    from ingest.taskgraph.paper_algorithm import paper_baseline, paper_literal

    paths, seqs = _graph_files(tmp, m)
    parser = ap.ArgumentParser()
    cmd.add_arguments(parser)  # the command's own defaults
    args = parser.parse_args([*paths, "-o", os.path.join(tmp, "model.json")])
    cmd.run(parser.parse_args([*paths[:5], "-o", os.path.join(tmp, "warm.json")]))  # imports, caches
    t0, c0 = time.perf_counter(), time.process_time()
    cmd.run(args)
    ours, ours_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    read = _paper_sequences(paths)
    assert read == seqs
    literal = paper_literal(read)
    paper, paper_cpu = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    mapped = paper_baseline(_paper_sequences(paths))
    maps, maps_cpu = time.perf_counter() - t0, time.process_time() - c0
    assert {(a, b) for a, bs in literal.items() for b in bs} == set(mapped.edges)
    return [f"{m} files x 100 nodes: taskkb graph (start-up removed) {ours:.2f} s ({ours_cpu:.2f} s CPU)",
            f"Algorithm 1 in plain Python, files read with json, generationPRM as written: {paper:.2f} s "
            f"({paper_cpu:.2f} s CPU): {paper / ours:.1f}x wall, {paper_cpu / ours_cpu:.1f}x CPU (target >= 30x)",
            f"the same with a position map per sequence first: {maps:.2f} s ({maps_cpu:.2f} s CPU): "
            f"{maps / ours:.1f}x wall, {maps_cpu / ours_cpu:.1f}x CPU"]


def tracks_ingest(n: int, processes: int) -> list[str]:
    """tracks/1 ingest end to end (``bench_ingest.run``: durable jobs, then a fresh worker pool with
    ``processes`` parser processes writing to an on-disk store), ``n`` simulated 2-leg
    demonstrations of one task. The target is the steady state (jobs finished after the first write
    batch, per second from that batch to the last); the accept rate, the pool's start-up (spawn,
    imports, first parse and write) and the overall figure (everything from the first submit) are
    printed beside it."""
    from bench_ingest import run

    from ingest.parser.simulate import simulate

    payloads = []
    for k in range(n):
        doc, _ = simulate(500 + k, legs=2, noise_mm=3.0, demo_id=f"bench-tracks-{k:02d}")
        payloads.append(json.dumps(doc).encode())
    r = run(payloads, processes=processes, batch=8)
    k, steady = r.steady()
    return [f"tracks/1 ingest end to end, on-disk store, {processes} parser process(es), {n} demonstrations: "
            f"accepted {n / r.accept:.1f}/s; pool start-up {r.startup():.2f} s (once)",
            f"steady state: {k} in {steady:.2f} s = {k / steady if steady else float('nan'):.1f} demos/s (target >= 15/s); "
            f"overall from the first submit {n} in {r.total:.2f} s = {n / r.total:.1f} demos/s",
            f"CPU per demonstration: writer {1000 * r.writer_cpu / n:.0f} ms, parser processes {1000 * r.parser_cpu / n:.0f} ms "
            f"(start-up included): {r.cpu_bound(processes):.1f} demos/s on 2 idle cores"]


def _retried(port: int, conn: http.client.HTTPConnection, method: str, path: str, body: bytes | None,
             headers: dict[str, str]) -> tuple[int, http.client.HTTPConnection]:
    """One request, sent again on a new connection when the server had closed the old one (a
    loaded machine can hold the client past the server's keep-alive; an upload sent twice is
    the same job or the same content). The status and the connection to go on with."""
    while True:
        try:
            return _request(conn, method, path, body, headers)[0], conn
        except (ConnectionError, http.client.HTTPException):
            conn.close()
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)


def _drained(port: int) -> http.client.HTTPConnection:
    """Wait until the server's queue is empty; a new connection when one was dropped meanwhile
    (a loaded machine can keep a poll past the server's keep-alive). Returns an open connection."""
    while True:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
            while json.loads(_request(conn, "GET", "/health")[1])["queue_depth"]:
                time.sleep(0.5)
            return conn
        except (ConnectionError, http.client.HTTPException):
            time.sleep(0.5)


def server(tmp: str, demos: int, seconds: float, runs: int = 9) -> list[str]:
    port = _free_port()
    env = {**os.environ, "TASKKB_TOKEN": TOKEN}
    proc = subprocess.Popen([*TASKKB, "serve", "--port", str(port), "--data", os.path.join(tmp, "srv"), "--workers", "1"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    auth = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}
    try:
        deadline = time.time() + 120
        while True:
            try:
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
                if _request(conn, "GET", "/health")[0] == 200:
                    break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.2)
        bodies = _demos(demos + 2 * runs + 4)
        spare = iter(bodies[demos:])  # uploads timed (or warming up), each deleted after

        def waited(body: bytes) -> tuple[float, float]:
            """Wall time and the server's CPU time (all its processes) of one upload with wait,
            then delete it again (not counted): the task is as it was."""
            nonlocal conn
            c0, t0 = tree_cpu(proc.pid), time.perf_counter()
            status, conn = _retried(port, conn, "POST", "/demonstrations?wait=true", body, auth)
            wall, cpu = time.perf_counter() - t0, tree_cpu(proc.pid) - c0
            assert status in (200, 201), status
            did = json.loads(body)["demo_id"]
            assert _retried(port, conn, "DELETE", f"/demonstrations/{did}", None, auth)[0] in (200, 204, 404)  # 404: sent twice
            return wall, cpu

        for _ in range(2):  # warm-up into the empty task (first imports, parser process, caches)
            waited(next(spare))
        empty = [waited(next(spare)) for _ in range(runs)]  # into an empty task each time
        for body in bodies[:demos]:
            status, conn = _retried(port, conn, "POST", "/demonstrations", body, auth)
            assert status == 202
        conn = _drained(port)
        for _ in range(2):  # the first single write after the bulk load, not counted
            waited(next(spare))
        full = [waited(next(spare)) for _ in range(runs)]  # at ``demos`` each time
        loads = {}
        for client in clients_available():
            load = CLIENTS[client]
            loads[client] = (load(port, seconds, 8, "/health"),
                             load(port, seconds, 8, "/primitives?motion=hold&object=table_top"))
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    e, f = statistics.median(w for w, _ in empty), statistics.median(w for w, _ in full)
    ce, cf = statistics.fmean(c for _, c in empty), statistics.fmean(c for _, c in full)
    return [f"upload with wait: median {e * 1000:.0f} ms into an empty task, {f * 1000:.0f} ms at {demos}: "
            f"{f / e:.2f}x (target <= 2x)",
            f"upload with wait, the server's CPU time (all its processes), mean of {runs}: {ce * 1000:.0f} ms into "
            f"an empty task, {cf * 1000:.0f} ms at {demos}: {cf / ce:.2f}x"] + [
            f"lookups under 8 clients ({client}): {lookup['rps']:.0f} req/s (p50 {lookup['p50_ms']:.1f} ms, p99 "
            f"{lookup['p99_ms']:.1f} ms) against /health {health['rps']:.0f} req/s: {lookup['rps'] / health['rps']:.2f}x "
            "(target >= 0.5x, p99 <= 10 ms)" for client, (health, lookup) in loads.items()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--demos", type=int, default=300)
    ap.add_argument("--graph-m", type=int, default=1000)
    ap.add_argument("--tracks", type=int, default=60)
    ap.add_argument("--processes", type=int, default=1, help="parser processes of the tracks/1 ingest pool")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--only", default="", help="comma-separated parts to run (start-up, segment, graph, tracks, server)")
    ap.add_argument("--upload-runs", type=int, default=9, help="timed uploads on each side of the upload ratio")
    args = ap.parse_args()
    only = {p.strip() for p in args.only.split(",") if p.strip()}
    with tempfile.TemporaryDirectory(prefix="taskkb-bench-") as tmp:
        for title, lines in (("start-up", lambda: startup()), ("segment", lambda: segment_rtf(tmp)),
                             ("graph", lambda: graph_ratio(tmp, args.graph_m)),
                             ("tracks/1 ingest", lambda: tracks_ingest(args.tracks, args.processes)),
                             ("server", lambda: server(tmp, args.demos, args.seconds, args.upload_runs))):
            if only and title.split("/")[0] not in only:
                continue
            t0 = time.perf_counter()
            out = lines()
            print(f"== {title} ({time.perf_counter() - t0:.0f} s)")
            for line in out:
                print("  " + line, flush=True)


if __name__ == "__main__":
    main()
