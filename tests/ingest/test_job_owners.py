"""Claims of the SQLite queue have owners: a start-up (or another live worker) puts back only the jobs
of processes that are gone, never those another live process on the same file is working on. Real
processes: a helper process claims a job and holds it; the test's queue (and a real ``taskkb worker``)
must leave it alone until the helper is ``kill -9``-ed."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from testdata import ROOT

from ingest.job_owners import owner_key, owners_dir
from ingest.jobs import MAX_TAKES, JobQueue
from ingest.parser.simulate import simulate

# a process that claims one job, says which, and holds it until killed (or told to stop on stdin)
_HOLDER = """
import sys
from ingest.jobs import MAX_TAKES, JobQueue
q = JobQueue(sys.argv[1])
job, _, _ = q.claim()
print(job.job, flush=True)
sys.stdin.readline()
"""


def _tracks(seed: int, demo_id: str) -> bytes:
    return json.dumps(simulate(seed, legs=2, demo_id=demo_id)[0]).encode()


def _holder(db: Path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(db)], cwd=ROOT, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    assert line, proc.stderr.read() if proc.stderr else "the holder exited"
    return proc, line


def _until(cond, timeout: float) -> bool:  # noqa: ANN001 - a predicate
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return False


def test_requeue_leaves_a_live_processes_claim_and_takes_a_dead_ones(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    q = JobQueue(str(db))
    job = q.submit(json.dumps(segments_doc).encode())
    holder, held = _holder(db)
    try:
        assert held == job.job
        assert q.requeue_running() == 0  # e.g. a second worker starting: the live holder keeps its job
        assert (q.get(job.job).state, q.get(job.job).attempts) == ("running", 1)
        assert q.claim() is None
        holder.send_signal(signal.SIGKILL)
        holder.wait(30)
    finally:
        if holder.poll() is None:
            holder.kill()
            holder.wait(30)
    assert q.requeue_running() == 1  # the holder is gone: its job is queued again
    assert q.get(job.job).state == "queued"
    assert os.listdir(owners_dir(str(db))) == [owner_key(q.owner)]  # the dead holder's lock file is swept
    again = q.claim()
    assert again is not None and again[0].job == job.job and again[0].attempts == 2
    assert q.complete(job.job)
    q.close()


def test_a_claim_takes_over_the_jobs_of_a_killed_process(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    q = JobQueue(str(db))
    job = q.submit(json.dumps(segments_doc).encode())
    holder, _ = _holder(db)
    holder.kill()
    holder.wait(30)
    got = q.claim()  # no restart needed: a live worker's next claim finds the owner gone
    assert got is not None and got[0].job == job.job
    q.close()


def test_a_job_whose_process_dies_each_time_fails_after_max_takes(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    q = JobQueue(str(db))
    job = q.submit(json.dumps(segments_doc).encode())
    for take in range(1, MAX_TAKES + 1):  # an upload that takes its whole process down, every time
        holder, held = _holder(db)
        assert held == job.job and q.get(job.job).attempts == take
        holder.kill()
        holder.wait(30)
    assert q.requeue_running() == 0
    got = q.get(job.job)
    assert got.state == "failed" and f"after {MAX_TAKES} attempts" in (got.error or ""), got
    assert q.spool.jobs() == [] and q.depth() == 0  # nothing left to retry, nothing left over
    q.close()


def test_a_queue_finishes_only_its_own_claims(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    mine, other = JobQueue(str(db)), JobQueue(str(db))
    job = mine.submit(json.dumps(segments_doc).encode())
    assert mine.claim()[0].job == job.job
    assert other.finish([(job.job, None)]) == [False]  # not its claim
    assert other.release([job.job]) == 0
    assert other.requeue_running() == 0  # its owner (another handle, this process) is alive
    assert mine.complete(job.job)
    assert (mine.get(job.job).state, mine.get(job.job).completions) == ("done", 1)
    mine.close()
    other.close()


def test_a_clean_close_leaves_no_owner_file(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    q = JobQueue(str(db))
    q.submit(json.dumps(segments_doc).encode())
    assert q.claim() is not None
    assert len(os.listdir(owners_dir(str(db)))) == 1
    q.close()
    assert os.listdir(owners_dir(str(db))) == []


_OLD_SCHEMA = """
CREATE TABLE jobs (seq INTEGER PRIMARY KEY AUTOINCREMENT, job TEXT UNIQUE NOT NULL, demo_id TEXT NOT NULL,
  task TEXT NOT NULL, content_hash TEXT NOT NULL, filename TEXT NOT NULL DEFAULT '', replace INTEGER NOT NULL DEFAULT 0,
  state TEXT NOT NULL, error TEXT, created REAL NOT NULL, updated REAL NOT NULL, attempts INTEGER NOT NULL DEFAULT 0,
  completions INTEGER NOT NULL DEFAULT 0);
