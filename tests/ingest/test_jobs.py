"""Durable jobs and the worker pool: order, idempotency, conflicts, failures, re-queue after a crash."""

from __future__ import annotations

import copy
import json
import threading
from pathlib import Path

from app.services.demonstrations import get_demonstration
from app.services.skills import find_primitives
from app.services.tasks import list_tasks
from ingest.formats import Segments
from ingest.jobs import Conflict, JobQueue
from ingest.worker import WorkerPool


def _bytes(doc: dict) -> bytes:
    return json.dumps(doc).encode()


def _variant(doc: dict, demo_id: str) -> dict:
    d = copy.deepcopy(doc)
    d["demo_id"] = demo_id
    return d


def test_submit_is_durable_and_idempotent(tmp_path: Path, segments_doc):
    db = str(tmp_path / "jobs.sqlite")
    q = JobQueue(db)
    job = q.submit(_bytes(segments_doc), filename="a.json")
    assert job.state == "queued" and job.demo_id == segments_doc["demo_id"] and job.task == "ikea_lack"
    assert q.submit(_bytes(segments_doc)).job == job.job  # same content: the same (pending) job
    q.close()
    again = JobQueue(db)  # what a restarted service sees
    assert again.get(job.job) == job
    assert again.depth() == 1 and again.counts() == {"queued": 1, "running": 0, "done": 0, "failed": 0}
    claimed = again.claim()
    assert claimed is not None and claimed[0].job == job.job and json.loads(claimed[1]) == segments_doc
    assert claimed[2] == "a.json" and again.claim() is None


def test_conflict_and_replace(tmp_path: Path, ingestor, store, segments_doc):
    # other bytes under a taken id are a job; the writer finds other content and fails it with 409
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    first = q.submit(_bytes(segments_doc))
    changed = copy.deepcopy(segments_doc)
    changed["segments"][2]["end"] += 0.01
    refused = q.submit(_bytes(changed))
    assert refused.job != first.job and not refused.replace and q.depth() == 2
    second = q.submit(_bytes(changed), replace=True)
    assert second.job not in (first.job, refused.job) and second.replace and q.depth() == 3
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        got = [pool.wait(j.job, timeout=60) for j in (first, refused, second)]
    finally:
        pool.stop()
    assert [j.state for j in got] == ["done", "failed", "done"]
    assert got[1].problem is not None and (got[1].problem.status, got[1].problem.where) == (409, "demo_id")
    assert "Conflict" in got[1].error and segments_doc["demo_id"] in got[1].error
    assert ingestor.record(segments_doc["demo_id"])["hash"] == got[2].content_hash != got[0].content_hash
    assert Conflict.__name__ in got[1].error


