"""Nothing accepted is lost: SIGKILL a real worker process mid-ingest, restart it, every job completes once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from testdata import ROOT

from ingest.formats import Segments
from ingest.jobs import JobQueue
from ingest.parser.simulate import simulate
from ingest.semantic.occurrences import extract_occurrences
from queries import loader

N_JOBS = 8


def _start(data: Path) -> subprocess.Popen:
    # batches of 2: a fast parser would otherwise write all jobs as one batch before the kill
    proc = subprocess.Popen([sys.executable, "-m", "ingest.worker", "--data", str(data), "--processes", "1",
                             "--batch", "2"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready", proc.stderr.read()
    return proc


def _until(cond, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.slow
def test_sigkill_mid_ingest_then_restart(tmp_path: Path):
    data = tmp_path / "data"
    q = JobQueue(str(data / "jobs.sqlite"))
    jobs = []
    for seed in range(N_JOBS):
        tracks, _ = simulate(seed, legs=2, demo_id=f"sim-{seed}")
        jobs.append(q.submit(json.dumps(tracks).encode(), filename=f"sim-{seed}.json"))
    assert q.depth() == N_JOBS

    proc = _start(data)
    try:
        assert _until(lambda: q.counts()["done"] >= 2, 300), q.counts()
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    at_kill = q.counts()
    assert at_kill["done"] < N_JOBS, "the worker finished before the kill: nothing was tested"
    assert at_kill["failed"] == 0

    proc = _start(data)
    try:
        assert _until(lambda: q.depth() == 0, 600), q.counts()
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 0, proc.stderr.read() if proc.stderr else ""

    final = [q.get(j.job) for j in jobs]
    assert [j.state for j in final] == ["done"] * N_JOBS, [(j.state, j.error) for j in final]
    assert [j.completions for j in final] == [1] * N_JOBS  # completed exactly once
    assert any(j.attempts == 2 for j in final) or at_kill["running"] == 0

    from ontology.store import open_store

    store = open_store(str(data / "store"))
    try:
        rows = loader.run(store, "demonstrations").rows
        ids = [str(r["demo_id"]) for r in rows]
        assert sorted(ids) == sorted(f"sim-{s}" for s in range(N_JOBS))  # each demonstration once
        for r in rows:
            (rec,) = loader.run(store, "demonstration", demo_id=r["demo_id"]).rows
            segs = Segments.model_validate_json(str(rec["segments"]))
            assert int(r["occurrences"].toPython()) == len(extract_occurrences(segs))  # no doubled writes
        assert {str(r["hash"]) for r in rows} == {j.content_hash for j in final}
        (task,) = loader.run(store, "tasks").rows
        assert int(task["demos"].toPython()) == N_JOBS
    finally:
        store.close()
    assert os.path.isdir(data / "arrays")
