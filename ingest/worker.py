"""Ingest workers: a process pool parses and segments uploads, one writer thread puts them in the store.

Jobs are taken in submission order and written in that order. On :meth:`WorkerPool.start` jobs a
crashed worker left ``running`` go back to the queue. A job's store write and its completion are two
steps (the store and the job table are different files), so a crash can fall between them; re-running
the job is then harmless because the ingestor skips content already stored (content hash), and the
completion is a single guarded SQLite transition (``running`` -> ``done``), so every accepted job
completes exactly once.

``python -m ingest.worker --data DIR [--processes N]`` runs a pool on ``DIR`` (store in
``DIR/store``, arrays in ``DIR/arrays``, jobs in ``DIR/jobs.sqlite``) until SIGTERM / SIGINT.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

from ingest.formats import DEFAULT_MAX_BYTES, FormatError
from ingest.jobs import Conflict, Job, JobQueue
from ingest.pipeline import Ingestor, Prepared, prepare_bytes


@dataclass
class DataDir:
    """Where a deployment keeps its state."""

    root: str

    @property
    def store(self) -> str:
        return os.path.join(self.root, "store")

    @property
    def arrays(self) -> str:
        return os.path.join(self.root, "arrays")

    @property
    def jobs(self) -> str:
        return os.path.join(self.root, "jobs.sqlite")


class WorkerPool:
    """Takes jobs from ``queue`` in order; ``processes`` parse in parallel (0: parse in the writer thread)."""

    def __init__(self, queue: JobQueue, ingestor: Ingestor, processes: int = 1,
                 max_bytes: int = DEFAULT_MAX_BYTES, poll: float = 0.05):
        self.queue = queue
        self.ingestor = ingestor
        self.processes = max(0, int(processes))
        self.max_bytes = max_bytes
        self.poll = poll
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._pool: ProcessPoolExecutor | None = None
        self._write_lock = threading.Lock()

    # -- lifecycle --------------------------------------------------------------------------

    def start(self) -> WorkerPool:
        self.queue.requeue_running()
        if self.processes:
            # spawn, not fork: the parent holds store handles and threads a fork would copy.
            self._pool = ProcessPoolExecutor(self.processes, mp_context=multiprocessing.get_context("spawn"))
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="taskkb-ingest-writer", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 30.0) -> None:
        """Stop taking jobs; a job in flight is finished or left running (then re-queued on the next start)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def notify(self) -> None:
        """A job was submitted: look at the queue now rather than at the next poll."""
        self._wake.set()

    def wait(self, job_id: str, timeout: float = 60.0) -> Job:
        """The job once done or failed, or its state when ``timeout`` seconds have passed."""
        deadline = time.monotonic() + timeout
        while True:
            job = self.queue.get(job_id)
            if job is None:
                raise KeyError(f"no job {job_id!r}")
            if job.state in ("done", "failed") or time.monotonic() >= deadline:
                return job
            time.sleep(min(self.poll, max(0.0, deadline - time.monotonic())))

    def drain(self, timeout: float = 600.0) -> bool:
        """Wait until no job is queued or running; False on timeout."""
        deadline = time.monotonic() + timeout
        while self.queue.depth():
            if time.monotonic() >= deadline:
                return False
            time.sleep(self.poll)
        return True

    def delete(self, demo_id: str) -> bool:
        """Delete a demonstration through the writer (``Ingestor.delete``) and forget it in the job table."""
        with self._write_lock:
            found = self.ingestor.delete(demo_id)
            self.queue.forget(demo_id)
            return found

    # -- the loop ---------------------------------------------------------------------------

    def _prepare(self, payload: bytes, filename: str) -> Future[Prepared]:
        if self._pool is not None:
            return self._pool.submit(prepare_bytes, payload, filename, self.max_bytes)
        fut: Future[Prepared] = Future()
        try:
            fut.set_result(prepare_bytes(payload, filename, self.max_bytes))
        except Exception as exc:  # noqa: BLE001 - delivered to the writer like a process failure
            fut.set_exception(exc)
        return fut

    def _run(self) -> None:
        inflight: deque[tuple[Job, Future[Prepared]]] = deque()
        depth = max(1, self.processes) * 2
        while not self._stop.is_set():
            while len(inflight) < depth:
                claimed = self.queue.claim()
                if claimed is None:
                    break
                job, payload, filename = claimed
                inflight.append((job, self._prepare(payload, filename)))
            if not inflight:
                self._wake.wait(self.poll)
                self._wake.clear()
                continue
            job, fut = inflight.popleft()
            try:
                prepared = fut.result()
                with self._write_lock:
                    self.ingestor.ingest_prepared(prepared, replace=job.replace)
                    self.queue.complete(job.job)
            except (FormatError, Conflict) as exc:
                self.queue.fail(job.job, f"{type(exc).__name__}: {exc}")
            except Exception as exc:  # noqa: BLE001 - a failed job must not kill the writer
                if self._stop.is_set():
                    break  # shutting down: leave it running, the next start re-queues it
                self.queue.fail(job.job, f"{type(exc).__name__}: {exc}")
        # Jobs claimed but not written stay ``running``; the next start re-queues them.


def open_pool(data_dir: str, processes: int = 1, store_spec: str | None = None) -> WorkerPool:
    """A pool over a data directory: oxigraph store, array store and job table under ``data_dir``."""
    from ontology.arrays import ArrayStore

    from ontology.store import open_store

    d = DataDir(data_dir)
    os.makedirs(d.root, exist_ok=True)
    store = open_store(store_spec or d.store)
    return WorkerPool(JobQueue(d.jobs), Ingestor(store, ArrayStore(d.arrays)), processes)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ingest.worker", description="run ingest workers on a data directory")
    ap.add_argument("--data", required=True, help="data directory (store, arrays, jobs.sqlite)")
    ap.add_argument("--processes", type=int, default=1, help="parser processes (0: parse in the writer thread)")
    args = ap.parse_args(argv)
    pool = open_pool(args.data, args.processes)
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    pool.start()
    print("ready", flush=True)
    while not done.wait(0.2):
        pass
    pool.stop()
    pool.ingestor.store.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
