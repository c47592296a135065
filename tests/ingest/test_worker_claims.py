"""Workers on one queue share its jobs: each claims what its parsers finish during one write, not
everything it may hold (which left a second worker idle)."""

from __future__ import annotations

import json
from pathlib import Path

from ingest.jobs import JobQueue
from ingest.parser.simulate import simulate
from ingest.pipeline import Ingestor
from ingest.prepare import prepare_bytes
from ingest.worker import WorkerPool
from ontology.arrays import ArrayStore
from ontology.store import open_store


def _tracks(seed: int, demo_id: str) -> bytes:
    return json.dumps(simulate(seed, legs=2, demo_id=demo_id)[0]).encode()


def test_claim_limit_is_what_the_parsers_finish_during_one_write(tmp_path: Path) -> None:
    pool = WorkerPool(JobQueue(str(tmp_path / "jobs.sqlite")), Ingestor(open_store("memory"), ArrayStore(tmp_path / "a")),
                      processes=2)
    assert pool.claim_limit() == 4  # nothing measured yet: two per parser process
    pool._parse_seconds, pool._last_write_seconds = 0.1, 0.5
    assert pool.claim_limit() == 2 + 5 * 2  # 5 parses per process while one write runs, plus one each
    pool._parse_seconds = 0.0001  # parsing is nearly free (segments/1): claim as much as a batch holds
    assert pool.claim_limit() == pool.claim_ahead
    pool._parse_seconds, pool._last_write_seconds = 1.0, 0.01
    assert pool.claim_limit() == 4  # never fewer than two per process


def test_two_workers_on_one_queue_share_the_jobs(tmp_path: Path) -> None:
    path = str(tmp_path / "jobs.sqlite")
    store = open_store("memory")
    arrays = ArrayStore(tmp_path / "arrays")
    queue = JobQueue(path)
    pools = [WorkerPool(JobQueue(path), Ingestor(store, arrays), processes=0) for _ in range(2)]
    for p in pools:
        p.start()  # both running before the jobs come (a start re-queues the running jobs it finds)
    try:
        jobs = [queue.submit(_tracks(seed, f"share-{seed}")) for seed in range(8)]
        for p in pools:
            p.notify()
        done = [pools[0].wait(j.job, timeout=300) for j in jobs]
    finally:
        for p in pools:
            p.stop()
    assert [(j.state, j.completions) for j in done] == [("done", 1)] * 8, [(j.state, j.error) for j in done]
    taken = [p.jobs_finished for p in pools]
    assert sum(taken) == 8 and min(taken) >= 2, taken  # before: the first to claim took up to 64


def test_prepare_bytes_says_how_long_it_took() -> None:
    p = prepare_bytes(_tracks(1, "x"))
    assert p.seconds > 0 and p.trajectories  # a tracks/1 parse: what claim_limit is sized by


def test_the_parsers_work_on_the_next_jobs_while_a_batch_is_written(tmp_path: Path) -> None:
    # the writer claims (and so starts parsing) the jobs behind a batch before it writes that batch,
    # so the parser process and the writer run side by side instead of taking turns
    queue = JobQueue(str(tmp_path / "jobs.sqlite"))
    pool = WorkerPool(queue, Ingestor(open_store("memory"), ArrayStore(tmp_path / "arrays")), processes=1, batch=3)
    seen: list[tuple[int, int]] = []  # per write: jobs in it, jobs claimed beyond it
    write = pool.ingestor.ingest_batch

    def watched(items):  # the real write, the job table looked at as it starts
        seen.append((len(items), queue.counts().get("running", 0) - len(items)))
        return write(items)

    pool.ingestor.ingest_batch = watched  # type: ignore[method-assign]
    n = 9
    jobs = [queue.submit(_tracks(seed, f"ahead-{seed}")) for seed in range(n)]
    pool.start()
    try:
        done = [pool.wait(j.job, timeout=300) for j in jobs]
    finally:
        pool.stop()
    assert [j.state for j in done] == ["done"] * n, [j.error for j in done]
    written = 0
    for size, ahead in seen:
        written += size
        if written < n:  # jobs were left: at least one was parsing while this batch was written
            assert ahead >= 1, seen


def test_a_claim_refused_by_the_disk_before_a_write_leaves_no_job_behind(tmp_path: Path, monkeypatch) -> None:
    # the claims made right before a batch is written fail on a full disk: the batch (taken out of
    # the in-flight jobs already) goes back to the queue with the rest, and every job is written later
    import errno

    from ingest import worker

    monkeypatch.setattr(worker, "FAULT_BACKOFF", (0.01, 0.05))  # retry at once, not after seconds
    queue = JobQueue(str(tmp_path / "jobs.sqlite"))
    pool = WorkerPool(queue, Ingestor(open_store("memory"), ArrayStore(tmp_path / "arrays")), processes=1, batch=2)
    real, calls = queue.claim_many, [0]

    def full_once(*a, **k):  # the second claim (the first top-up before a write) finds the disk full
        calls[0] += 1
        if calls[0] == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*a, **k)

    queue.claim_many = full_once  # type: ignore[method-assign]
    jobs = [queue.submit(_tracks(seed, f"full-{seed}")) for seed in range(5)]
    pool.start()
    try:
        done = [pool.wait(j.job, timeout=120) for j in jobs]
    finally:
        pool.stop()
    assert calls[0] >= 3  # the refusal happened and claiming went on
    assert [(j.state, j.completions) for j in done] == [("done", 1)] * 5, [(j.state, j.error) for j in done]
