"""The payload spool and the start-up repair of the job database, on the queue alone (the live cases
are in tests/app/test_job_database_repair.py)."""

from __future__ import annotations

import copy
import json
import os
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


# waits for the go file, then opens the job database through the start-up checks; prints what it found
_OPENER = """
import os, sys, time
from ingest.job_repair import open_checked
db, go = sys.argv[1], sys.argv[2]
print("waiting", flush=True)
while not os.path.exists(go):
    time.sleep(0.005)
q = open_checked(db)
print(sorted(j.job for j in q.list(state="queued")), "|", " // ".join(q.startup_findings), flush=True)
q.close()
"""


def test_processes_opening_a_damaged_job_database_at_once_repair_it_once(tmp_path: Path, segments_doc):
    import ast
    import subprocess
    import sys

    from testdata import ROOT

    db = tmp_path / "jobs.sqlite"
    q = JobQueue(str(db))
    queued = sorted(q.submit(_bytes(segments_doc, f"d{i}")).job for i in range(6))
    q.close()
    con = sqlite3.connect(db)  # big enough that finding the damage takes each process a while
    con.executemany("INSERT INTO demos (demo_id, content_hash, job) VALUES (?, ?, 'x')",
                    ((f"old-{i}", os.urandom(2000).hex()) for i in range(20000)))
    con.commit()
    con.close()
    with open(db, "r+b") as f:  # truncated: every process that reads it now finds it damaged
        f.truncate(db.stat().st_size // 2)
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", _OPENER, str(db), str(go)], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(6)]
    for p in procs:  # all started and imported: then they open together
        assert p.stdout is not None and p.stdout.readline().strip() == "waiting", p.stderr.read() if p.stderr else ""
    go.touch()
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 6, [e[-2000:] for _, e in outs]
    findings = [o.split(" | ", 1)[1].strip() for o, _ in outs]
    repaired = [f for f in findings if f.startswith("the job database could not be read")]
    assert len(repaired) == 1, findings  # one process repaired ...
    assert sorted(findings)[:-1] == [""] * 5, findings  # ... the others opened what it left, and found nothing
    assert len([n for n in os.listdir(tmp_path) if n.startswith("jobs.sqlite.damaged-") and "-wal" not in n
                and "-shm" not in n]) == 1
    for o, _ in outs:  # every process saw every accepted upload queued, once
        assert ast.literal_eval(o.split(" | ")[0]) == queued, o
    q = open_checked(str(db))
    assert sorted(j.job for j in q.list()) == queued and q.startup_findings == []
    q.close()
