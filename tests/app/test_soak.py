"""A soak: a real ``taskkb serve`` process takes a stream of uploads while readers ask planner lookups.
Its memory stays bounded (it ends near what a restart on the same data needs), nothing answers 5xx,
and no lookup stalls. Figures over longer runs, before and after: ``bench/bench_soak.py``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from live_server import TOKEN, free_port
from oxiserver import stop_process
from testdata import EXAMPLES, ROOT

UPLOADERS, PER_UPLOADER, READERS = 2, 100, 4
LOOKUPS = ["/primitives?motion=hold&object=table_top", "/tasks", "/demonstrations?limit=20"]
# Growth per upload over the soak's second half (a line fitted to RSS samples): what the caches hold
# for each demonstration (its segments and facts, also there after a restart), not RocksDB's
# memtables or memory malloc kept. Measured by this test: 0.39 MB per upload before they were
# bounded (commit ccb2b7f), 0.06 after.
MAX_MB_PER_UPLOAD = 0.25
# The soak's end vs a restart on the same data after one upload: +50 MB before, +9 MB after.
MAX_ABOVE_RESTART_MB = 30.0
# A stall guard, not a speed claim: p99 was 0.3 s here with the machine's 2 cores shared (idle
# lookups take ~10 ms); validation in the web process once stalled lookups for 4 s. Speed: bench/.
MAX_P99_S = 2.0


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


def _serve(data: Path, port: int) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data", str(data),
                             "--token", TOKEN], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "TASKKB_LOG_REQUESTS": "false"})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"the server exited: {proc.stderr.read().decode() if proc.stderr else ''}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/health", timeout=2).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise AssertionError("the server did not come up")


def _docs() -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(EXAMPLES.glob("*.truth.json"))]


def _upload(client: httpx.Client, doc: dict, demo_id: str, scale: float) -> int:
    d = json.loads(json.dumps(doc))
    d["demo_id"] = demo_id
    for s in d["segments"]:
        s["start"], s["end"] = round(s["start"] * scale, 4), round(s["end"] * scale, 4)
    r = client.post("/demonstrations?wait=true", content=json.dumps(d).encode(),
                    headers={"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"})
    return r.status_code


@pytest.mark.slow
def test_memory_stays_bounded_and_nothing_fails_under_a_soak(tmp_path: Path) -> None:
    data, port = tmp_path / "data", free_port()
    url = f"http://127.0.0.1:{port}"
    docs = _docs()
    proc = _serve(data, port)
    statuses: list[int] = []
    read_statuses: list[int] = []
    latencies: list[float] = []
    samples: list[tuple[int, float]] = []  # (uploads so far, RSS MB)
    stop = threading.Event()

    def uploader(k: int) -> None:
        rng = np.random.default_rng(k)
        with httpx.Client(base_url=url, timeout=120) as c:
            for i in range(PER_UPLOADER):
                statuses.append(_upload(c, docs[i % len(docs)], f"soak-{k}-{i:04d}", float(rng.uniform(0.9, 1.1))))

    def reader(k: int) -> None:
        with httpx.Client(base_url=url, timeout=120) as c:
            i = k
            while not stop.is_set():
                t = time.perf_counter()
                r = c.get(LOOKUPS[i % len(LOOKUPS)])
                latencies.append(time.perf_counter() - t)
                read_statuses.append(r.status_code)
                i += 1

    try:
        ups = [threading.Thread(target=uploader, args=(k,)) for k in range(UPLOADERS)]
        reads = [threading.Thread(target=reader, args=(k,)) for k in range(READERS)]
        for t in ups + reads:
            t.start()
        while any(t.is_alive() for t in ups):
            samples.append((len(statuses), _rss_mb(proc.pid)))
            time.sleep(1.0)
        stop.set()
        for t in ups + reads:
            t.join(120)
        end = _rss_mb(proc.pid)
    finally:
        stop.set()
        stop_process(proc, 60)

    assert statuses == [201] * (UPLOADERS * PER_UPLOADER), sorted(set(statuses))
    assert [s for s in read_statuses if s >= 500] == [] and len(read_statuses) > 100
    assert set(read_statuses) == {200}, sorted(set(read_statuses))
    assert np.percentile(latencies, 99) < MAX_P99_S, np.percentile(latencies, 99)
    n, rss = np.array(samples, dtype=float).T
    half = n >= n[-1] / 2
    slope = float(np.polyfit(n[half], rss[half], 1)[0])  # MB per upload
    assert slope < MAX_MB_PER_UPLOAD, (slope, samples)

    proc = _serve(data, port)  # the same data after a restart, its caches filled by one upload
    try:
        with httpx.Client(base_url=url, timeout=120) as c:
            assert _upload(c, docs[0], "soak-after-restart", 1.0) == 201
            for i in range(200):
                assert c.get(LOOKUPS[i % len(LOOKUPS)]).status_code == 200
        again = _rss_mb(proc.pid)
    finally:
        stop_process(proc, 60)
    assert end - again < MAX_ABOVE_RESTART_MB, (end, again, samples)
