"""The writer outlives a parser process that dies: the jobs it held are parsed again, not failed."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

from ingest.jobs import JobQueue
from ingest.pipeline import Ingestor
from ingest.worker import WorkerPool
from ontology.arrays import ArrayStore
from ontology.store import open_store


def test_killed_parser_process_is_replaced_and_jobs_complete(tmp_path: Path, examples_dir: Path) -> None:
    queue = JobQueue(str(tmp_path / "jobs.sqlite"))
    pool = WorkerPool(queue, Ingestor(open_store("memory"), ArrayStore(tmp_path / "arrays")), processes=1)
    pool.start()
    try:
        # Kill the parser process itself: its futures break, the writer must rebuild the pool.
        assert pool._pool is not None
        pool._pool.submit(os.getpid).result(timeout=60)  # the process exists
        for pid in list(pool._pool._processes):
            os.kill(pid, signal.SIGKILL)
        jobs = [queue.submit(p.read_bytes(), filename=p.name) for p in sorted(examples_dir.glob("*.truth.json"))]
        pool.notify()
        done = [pool.wait(j.job, timeout=120) for j in jobs]
    finally:
        pool.stop()
    assert [j.state for j in done] == ["done"] * len(jobs), [(j.state, j.error) for j in done]
    assert [j.completions for j in done] == [1] * len(jobs)
    ids = {json.loads(p.read_text())["demo_id"] for p in examples_dir.glob("*.truth.json")}
    assert ids == {j.demo_id for j in done}