CREATE INDEX jobs_state ON jobs(state, seq);
CREATE TABLE payloads (job TEXT PRIMARY KEY, data BLOB NOT NULL);
CREATE TABLE demos (demo_id TEXT PRIMARY KEY, content_hash TEXT NOT NULL, job TEXT NOT NULL);
"""


OLD_JOB = "0" * 31 + "1"


def _old_database(db: Path, payload: bytes) -> None:
    """A job database as an older taskkb left it (no reparse, upload hash, problem, owner), one job running."""
    con = sqlite3.connect(db, isolation_level=None)
    con.execute("PRAGMA journal_mode=WAL")
    con.executescript(_OLD_SCHEMA)
    now = time.time()
    con.execute("INSERT INTO jobs (job, demo_id, task, content_hash, state, created, updated, attempts)"
                " VALUES ('00000000000000000000000000000001', 'd-old', 'ikea_lack', '', 'running', ?, ?, 1)", (now, now))
    con.execute("INSERT INTO payloads (job, data) VALUES ('00000000000000000000000000000001', ?)", (payload,))
    con.close()


def test_an_old_job_table_is_migrated_in_place_and_its_running_job_requeued(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    segments_doc["demo_id"] = "d-old"
    _old_database(db, json.dumps(segments_doc).encode())
    q = JobQueue(str(db))
    cols = {row[1] for row in q._db.execute("PRAGMA table_info(jobs)")}
    assert {"owner", "reparse", "upload_hash", "problem"} <= cols
    assert q.requeue_running() == 1  # claimed before owners existed: its process is gone
    got = q.claim()
    assert got is not None and got[0].job == OLD_JOB and got[0].attempts == 2
    q.close()


_OPEN = """
import sys
from ingest.job_repair import open_checked
q = open_checked(sys.argv[1])
print(len(q.list()), "|".join(q.startup_findings), flush=True)
q.close()
"""


def test_processes_opening_an_old_job_table_at_once_all_open_it(tmp_path: Path, segments_doc) -> None:
    db = tmp_path / "jobs.sqlite"
    _old_database(db, json.dumps(segments_doc).encode())
    procs = [subprocess.Popen([sys.executable, "-c", _OPEN, str(db)], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [e for _, e in outs]
    assert all(o.startswith("1 ") for o, _ in outs), outs  # the one job, in every process


@pytest.mark.slow
def test_a_second_worker_leaves_a_live_workers_job_and_takes_it_when_that_one_is_killed(tmp_path: Path) -> None:
    data = tmp_path / "data"
    db = data / "jobs.sqlite"
    q = JobQueue(str(db))
    held_job = q.submit(_tracks(0, "owned-0"))
    holder, held = _holder(db)
    worker = subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--data", str(data), "--processes", "0"],
                              cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        assert held == held_job.job
        assert worker.stderr is not None
        for line in worker.stderr:  # its start-up re-queue has run once it is ready
            if "ready" in line:
                break
        else:
            pytest.fail("the worker exited before it was ready")
        other = q.submit(_tracks(1, "owned-1"))
        assert _until(lambda: q.get(other.job).state == "done", 300), q.get(other.job)
        got = q.get(held_job.job)  # the worker claimed since: the live holder's job is still the holder's
        assert (got.state, got.attempts) == ("running", 1)
        holder.kill()
        holder.wait(30)
        assert _until(lambda: q.get(held_job.job).state == "done", 300), q.get(held_job.job)
        got = q.get(held_job.job)
        assert (got.attempts, got.completions) == (2, 1)
    finally:
        for p in (holder, worker):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(60)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(30)
        q.close()