def test_pool_ingests_in_order_and_answers_identical_uploads_with_the_done_job(tmp_path, ingestor, store, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    jobs = [q.submit(_bytes(_variant(segments_doc, f"demo-{i}"))) for i in range(3)]
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        done = [pool.wait(j.job, timeout=60) for j in jobs]
    finally:
        pool.stop()
    assert [j.state for j in done] == ["done"] * 3
    assert [j.updated for j in done] == sorted(j.updated for j in done)  # taken in submission order
    assert all(j.completions == 1 and j.attempts == 1 for j in done)
    assert list_tasks(store)[0].demonstrations == 3
    again = q.submit(_bytes(_variant(segments_doc, "demo-1")))
    assert again.job == jobs[1].job and again.state == "done"
    assert q.counts()["done"] == 3


def test_pool_with_a_process(tmp_path, ingestor, store, example_pairs):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    jobs = [q.submit(p.read_bytes(), filename=p.name) for p, _ in example_pairs]
    pool = WorkerPool(q, ingestor, processes=1).start()
    try:
        states = [pool.wait(j.job, timeout=300).state for j in jobs]
    finally:
        pool.stop()
    assert states == ["done"] * len(jobs)
    (hold,) = find_primitives(store, "hold", "table_top")
    assert len(hold.trajectory) == 50


def test_write_time_conflict_fails_the_job_with_its_error(tmp_path, ingestor, store, segments_doc):
    # the store got this id offline (not through the queue): the queue accepts, the writer refuses
    ingestor.ingest(Segments.model_validate(segments_doc))
    changed = copy.deepcopy(segments_doc)
    changed["segments"][2]["end"] += 0.01
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    job = q.submit(_bytes(changed))
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        got = pool.wait(job.job, timeout=60)
    finally:
        pool.stop()
    assert got.state == "failed" and "Conflict" in got.error and segments_doc["demo_id"] in got.error
    assert ingestor.record(segments_doc["demo_id"])["hash"] != job.content_hash


def test_delete_through_the_pool_forgets_the_demo(tmp_path, ingestor, store, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    first = q.submit(_bytes(segments_doc))
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        assert pool.wait(first.job, 60).state == "done"
        assert pool.delete(segments_doc["demo_id"])
        assert store.graphs() == []
        second = q.submit(_bytes(segments_doc))  # uploading it again is a new job, and it comes back
        assert second.job != first.job
        assert pool.wait(second.job, 60).state == "done"
    finally:
        pool.stop()
    assert get_demonstration(store, segments_doc["demo_id"]) is not None


def test_start_requeues_jobs_a_crash_left_running(tmp_path, ingestor, store, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    job = q.submit(_bytes(segments_doc))
    assert q.claim()[0].job == job.job  # a worker took it ... and died
    assert q.get(job.job).state == "running"
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        got = pool.wait(job.job, 60)
    finally:
        pool.stop()
    assert got.state == "done" and got.attempts == 2 and got.completions == 1


def test_same_tracks_as_json_and_as_npz_are_one_demonstration(tmp_path, ingestor, store, example_pairs):
    from ingest.formats import content_hash, parse_file, to_npz

    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    path = example_pairs[0][0]
    doc = parse_file(str(path))
    first = q.submit(path.read_bytes(), filename=path.name)
    assert q.submit(path.read_bytes(), filename=path.name).job == first.job  # the same bytes: the same job
    npz = to_npz(doc)
    second = q.submit(npz, filename="same.npz")  # other bytes: the writer compares the content
    assert q.submit(npz, filename="same.npz").job == second.job and q.depth() == 2
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        got = [pool.wait(j.job, timeout=120) for j in (first, second)]
    finally:
        pool.stop()
    assert [j.state for j in got] == ["done", "done"] and all(j.completions == 1 for j in got)
    assert got[0].content_hash == got[1].content_hash == content_hash(doc) == ingestor.record(doc.demo_id)["hash"]
    assert len([g for g in store.graphs() if g.endswith(doc.demo_id)]) == 1
    assert q.submit(npz, filename="same.npz").job == second.job  # now the stored demonstration's bytes


def test_wait_wakes_when_the_job_is_finished_not_at_the_next_poll(tmp_path, ingestor, store, segments_doc):
    """With a poll of an hour and a timeout of an hour, a waiter still returns once its job is done:
    the writer wakes it when it finishes the job (a liveness check, not a speed threshold)."""
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    pool = WorkerPool(q, ingestor, processes=0, poll=3600.0).start()
    got: list = []
    try:
        job = q.submit(_bytes(_variant(segments_doc, "demo-w")))
        waiter = threading.Thread(target=lambda: got.append(pool.wait(job.job, timeout=3600)), daemon=True)
        waiter.start()
        pool.notify()
        waiter.join(timeout=120)
        assert not waiter.is_alive(), "the waiter was not woken when its job finished"
    finally:
        pool.stop()
    assert got[0].state == "done"


def test_reparse_is_a_new_replace_job_even_for_the_same_content(tmp_path: Path, segments_doc):
    import sqlite3

    db = str(tmp_path / "jobs.sqlite")
    old = sqlite3.connect(db)  # a job table made before re-parsing existed: no reparse column
    old.executescript("CREATE TABLE jobs (seq INTEGER PRIMARY KEY AUTOINCREMENT, job TEXT UNIQUE NOT NULL,"
                      " demo_id TEXT NOT NULL, task TEXT NOT NULL, content_hash TEXT NOT NULL,"
                      " filename TEXT NOT NULL DEFAULT '', replace INTEGER NOT NULL DEFAULT 0, state TEXT NOT NULL,"
                      " error TEXT, created REAL NOT NULL, updated REAL NOT NULL,"
                      " attempts INTEGER NOT NULL DEFAULT 0, completions INTEGER NOT NULL DEFAULT 0)")
    old.close()
    q = JobQueue(db)
    first = q.submit(_bytes(segments_doc))
    assert first.reparse is False and q.submit(_bytes(segments_doc)).job == first.job
    again = q.submit(_bytes(segments_doc), reparse=True)
    assert again.job != first.job and again.reparse and again.replace
    assert q.get(again.job) == again


def test_claims_during_a_storage_fault_are_not_attempts(tmp_path, store, arrays, segments_doc, monkeypatch):
    """A full disk refuses the store write again and again: each time the job goes back to the queue
    with its claim uncounted, so a later parser crash still gets MAX_ATTEMPTS tries."""
    import errno

    from ingest import worker
    from ingest.pipeline import Ingestor

    monkeypatch.setattr(worker, "FAULT_BACKOFF", (0.01, 0.05))  # retry at once, not after seconds
    refusals = worker.MAX_ATTEMPTS + 2
    real = type(store).put_graphs

    def full(self, *a, **k):
        nonlocal refusals
        if refusals > 0:
            refusals -= 1
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(type(store), "put_graphs", full)
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    job = q.submit(_bytes(segments_doc))
    pool = WorkerPool(q, Ingestor(store, arrays), processes=0).start()
    try:
        got = pool.wait(job.job, 60)
    finally:
        pool.stop()
    assert refusals == 0  # the disk refused MAX_ATTEMPTS + 2 writes before it took one
    assert got.state == "done" and got.completions == 1, (got.state, got.error)
    assert got.attempts == 1


def test_release_puts_claims_back_uncounted(tmp_path, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    a = q.submit(_bytes(segments_doc))
    b = q.submit(_bytes(_variant(segments_doc, "other")))
    (claimed, _, _), (kept, _, _) = q.claim_many(2)
    assert q.release([claimed.job, "no-such-job"]) == 1
    assert (q.get(a.job).state, q.get(a.job).attempts) == ("queued", 0)
    assert (q.get(b.job).state, q.get(b.job).attempts) == ("running", 1)  # not released: still claimed
    assert q.claim()[0].job == a.job and q.get(a.job).attempts == 1  # first in line again, one attempt
    assert kept.job == b.job
