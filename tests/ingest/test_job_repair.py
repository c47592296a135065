"""The payload spool and the start-up repair of the job database, on the queue alone (the live cases
are in tests/app/test_job_database_repair.py)."""

from __future__ import annotations

import copy
import json
import sqlite3
import time
from pathlib import Path

import pytest

from ingest.formats import FormatError
from ingest.job_repair import open_checked
from ingest.jobs import JobQueue


def _bytes(doc: dict, demo_id: str) -> bytes:
    d = copy.deepcopy(doc)
    d["demo_id"] = demo_id
    return json.dumps(d).encode()


def test_every_queued_upload_is_spooled_until_it_finishes(tmp_path: Path, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    a = q.submit(_bytes(segments_doc, "a"))
    b = q.submit(_bytes(segments_doc, "b"))
    assert sorted(q.spool.jobs()) == sorted([a.job, b.job])
    meta, payload = q.spool.read(a.job)
    assert payload == _bytes(segments_doc, "a") and meta["content_hash"] == a.content_hash
    claimed = q.claim_many(2)
    q.finish([(claimed[0][0].job, None), (claimed[1][0].job, "bad")])
    assert q.spool.jobs() == []  # done and failed: nothing left to re-queue


def test_a_refused_upload_leaves_no_spool_file(tmp_path: Path, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    q.submit(_bytes(segments_doc, "a"))
    other = copy.deepcopy(segments_doc)
    other["demo_id"] = ".."  # refused at submit (the header): nothing queued, nothing spooled
    with pytest.raises(FormatError):
        q.submit(json.dumps(other).encode())
    assert len(q.spool.jobs()) == 1 and q.depth() == 1


def test_a_spool_the_disk_refuses_refuses_the_upload(tmp_path: Path, segments_doc, monkeypatch):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))

    def full(*_a: object, **_k: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("ingest.job_spool.write_atomic", full)
    with pytest.raises(OSError):
        q.submit(_bytes(segments_doc, "a"))
    assert q.depth() == 0 and q.spool.jobs() == []  # rolled back: nothing accepted, nothing half-kept


def test_queued_jobs_from_before_the_spool_are_spooled_at_start(tmp_path: Path, segments_doc):
    db = str(tmp_path / "jobs.sqlite")
    q = JobQueue(db)
    job = q.submit(_bytes(segments_doc, "a"))
    q.spool.discard([job.job])  # as a job table made before the spool existed
    q.close()
    q = open_checked(db)
    assert q.startup_findings == [] and q.spool.jobs() == [job.job]


def test_a_queued_job_whose_upload_is_nowhere_fails_with_a_reason(tmp_path: Path, segments_doc):
    db = str(tmp_path / "jobs.sqlite")
    q = JobQueue(db)
    job = q.submit(_bytes(segments_doc, "a"))
    q.spool.discard([job.job])
    con = sqlite3.connect(db)
    con.execute("DELETE FROM payloads")
    con.commit()
    con.close()
    q.close()
    q = open_checked(db)
    assert any("lost their upload" in f or "had lost their upload" in f for f in q.startup_findings), q.startup_findings
    got = q.get(job.job)
    assert got is not None and got.state == "failed" and "upload it again" in (got.error or "")
    assert q.claim() is None  # the writer is not handed a job without its upload


def test_a_lost_payload_row_comes_back_from_the_spool(tmp_path: Path, segments_doc):
    db = str(tmp_path / "jobs.sqlite")
    q = JobQueue(db)
    job = q.submit(_bytes(segments_doc, "a"))
    q.close()
    con = sqlite3.connect(db)
    con.execute("DELETE FROM payloads")
    con.commit()
    con.close()
    q = open_checked(db)
    assert any("restored the upload of 1 queued job" in f for f in q.startup_findings), q.startup_findings
    claimed = q.claim()
    assert claimed is not None and claimed[0].job == job.job and claimed[1] == _bytes(segments_doc, "a")


def test_a_truncated_database_keeps_the_rows_that_still_read(tmp_path: Path, segments_doc):
    db = tmp_path / "jobs.sqlite"
    q = JobQueue(str(db))
    jobs = [q.submit(_bytes(segments_doc, f"d{i}")) for i in range(40)]
    q.close()
    with open(db, "r+b") as f:
        f.truncate(db.stat().st_size * 2 // 3)
    q = open_checked(str(db))
    assert "moved aside" in q.startup_findings[0], q.startup_findings
    assert {j.job for j in q.list(limit=1000)} == {j.job for j in jobs}  # salvaged or re-queued: all there
    assert q.depth() == 40


def test_a_worker_process_checkpoints_the_job_database_on_sigterm(tmp_path: Path, segments_doc):
    import signal
    import subprocess
    import sys

    from testdata import ROOT

    data = tmp_path / "data"
    q = JobQueue(str(data / "jobs.sqlite"))
    jobs = [q.submit(_bytes(segments_doc, f"w{i}")) for i in range(3)]
    proc = subprocess.Popen([sys.executable, "-m", "ingest.worker", "--data", str(data), "--processes", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready", proc.stderr.read()
        deadline = time.monotonic() + 120
        while q.counts()["done"] < len(jobs):
            assert time.monotonic() < deadline, q.counts()
            time.sleep(0.1)
        q.close()  # the test's own connection: the worker's is the last one
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 0, proc.stderr.read() if proc.stderr else ""
    finally:
        if proc.poll() is None:
            proc.kill()
    wal = data / "jobs.sqlite-wal"
    assert not wal.exists() or wal.stat().st_size == 0, "the worker left its write-ahead log unchecked"
    con = sqlite3.connect(f"file:{data / 'jobs.sqlite'}?immutable=1", uri=True)
    try:
        assert con.execute("SELECT COUNT(*) FROM jobs WHERE state='done'").fetchone()[0] == 3
    finally:
        con.close()


def test_a_short_spool_file_is_set_aside_and_reported(tmp_path: Path, segments_doc):
    db = str(tmp_path / "jobs.sqlite")
    q = JobQueue(db)
    job = q.submit(_bytes(segments_doc, "a"))
    q.close()
    spooled = Path(q.spool.root) / f"{job.job}.upload"
    spooled.write_bytes(spooled.read_bytes()[:10])  # what a power cut before write-back can leave
    for ext in ("", "-wal", "-shm"):
        Path(db + ext).unlink(missing_ok=True)
    q = open_checked(db)
    assert any("does not read back" in f and ".damaged" in f for f in q.startup_findings), q.startup_findings
    assert (Path(q.spool.root) / f"{job.job}.damaged").exists() and q.depth() == 0
