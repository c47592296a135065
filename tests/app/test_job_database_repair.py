"""A lost or damaged job database loses no accepted upload: real servers accept uploads (their writer
off, so the jobs stay queued), the job database is then deleted, zeroed, truncated, or its
write-ahead log damaged, and a server restarted on the same data directory reports what it found in
``/health`` and re-queues every accepted upload from the payload spool, which it then stores."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest
from live_server import Live, settings, start_server
from testdata import EXAMPLES

N_JOBS = 3


def _doc(demo_id: str) -> bytes:
    doc = json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())
    doc["demo_id"] = demo_id
    return json.dumps(doc).encode()


def _accept(data: Path, ids: list[str], crash_image: Path | None = None) -> list[str]:
    """Upload ``ids`` to a server that does not ingest (202 each) and stop it; ``crash_image``: first
    copy the job database and its log as they are on disk while it runs (what a kill -9 leaves)."""
    data.mkdir(exist_ok=True)
    live = start_server(settings(store=None, data_dir=str(data), serve_ingest=False))
    try:
        jobs = []
        with live.client() as c:
            for demo_id in ids:
                r = c.post("/demonstrations", content=_doc(demo_id),
                           headers={**live.auth, "content-type": "application/json"})
                assert r.status_code == 202, r.text
                jobs.append(r.json()["job"])
        if crash_image is not None:
            crash_image.mkdir()
            for name in ("jobs.sqlite", "jobs.sqlite-wal"):
                shutil.copyfile(data / name, crash_image / name)
    finally:
        live.stop()
    if crash_image is not None:  # back to the state of the moment of the copy
        for name in ("jobs.sqlite", "jobs.sqlite-wal"):
            shutil.copyfile(crash_image / name, data / name)
        (data / "jobs.sqlite-shm").unlink(missing_ok=True)
    return jobs


def _all_stored(live: Live, jobs: list[str], ids: list[str]) -> None:
    deadline = time.monotonic() + 120
    with live.client() as c:
        for job in jobs:
            while (state := c.get(f"/jobs/{job}").json()["state"]) not in ("done", "failed"):
                assert time.monotonic() < deadline, f"job {job} still {state}"
                time.sleep(0.1)
            assert state == "done", c.get(f"/jobs/{job}").json()
        for demo_id in ids:
            assert c.get(f"/demonstrations/{demo_id}").status_code == 200, demo_id


def _health(live: Live) -> dict:
    with live.client() as c:
        r = c.get("/health")
    return {"status_code": r.status_code, **r.json()}


def _restart(data: Path) -> Live:
    return start_server(settings(store=None, data_dir=str(data)))


def test_a_deleted_job_database_is_rebuilt_from_the_spool(tmp_path: Path):
    data = tmp_path / "data"
    ids = [f"deleted-{i}" for i in range(N_JOBS)]
    jobs = _accept(data, ids)
    for name in ("jobs.sqlite", "jobs.sqlite-wal", "jobs.sqlite-shm"):
        (data / name).unlink(missing_ok=True)
    live = _restart(data)
    try:
        health = _health(live)
        assert health["status_code"] == 200, health
        assert any(f"re-queued {N_JOBS} accepted upload(s)" in c for c in health["checks"]), health
        _all_stored(live, jobs, ids)
    finally:
        live.stop()
    assert not list((data / "jobs-payloads").glob("*.upload"))  # stored: their copies are gone


@pytest.mark.parametrize("damage", ["zeroed", "truncated"])
def test_a_damaged_job_database_is_moved_aside_and_its_uploads_requeued(tmp_path: Path, damage: str):
    data = tmp_path / "data"
    ids = [f"{damage}-{i}" for i in range(N_JOBS)]
    jobs = _accept(data, ids)
    db = data / "jobs.sqlite"
    size = db.stat().st_size
    with open(db, "r+b") as f:
        if damage == "zeroed":
            f.write(bytes(size))
        else:
            f.truncate(size // 3)
    damaged = db.read_bytes()
    live = _restart(data)
    try:
        health = _health(live)
        assert health["status_code"] == 200, health
        assert any("the job database could not be read" in c and "moved aside" in c for c in health["checks"]), health
        assert any("accepted upload(s)" in c for c in health["checks"]) or damage == "truncated", health
        _all_stored(live, jobs, ids)
    finally:
        live.stop()
    kept = [p for p in data.iterdir() if p.name.startswith("jobs.sqlite.damaged-") and not p.name.endswith(("-wal", "-shm"))]
    assert len(kept) == 1 and kept[0].read_bytes() == damaged  # kept for forensics, as found


def test_garbage_after_the_write_ahead_log_is_reported_and_loses_no_row(tmp_path: Path):
    data = tmp_path / "data"
    ids = [f"appended-{i}" for i in range(N_JOBS)]
    jobs = _accept(data, ids, crash_image=tmp_path / "image")
    with open(data / "jobs.sqlite-wal", "ab") as f:
        f.write(os.urandom(1000))
    live = _restart(data)
    try:
        health = _health(live)
        assert health["status_code"] == 200, health
        assert any("1000 bytes of garbage after its last frame" in c for c in health["checks"]), health
        assert not any("re-queued" in c for c in health["checks"]), health  # every row was still there
        _all_stored(live, jobs, ids)
    finally:
        live.stop()


def test_a_damaged_write_ahead_log_is_reported_and_its_dropped_jobs_requeued(tmp_path: Path):
    data = tmp_path / "data"
    ids = [f"walhit-{i}" for i in range(N_JOBS)]
    jobs = _accept(data, ids, crash_image=tmp_path / "image")
    wal = data / "jobs.sqlite-wal"
    size = wal.stat().st_size
    with open(wal, "r+b") as f:  # garbage over the middle of the log: the later transactions do not replay
        f.seek(size // 2)
        f.write(os.urandom(64))
    live = _restart(data)
    try:
        health = _health(live)
        assert health["status_code"] == 200, health
        assert any("write-ahead log was damaged at frame" in c for c in health["checks"]), health
        assert any("accepted upload(s) the job database did not hold" in c for c in health["checks"]), health
        _all_stored(live, jobs, ids)
    finally:
        live.stop()
