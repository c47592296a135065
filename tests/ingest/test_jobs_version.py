"""The queue's write counter (what every API process's response cache and memoised lookups check):
equal while nothing is written, changed by any handle's write, in this process or another."""

from __future__ import annotations

from pathlib import Path

from ingest.jobs import JobQueue
from ingest.parser.simulate import simulate


def test_version_changes_with_any_handles_write_and_only_then(tmp_path: Path) -> None:
    import json

    path = str(tmp_path / "jobs.sqlite")
    a, b = JobQueue(path), JobQueue(path)  # two processes' handles on one queue
    v, w = a.version(), b.version()
    assert a.claim_many(4) == [] and b.claim_many(4) == []  # writers polling an empty queue
    assert a.version() == v and b.version() == w  # nothing written: the same (cached answers stay)
    b.bump_version()  # another process's deletion, SPARQL update, Graph Store write
    assert a.version() != v
    v = a.version()
    a.bump_version()  # this process's own
    assert a.version() != v
    v = a.version()
    job = b.submit(json.dumps(simulate(1, legs=2, demo_id="v1")[1]).encode())
    (claimed,) = b.claim_many(1)
    assert b.complete(claimed[0].job) and claimed[0].job == job.job
    assert a.version() != v  # a job finished by the other handle
    v = a.version()
    assert a.version() == v
    a.close()
    b.close()


def test_version_answers_while_a_write_of_the_same_handle_is_open(tmp_path: Path) -> None:
    """A lookup checks its cached answer against ``version()``; the ingest writer's transactions
    (each commit fsync'd) run on the same handle: the check must not wait for them."""
    import threading

    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    inside, release = threading.Event(), threading.Event()

    def long_write(db) -> None:  # a write transaction held open, as one waiting for its fsync
        db.execute("INSERT INTO version (id, n) VALUES (1, 1) ON CONFLICT(id) DO UPDATE SET n = n + 1")
        inside.set()
        release.wait(60)

    q.bump_version()  # the version table exists
    v = q.version()
    writer = threading.Thread(target=q._tx, args=(long_write,))
    writer.start()
    assert inside.wait(30)
    got: list[int] = []
    reader = threading.Thread(target=lambda: got.append(q.version()))
    reader.start()
    reader.join(20)  # a hang guard: before, version() waited for the writer's lock
    answered = list(got)
    release.set()
    writer.join(30)
    reader.join(30)
    assert answered == [v]  # answered at once, and the uncommitted write is not counted
    assert q.version() != v  # once committed, it is
    q.close()


def test_version_counts_store_writes_only(tmp_path: Path) -> None:
    """Every change of ``version()`` makes every reader of every cached lookup recompute: an
    accepted upload, a claim and a failed job wrote nothing to the store and leave it; a job done
    moves it by exactly one (in the transaction that marks it done), whichever handle finished it."""
    import json

    path = str(tmp_path / "jobs.sqlite")
    web, writer = JobQueue(path), JobQueue(path)
    v = web.version()
    ok, bad = (writer.submit(json.dumps(simulate(1, legs=2, demo_id=f"c{k}")[1]).encode()) for k in (1, 2))
    assert web.version() == v  # accepted
    claimed = writer.claim_many(2)
    assert sorted(j.job for j, _, _ in claimed) == sorted([ok.job, bad.job]) and web.version() == v  # claimed
    assert writer.finish([(bad.job, "the parse failed")]) == [True]
    assert web.version() == v  # failed: nothing was written
    assert writer.finish([(ok.job, None)]) == [True]
    assert web.version() == v + 1  # done: written
    web.close()
    writer.close()
