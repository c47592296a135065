"""The PostgreSQL job queue against a real PostgreSQL: the SQLite queue's guarantees across processes
(content-hash dedup, conflicts, guarded completion, retry when a worker dies, ordered per demo id)."""

from __future__ import annotations

import copy
import json
import time

import pytest

from ingest.jobs import Conflict
from ingest.queue_postgres import PostgresJobQueue
from ingest.worker import WorkerPool, open_queue


def _bytes(doc: dict) -> bytes:
    return json.dumps(doc).encode()


def _variant(doc: dict, demo_id: str) -> dict:
    d = copy.deepcopy(doc)
    d["demo_id"] = demo_id
    return d


@pytest.fixture
def dsn(postgres_server) -> str:
    q = PostgresJobQueue(postgres_server.dsn)
    with q._db.transaction():
        q._db.execute("TRUNCATE taskkb_jobs, taskkb_payloads, taskkb_demos")
    q.close()
    return postgres_server.dsn


def test_open_queue_picks_postgres(dsn: str, tmp_path) -> None:
    q = open_queue(dsn, str(tmp_path / "jobs.sqlite"))
    assert isinstance(q, PostgresJobQueue)
    q.close()
    with pytest.raises(ValueError, match="unknown job queue"):
        open_queue("redis://127.0.0.1", str(tmp_path / "jobs.sqlite"))


def test_dedup_conflict_and_replace(dsn: str, ingestor, segments_doc) -> None:
    api1, api2 = PostgresJobQueue(dsn), PostgresJobQueue(dsn)  # two API processes
    first = api1.submit(_bytes(segments_doc), filename="a.json")
    assert first.state == "queued" and api2.submit(_bytes(segments_doc)).job == first.job
    changed = copy.deepcopy(segments_doc)
    changed["segments"][2]["end"] += 0.01
    refused = api2.submit(_bytes(changed))  # other bytes: a job; the writer finds the conflict
    assert refused.job != first.job and api1.depth() == 2
    second = api2.submit(_bytes(changed), replace=True)
    assert second.job not in (first.job, refused.job) and api1.depth() == 3
    pool = WorkerPool(api1, ingestor, processes=0).start()
    try:
        got = [pool.wait(j.job, timeout=60) for j in (first, refused, second)]
    finally:
        pool.stop()
    assert [j.state for j in got] == ["done", "failed", "done"]
    assert got[1].problem is not None and got[1].problem.status == 409 and Conflict.__name__ in got[1].error
    assert api2.submit(_bytes(changed), replace=True).job == second.job  # stored bytes: the done job
    api1.close()
    api2.close()


def test_completion_is_guarded_and_once(dsn: str, segments_doc) -> None:
    api, w1, w2 = PostgresJobQueue(dsn), PostgresJobQueue(dsn), PostgresJobQueue(dsn)
    jobs = [api.submit(_bytes(_variant(segments_doc, f"d-{i}"))) for i in range(4)]
    a = w1.claim_many(2)
    b = w2.claim_many(10)  # SKIP LOCKED: the other two
    assert [j.job for j, _, _ in a] == [jobs[0].job, jobs[1].job]
    assert [j.job for j, _, _ in b] == [jobs[2].job, jobs[3].job]
    assert w2.finish([(jobs[0].job, None)]) == [False]  # not w2's job
    assert w1.finish([(jobs[0].job, None), (jobs[1].job, "bad")]) == [True, True]
    assert w1.complete(jobs[0].job) is False  # done already
    v = api.version()
    assert w2.finish([(j.job, None) for j, _, _ in b]) == [True, True]
    assert api.version() > v
    done = api.get(jobs[0].job)
    assert done is not None and done.state == "done" and done.completions == 1
    assert api.counts() == {"queued": 0, "running": 0, "done": 3, "failed": 1}
    assert api.submit(_bytes(_variant(segments_doc, "d-0"))).job == jobs[0].job  # stored content: the done job
    for q in (api, w1, w2):
        q.close()


def test_a_dead_workers_jobs_are_taken_again(dsn: str, segments_doc) -> None:
    api = PostgresJobQueue(dsn)
    job = api.submit(_bytes(segments_doc))
    dead = PostgresJobQueue(dsn, lease=0.5)
    assert dead.claim() is not None
    dead._beat_stop.set()  # it stops renewing: as if killed
    alive = PostgresJobQueue(dsn, lease=0.5)
    assert alive.claim() is None  # the lease still holds
    time.sleep(1.2)
    again = alive.claim()
    assert again is not None and again[0].job == job.job and again[0].attempts == 2
    assert dead.complete(job.job) is False  # the dead one cannot complete it any more
    assert alive.complete(job.job) is True
    for q in (api, dead, alive):
        q.close()


def test_uploads_of_one_demo_are_taken_in_order(dsn: str, segments_doc) -> None:
    api, w1, w2 = PostgresJobQueue(dsn), PostgresJobQueue(dsn), PostgresJobQueue(dsn)
    first = api.submit(_bytes(segments_doc))
    changed = copy.deepcopy(segments_doc)
    changed["segments"][2]["end"] += 0.01
    api.submit(_bytes(changed), replace=True)
    assert [j.job for j, _, _ in w1.claim_many(10)] == [first.job]
    assert w2.claim_many(10) == []  # the replace waits for the first upload
    assert w1.complete(first.job)
    assert len(w2.claim_many(10)) == 1
    for q in (api, w1, w2):
        q.close()


def test_pool_on_postgres_ingests(dsn: str, ingestor, segments_doc) -> None:
    q = PostgresJobQueue(dsn)
    jobs = [q.submit(_bytes(_variant(segments_doc, f"p-{i}"))) for i in range(3)]
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        assert pool.drain(120)
    finally:
        pool.stop()
    assert all(q.get(j.job).state == "done" for j in jobs)  # type: ignore[union-attr]
    q.close()


def test_release_puts_only_own_claims_back_uncounted(dsn: str, segments_doc) -> None:
    api = PostgresJobQueue(dsn)
    mine_job = api.submit(_bytes(segments_doc))
    other_job = api.submit(_bytes(_variant(segments_doc, "other")))
    me, other = PostgresJobQueue(dsn), PostgresJobQueue(dsn)
    try:
        assert me.claim()[0].job == mine_job.job
        assert other.claim()[0].job == other_job.job
        assert me.release([mine_job.job, other_job.job]) == 1  # another worker's claim stays theirs
        assert (api.get(mine_job.job).state, api.get(mine_job.job).attempts) == ("queued", 0)
        assert (api.get(other_job.job).state, api.get(other_job.job).attempts) == ("running", 1)
    finally:
        for q in (api, me, other):
            q.close()


def test_a_starting_worker_leaves_a_live_workers_claims(dsn: str, segments_doc) -> None:
    api = PostgresJobQueue(dsn)
    job = api.submit(_bytes(segments_doc))
    live, starting = PostgresJobQueue(dsn), PostgresJobQueue(dsn)
    try:
        assert live.claim()[0].job == job.job
        assert starting.requeue_running() == 0  # the lease holds: the job stays the live worker's
        assert (api.get(job.job).state, api.get(job.job).attempts) == ("running", 1)
        assert starting.claim() is None
        assert starting.complete(job.job) is False
        assert live.complete(job.job) is True
    finally:
        for q in (api, live, starting):
            q.close()
