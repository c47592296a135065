"""Ingest workers: a process pool parses and segments uploads, one writer thread puts them in the store.

Jobs are taken in submission order and written in that order, the ready ones coalesced into one
batch (one store transaction, one recompute per task; see :class:`WorkerPool`). On :meth:`WorkerPool.start` jobs a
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
import dataclasses
import logging
import math
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

import ingest.task_settings as task_settings
from ingest.formats import DEFAULT_MAX_BYTES, FormatError
from ingest.input_limits import InputLimits
from ingest.job_repair import open_checked
from ingest.jobs import Conflict, Job, JobProblem, JobQueue
from ingest.pipeline import DemoRecord, Ingestor
from ingest.prepare import Prepared, prepare_bytes, prepare_in_parser, warm
from ingest.recordings import RecordingStore
from ontology.processes import (
    called_now,
    lower_thread_priority,
    lower_threads_named,
    name_thread,
    return_freed_memory,
    writer_helper_start,
)
from ontology.settings import DataDir
from ontology.store import REPAIR_HINT, StoreError, storage_fault

log = logging.getLogger("taskkb.ingest")


#: At most this many ready jobs are written as one batch (one store transaction, one task recompute).
BATCH = 64
MAX_ATTEMPTS = 3  # a job whose parser process crashed this often fails instead of retrying
#: The writer waits at most this long (s) for parses behind the oldest job (see ``WorkerPool._claim_and_write``).
MAX_LINGER = 2.0
#: Payload bytes claimed ahead of the writer (at least one job is always taken).
MAX_INFLIGHT_BYTES = 256 * 2**20


class StorageFault(RuntimeError):
    """A batch could not be written because of the disk (full, read-only): its jobs go back to the
    queue, never to ``failed``; the writer waits and retries."""


#: Seconds the writer waits after a storage fault before it tries again (doubling up to the maximum).
FAULT_BACKOFF = (0.5, 10.0)

_ABSOLUTE_PATH = re.compile(r"(?<![\w:/.])/(?:[^\s'\"/]+/)*[^\s'\",;)]+")


def public_error(exc: BaseException) -> str:
    """The reason a job failed as clients see it (the anonymous ``GET /jobs/{id}``): the error's type
    and message with every absolute path replaced by ``<path>`` (the server's layout is not theirs).

    >>> public_error(OSError("[Errno 28] No space left on device: '/srv/taskkb/arrays/demo/x.npz'"))
    "OSError: [Errno 28] No space left on device: '<path>'"
    >>> public_error(ValueError("segments[2].motion: 'teleport' is not a motion"))
    "ValueError: segments[2].motion: 'teleport' is not a motion"
    """
    return _ABSOLUTE_PATH.sub("<path>", f"{type(exc).__name__}: {exc}")


def job_failure(exc: BaseException) -> tuple[str, JobProblem]:
    """The error message and problem a job fails with, as the synchronous answer says them: an
    invalid upload is 422 naming the field, other content under a taken id 409 on ``demo_id``,
    anything else 422 with the (path-free) error.

    >>> job_failure(FormatError("segments[2].motion", "'teleport' is not a motion"))[1].where
    'segments[2].motion'
    >>> job_failure(Conflict("d1", "a", "b"))[1].status
    409
    """
    if isinstance(exc, FormatError):
        return (public_error_text(f"invalid demonstration: {exc}"),
                JobProblem(status=422, where=exc.where, reason=public_error_text(exc.reason)))
    if isinstance(exc, Conflict):
        return public_error(exc), JobProblem(status=409, where="demo_id", reason="exists with different content")
    text = public_error(exc)
    return text, JobProblem(status=422, where="", reason=text)


def public_error_text(text: str) -> str:
    """``text`` with every absolute path replaced by ``<path>``.

    >>> public_error_text("cannot read /srv/x.json")
    'cannot read <path>'
    """
    return _ABSOLUTE_PATH.sub("<path>", text)



def _publish_now(finish: Callable[[], list[bool]]) -> list[bool]:
    """``WorkerPool.publish`` with nothing around it."""
    return finish()

class WorkerPool:
    """Takes jobs from ``queue`` in order; ``processes`` parse in parallel (0: parse in the writer thread).

    The writer takes the oldest job once parsed, plus every job behind it already parsed (up to
    ``batch``), and writes them with ONE ``Ingestor.ingest_batch``; their completions are one job-table
    transaction, in submission order. Before it writes a batch it claims the jobs behind it (up to
    :meth:`claim_limit`) and hands them to the parser processes, so they parse the next batch while
    this one is written instead of waiting for the write to end. If the batch's store write fails, its jobs are retried one by
    one so only a job that cannot be written fails.

    Parameters
    ----------
    queue : JobQueue
        The durable job table.
    ingestor : Ingestor
        The single writer into the store.
    processes : int, optional
        Parser processes (``spawn``ed); 0 parses in the writer thread.
    max_bytes : int, optional
        Largest upload a parser accepts.
    poll : float, optional
        Seconds between looks at an empty queue (:meth:`notify` wakes the writer at once).
    batch : int, optional
        Most jobs written as one batch.
    parser : dict, optional
        The parser settings and rule table of every tracks/1 job (:func:`ingest.prepare.prepare`).
    parser_dir : str, optional
        The directory where a deployment from before kept per-task settings files (``<task>.json``),
        read when the store has no settings of the task; the store's come first
        (:mod:`ingest.task_settings`, ``PUT /tasks/{task}/parser``), then this, then ``parser``.
    recordings_dir : str, optional
        Where the accepted tracks/1 uploads are kept for re-parsing (:class:`ingest.recordings.RecordingStore`):
        written once the demonstration is stored, removed with it. None keeps none.
    caps : InputLimits, optional
        What one upload may hold (the settings' ``max_frames`` ...), checked by the parser processes.
    nice : int, optional
        The scheduling niceness of the writer thread (named ``taskkb-writer`` in the OS), of the
        parser processes and of the embedded store's flush and compaction threads
        (:func:`ontology.processes.lower_thread_priority`; 0 leaves them as the process's): the
        requests the same machine answers go first.
    learner_process : bool, optional
        With parser processes, learn the tasks in a process of their own too
        (:meth:`Ingestor.use_learner_process`, at ``nice``), started and ended with the pool.

    Attributes
    ----------
    claim_ahead : int
        Most jobs claimed (running, parsing) ahead of the writer; at least ``batch``.
    max_inflight_bytes : int
        Payload bytes claimed ahead of the writer (at least one job is always claimed).
    """

    def __init__(self, queue: JobQueue, ingestor: Ingestor, processes: int = 1,
                 max_bytes: int = DEFAULT_MAX_BYTES, poll: float = 0.05, batch: int = BATCH,
                 parser: dict | None = None, parser_dir: str | None = None, recordings_dir: str | None = None,
                 caps: InputLimits | None = None, nice: int = 0, learner_process: bool = True):
        self.queue = queue
        self.nice = nice
        self.learner_process = learner_process
        self.caps = caps or InputLimits()
        self.recordings = RecordingStore(recordings_dir) if recordings_dir else None
        self._payloads: dict[str, tuple[bytes, str]] = {}  # claimed job -> its upload, until written
        self.parser = parser
        self.parser_dir = parser_dir
        self.batch = max(1, int(batch))
        self.claim_ahead = max(self.batch, 2 * max(1, int(processes)))
        self._parse_seconds = 0.0  # one parse, smoothed (sizes the claims: claim_limit)
        self.max_inflight_bytes = MAX_INFLIGHT_BYTES
        self._last_write_seconds = 0.0  # how long the writer lingers for parses behind the head
        self.degraded: str | None = None  #: why the last write failed on the disk (None once one succeeds)
        self.problems: list[str] = []  #: what the start-up checks found (:meth:`check`), repaired or not
        self.unrepaired: list[str] = []  #: what they found and could not repair (``/health`` is degraded)
        self._backoff = FAULT_BACKOFF[0]
        # jobs a storage fault interrupted, owed a return to the queue (retried before the next claim)
        self._unreleased: set[str] = set()
        self.ingestor = ingestor
        self.processes = max(0, int(processes))
        self.max_bytes = max_bytes
        self.poll = poll
        self._stop = threading.Event()
        self._wake = threading.Event()
        # Jobs finished by this process: wait() wakes on it instead of sleeping a whole poll
        # (another process finishing a job is still seen at the next poll).
        self._finished = threading.Condition()
        self._finish_count = 0
        self.jobs_finished = 0  #: jobs this pool wrote and finished (of all the queue's workers)
        self._thread: threading.Thread | None = None
        self._pool: ProcessPoolExecutor | None = None
        self._write_lock = threading.Lock()
        #: What a batch's jobs are marked done through: ``publish(finish)`` calls ``finish()``; the web
        #: app warms its cached answers around it (:func:`app.cache.warm_around`).
        self.publish: Callable[[Callable[[], list[bool]]], list[bool]] = _publish_now

    # -- lifecycle --------------------------------------------------------------------------

    def start(self) -> WorkerPool:
        """Re-queue the jobs a crash left running, start the parser processes and the writer thread.

        Returns
        -------
        WorkerPool
            ``self``, started.
        """
        self.queue.requeue_running()
        try:
            self.check()
        except Exception:  # noqa: BLE001 - a store that does not answer yet: serve anyway, /health says so
            log.exception("start-up checks could not run")
        if self.processes:
            self._pool = self._new_pool()
            self._pool.submit(warm)  # the process starts and imports now, not at the first upload
        if self.processes and self.learner_process:
            self.ingestor.use_learner_process(self.nice)  # the learns off this process's interpreter lock
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="taskkb-ingest-writer", daemon=True)
        self._thread.start()
        return self

    def check(self) -> list[str]:
        """Start-up checks, each reported (``problems``, the log) and repaired where it can be: the
        job database's integrity (repaired when it was opened, :mod:`ingest.job_repair`), the store's
        own files (:meth:`ontology.store.Store.verify`: damage is reported with what to do, in
        ``unrepaired``, and ``/health`` is degraded), and that every dedup record names content the store holds (a record
        whose demonstration is missing, after a store was lost or restored, is forgotten, so a
        re-upload is written again instead of answered "done"). A queue without these checks (another
        backend) is skipped.

        Returns
        -------
        list of str
            What was found (empty: all agree).
        """
        problems: list[str] = list(getattr(self.queue, "startup_findings", []))  # found (and repaired) when opened
        unrepaired: list[str] = []
        if (integrity := getattr(self.queue, "integrity", None)) is not None and (found := integrity()):
            unrepaired.append(f"the job database is damaged: {found}")
            problems.append(unrepaired[-1])
        for damage in self.ingestor.store.verify():  # found now, not at the next upload
            unrepaired.append(f"the store is damaged: {damage}")
            problems.append(unrepaired[-1])
        dedup = getattr(self.queue, "dedup_records", None)
        if dedup is not None and not unrepaired:  # a damaged store would make every record look stale
            records = dedup()
            try:
                stored = self.ingestor.records(list(records)) if records else {}
            except StoreError as exc:
                if "Corruption" not in str(exc):
                    raise
                unrepaired.append(f"the store is damaged: reading it failed ({exc}): {REPAIR_HINT.format(path='the store')}")
                problems.append(unrepaired[-1])
                records, stored = {}, {}
            stale = [d for d, h in records.items() if (stored.get(d) or {}).get("hash") != h]
            for demo_id in stale:
                self.queue.forget(demo_id)
            if stale:
                problems.append(f"forgot {len(stale)} dedup record(s) of demonstrations the store does not hold "
                                f"(e.g. {stale[0]!r}): a re-upload is stored again")
        for p in problems[len(getattr(self.queue, "startup_findings", [])):]:  # open_checked logged its own
            (log.error if p in unrepaired else log.warning)("start-up check: %s", p)
        self.problems = problems
        self.unrepaired = unrepaired
        return problems

    def stop(self, timeout: float = 30.0) -> None:
        """Stop taking jobs; a job in flight is finished or left running (then re-queued on the next start).

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait for the writer thread.
        """
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        self.ingestor.close_learner()

    def notify(self) -> None:
        """A job was submitted: look at the queue now rather than at the next poll."""
        self._wake.set()

    def wait(self, job_id: str, timeout: float = 60.0) -> Job:
        """Wait for a job to finish.

        Parameters
        ----------
        job_id : str
            The job.
        timeout : float, optional
            Seconds to wait at most.

        Returns
        -------
        Job
            The job once done or failed, or as it is when ``timeout`` seconds have passed.

        Raises
        ------
        KeyError
            No such job.
        """
        deadline = time.monotonic() + timeout
        while True:
            with self._finished:
                seen = self._finish_count
            job = self.queue.get(job_id)
            if job is None:
                raise KeyError(f"no job {job_id!r}")
            if job.state in ("done", "failed") or time.monotonic() >= deadline:
                return job
            with self._finished:  # a finish after the read above is not missed: the count moved
                if self._finish_count == seen:
                    self._finished.wait(min(self.poll, max(0.0, deadline - time.monotonic())))

    def _announce_finished(self) -> None:
        """Wake every :meth:`wait`: jobs were just finished."""
        with self._finished:
            self._finish_count += 1
            self._finished.notify_all()

    def drain(self, timeout: float = 600.0) -> bool:
        """Wait until no job is queued or running.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most.

        Returns
        -------
        bool
            False on timeout.
        """
        deadline = time.monotonic() + timeout
        while self.queue.depth():
            if time.monotonic() >= deadline:
                return False
            time.sleep(self.poll)
        return True

    def delete(self, demo_id: str) -> bool:
        """Delete a demonstration through the writer (``Ingestor.delete``) and forget it in the job table.

        Parameters
        ----------
        demo_id : str
            The demonstration.

        Returns
        -------
        bool
            False when it was not in the store.
        """
        with self._write_lock, self.queue.write_lock():
            rec = self.ingestor.record(demo_id) if self.recordings else None
            found = self.ingestor.delete(demo_id)
            if rec is not None and self.recordings:
                self.recordings.delete(rec["hash"])
            self.queue.forget(demo_id)
            self.queue.bump_version()
            return found

    def set_excluded(self, demo_id: str, excluded: bool) -> DemoRecord | None:
        """Set a demonstration aside or restore it through the writer (``Ingestor.set_excluded``).

        Parameters
        ----------
        demo_id : str
            The demonstration.
        excluded : bool
            Set aside (True) or restore (False).

        Returns
        -------
        DemoRecord or None
            Its record; None when it is not in the store.
        """
        with self._write_lock:
            return self.ingestor.set_excluded(demo_id, excluded)

    # -- the loop ---------------------------------------------------------------------------

    def parser_for(self, task: str) -> dict | None:
        """The parser settings and rule table a job of ``task`` is parsed with: the task's own from the
        store (:mod:`ingest.task_settings`, what ``PUT /tasks/{task}/parser`` wrote through any process),
        else a settings file of a deployment from before (``parser_dir``), else ``parser``."""
        if task:
            own = task_settings.read(self.ingestor.store, task) or task_settings.read_legacy(self.parser_dir, task)
            if own is not None:
                return own
        return self.parser

    def _submit_parse(self, payload: bytes, filename: str, task: str = "") -> Future[Prepared]:
        """``prepare_bytes`` in a parser process (or, without processes, here and now)."""
        parser = self.parser_for(task)
        if self._pool is not None:
            return self._pool.submit(prepare_in_parser, payload, filename, self.max_bytes, parser, self.caps)
        return called_now(prepare_bytes, payload, filename, self.max_bytes, parser, self.caps)

    def _run(self) -> None:
        """The writer thread: batch after batch until stopped, recovering from a dead parser process."""
        inflight: deque[tuple[Job, Future[Prepared]]] = deque()
        name_thread("taskkb-writer")
        lower_thread_priority(self.nice)
        lower_threads_named("rocksdb:", self.nice)  # the embedded store's flushes and compactions: writes too
        while not self._stop.is_set():
            try:
                if not self._claim_and_write(inflight):
                    break
            except StorageFault as fault:
                self._storage_fault(fault, inflight)
            except Exception as exc:  # noqa: BLE001 - the writer must outlive a crashed parser or a claim error
                if self._stop.is_set():
                    break
                if (reason := storage_fault(exc)) is not None:  # claiming failed on a full disk
                    self._storage_fault(StorageFault(reason), inflight)
                    continue
                if self._stop.is_set():
                    break
                log.exception("ingest writer: recovering")
                self._recover(inflight)
        # Jobs claimed but not written stay ``running``; the next start re-queues them.

    def _new_pool(self) -> ProcessPoolExecutor:
        """The parser processes."""
        # spawn, not fork: the parent holds store handles and threads a fork would copy. The processes
        # end with this one (a SIGKILLed server cannot shut them down); no kernel signal, as any
        # thread that submits may start one and the kernel would signal when that thread exits.
        return ProcessPoolExecutor(self.processes, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=writer_helper_start, initargs=(os.getpid(), self.nice))

    def _recover(self, inflight: deque[tuple[Job, Future[Prepared]]]) -> None:
        """Put the in-flight jobs back in the queue (failing those tried MAX_ATTEMPTS times) and, when a
        parser process died, start a new process pool."""
        spent = [(job.job, f"gave up after {job.attempts} attempts: the parser process crashed")
                 for job, _ in inflight if job.attempts >= MAX_ATTEMPTS]
        inflight.clear()
        if spent:
            self.queue.finish(spent)
            self._announce_finished()
        self.queue.requeue_running()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
        self._stop.wait(self.poll)

    def claim_limit(self) -> int:
        """How many jobs to hold (claimed, parsing or parsed) beside the batch being written: what the parser
        processes finish while one write runs (the next batch), plus one each to start on; at least two
        per process and at most ``claim_ahead``. Several workers on one queue so share the jobs: a
        worker that claimed all 64 it may hold left the others idle while its own parser worked
        through them one by one (``bench/bench_cluster.py`` saw 15 of 16 jobs taken by one of two).

        Returns
        -------
        int
            The claim size now.
        """
        procs = max(1, self.processes)
        if self._parse_seconds <= 0:  # nothing parsed yet: what the processes can start on
            return min(self.claim_ahead, 2 * procs)
        during_write = math.ceil(self._last_write_seconds / self._parse_seconds) * procs
        return max(2 * procs, min(self.claim_ahead, procs + during_write))

    def _top_up(self, inflight: deque[tuple[Job, Future[Prepared]]]) -> None:
        """Claim jobs until ``inflight`` holds :meth:`claim_limit` and start parsing them."""
        limit = self.claim_limit()
        if len(inflight) < limit:
            claimed = self.queue.claim_many(limit - len(inflight), self.max_inflight_bytes)
            for job, payload, filename in claimed:
                if self.recordings:
                    self._payloads[job.job] = (payload, filename)
                inflight.append((job, self._submit_parse(payload, filename, job.task)))

    def _claim_and_write(self, inflight: deque[tuple[Job, Future[Prepared]]]) -> bool:
        """Claim jobs up to :meth:`claim_limit`, start parsing them, write one batch (the jobs behind
        it claimed and parsing first, see :class:`WorkerPool`); False to stop."""
        if self._unreleased:  # a storage fault's re-queue failed: owed before claiming more
            self._requeue()
            if self._unreleased:
                self._stop.wait(self._backoff)
                return True
        self._top_up(inflight)
        if not inflight:
            self._wake.wait(self.poll)
            self._wake.clear()
            return True
        # the oldest job, then every job behind it whose parse is done: one batch. Jobs still
        # parsing are waited for as long as a write took last time (what writing without them
        # would cost again), so batches stay large rather than alternating large and small.
        inflight[0][1].exception()  # wait for the head
        behind_head = [f for _, f in list(inflight)[1:self.batch]]
        if behind_head and not all(f.done() for f in behind_head):
            wait(behind_head, timeout=self._last_write_seconds)
        if any(isinstance(f.exception(), BrokenProcessPool) for _, f in inflight if f.done()):
            # A parser process died (killed, out of memory): not the uploads' fault, try them again.
            raise BrokenProcessPool("a parser process died")
        batch: list[tuple[Job, Future[Prepared]]] = []
        while inflight and len(batch) < self.batch and inflight[0][1].done():
            batch.append(inflight.popleft())
        for _, f in batch:
            if f.exception() is None and (sec := f.result().seconds) > 0:
                self._parse_seconds = sec if self._parse_seconds <= 0 else 0.7 * self._parse_seconds + 0.3 * sec
        if self._pool is not None:  # the parsers work on the next batch while this one is written
            try:
                self._top_up(inflight)
            except BaseException:  # a claim failed (a full disk): the batch is in flight again, in order
                inflight.extendleft(reversed(batch))
                raise
        t0 = time.monotonic()
        try:
            if not self._write_batch(batch):
                return False
        except Exception as exc:
            if isinstance(exc, StorageFault) or storage_fault(exc) is not None:  # the disk refused: not their fault
                self._unreleased.update(job.job for job, _ in batch)
            raise
        self._last_write_seconds = min(MAX_LINGER, time.monotonic() - t0)
        return True

    def _write_batch(self, batch: list[tuple[Job, Future[Prepared]]]) -> bool:
        """Write one batch and finish its jobs in submission order; False to stop (shutting down)."""
        errors: dict[int, BaseException] = {}  # position in batch -> why that job failed
        items: list[tuple[int, tuple[Prepared, bool]]] = []  # (position in batch, what to write)
        hashes: dict[str, str] = {}  # job -> the content hash its parse gave
        for k, (job, fut) in enumerate(batch):
            exc = fut.exception()
            if exc is not None:
                errors[k] = exc
            else:
                prepared = fut.result()
                hashes[job.job] = prepared.content_hash
                if job.reparse:
                    prepared = dataclasses.replace(prepared, reparse=True)
                items.append((k, (prepared, job.replace)))
        with self._write_lock, self.queue.write_lock():  # one writer across processes too
            # a replace by other content: the old recording goes once the new one is stored
            before = (self.ingestor.records([job.demo_id for job, _ in batch if job.replace])
                      if self.recordings else {})
            try:
                results = self.ingestor.ingest_batch([it for _, it in items]) if items else []
            except Exception as exc:  # noqa: BLE001 - the store write failed: nothing of the batch was written
                if self._stop.is_set():
                    return False  # shutting down: leave them running, the next start re-queues them
                if (reason := storage_fault(exc)) is not None:
                    raise StorageFault(reason) from exc
                results = []
                for _, it in items:  # one by one, so only the job that cannot be written fails
                    try:
                        results.extend(self.ingestor.ingest_batch([it]))
                    except Exception as exc:  # noqa: BLE001 - a failed job must not kill the writer
                        if self._stop.is_set():
                            return False
                        if (reason := storage_fault(exc)) is not None:
                            raise StorageFault(reason) from exc
                        results.append(exc)
            for (k, _), res in zip(items, results, strict=True):
                if isinstance(res, Exception):
                    errors[k] = res
            if self.recordings:  # before the jobs read done: a reparse right after finds the recording
                self._keep_recordings(batch, errors, before)
            failures = {batch[k][0].job: job_failure(exc) for k, exc in errors.items()}
            self.publish(lambda: self.queue.finish(
                [(job.job, failures[job.job][0] if job.job in failures else None) for job, _ in batch],
                hashes=hashes, problems={j: f[1] for j, f in failures.items()}))
            self.jobs_finished += len(batch)
            self._announce_finished()
        self.degraded = None
        self._backoff = FAULT_BACKOFF[0]
        return True

    def _keep_recordings(self, batch: list[tuple[Job, Future[Prepared]]], errors: dict[int, BaseException],
                         before: dict[str, DemoRecord | None]) -> None:
        """Keep the stored tracks/1 uploads of ``batch`` (:mod:`ingest.recordings`); drop replaced ones."""
        assert self.recordings is not None
        for k, (job, fut) in enumerate(batch):
            upload = self._payloads.pop(job.job, None)
            if k in errors or upload is None or fut.result().source_format != "tracks/1":
                continue
            if fut.result().recording is not None:  # an importer upload: keep the tracks it became
                upload = (fut.result().recording, "recording.npz")
            digest = fut.result().content_hash
            try:
                self.recordings.put(digest, *upload)
            except OSError as exc:  # the demonstration is stored; only a later reparse will miss it
                log.warning("could not keep the recording of %s: %s", job.demo_id, public_error(exc))
                continue
            old = before.get(job.demo_id)
            if old is not None and old["hash"] != digest:
                self.recordings.delete(old["hash"])

    def _requeue(self) -> None:
        """Put the jobs a storage fault interrupted back in the queue, their claims not counted as
        attempts (``JobQueue.release``); when the job table is on the same full disk, this is owed and
        tried again before the next claim (else those jobs would stay ``running`` with nothing in
        flight, and never be written)."""
        try:
            self.queue.release(self._unreleased)
            self._unreleased.clear()
        except Exception:  # noqa: BLE001 - the job table may be on the same full disk: retried before the next claim
            log.warning("ingest writer: could not re-queue yet (%s)", self.degraded)

    def _storage_fault(self, fault: StorageFault, inflight: deque[tuple[Job, Future[Prepared]]]) -> None:
        """The disk refused a write: every claimed job back to ``queued`` (attempts not held against
        them), ``degraded`` says why, wait (backing off), then let the store reopen itself."""
        self.degraded = str(fault)
        log.warning("ingest writer: %s; jobs stay queued, retrying in %.1f s", fault, self._backoff)
        self._unreleased.update(job.job for job, _ in inflight)
        inflight.clear()
        self._requeue()
        self._stop.wait(self._backoff)
        self._backoff = min(FAULT_BACKOFF[1], self._backoff * 2)
        try:
            self.ingestor.store.recover()
        except Exception as exc:  # noqa: BLE001 - still faulty: the next write fails again and we wait again
            log.warning("ingest writer: the store could not reopen yet: %s", exc)


def open_queue(spec: str | None, jobs_path: str, lease: float | None = None) -> JobQueue:
    """The job queue: SQLite at ``jobs_path`` (one host), or PostgreSQL for a ``postgresql://`` spec.

    Parameters
    ----------
    spec : str or None
        ``TASKKB_QUEUE``: None (SQLite) or ``postgresql://...`` (``ingest.queue_postgres``).
    jobs_path : str
        The SQLite file, when no spec is given.
    lease : float, optional
        PostgreSQL: seconds a claim lasts without its heartbeat (``ingest.queue_postgres.LEASE_SECONDS``).

    Returns
    -------
    JobQueue
        Either queue (they share one interface).
    """
    if spec and spec.startswith(("postgresql://", "postgres://")):
        from ingest.queue_postgres import PostgresJobQueue

        return PostgresJobQueue(spec, **({} if lease is None else {"lease": lease}))  # type: ignore[return-value]
    if spec:
        raise ValueError(f"unknown job queue {spec!r}: postgresql://... or none (SQLite under the data directory)")
    return open_checked(jobs_path)  # checked and repaired (ingest.job_repair)


def open_pool(data_dir: str, processes: int = 1, store_spec: str | None = None,
              parser: dict | None = None, batch: int = BATCH) -> WorkerPool:
    """A pool over a data directory: oxigraph store, array store and job table under ``data_dir``.

    Parameters
    ----------
    data_dir : str
        The data directory (created if missing).
    processes : int, optional
        Parser processes, see :class:`WorkerPool`.
    store_spec : str, optional
        Another store to open (``ontology.store.open_store``) instead of ``<data_dir>/store``.
    parser : dict, optional
        Parser settings and rule table for tracks/1 jobs (see :class:`WorkerPool`).
    batch : int, optional
        Most jobs written as one batch (see :class:`WorkerPool`).

    Returns
    -------
    WorkerPool
        The pool, not started.
    """
    from ontology.arrays import ArrayStore
    from ontology.store import open_store

    d = DataDir(data_dir)
    os.makedirs(d.root, exist_ok=True)
    store = open_store(store_spec or d.store, check=True)
    return WorkerPool(open_checked(d.jobs), Ingestor(store, ArrayStore(d.arrays)), processes, parser=parser,
                      batch=batch, recordings_dir=d.recordings)


def main(argv: list[str] | None = None) -> int:
    """``python -m ingest.worker``: run a pool on a data directory until SIGTERM / SIGINT.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0).
    """
    ap = argparse.ArgumentParser(prog="python -m ingest.worker", description="run ingest workers on a data directory")
    ap.add_argument("--data", required=True, help="data directory (store, arrays, jobs.sqlite)")
    ap.add_argument("--processes", type=int, default=1, help="parser processes (0: parse in the writer thread)")
    ap.add_argument("--batch", type=int, default=BATCH, help=f"most jobs written as one store transaction ({BATCH})")
    args = ap.parse_args(argv)
    return_freed_memory()  # the writer's RocksDB flushes free memtables: give them back
    pool = open_pool(args.data, args.processes, batch=args.batch)
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    pool.start()
    print("ready", flush=True)
    while not done.wait(0.2):
        pass
    pool.stop()
    for step in (pool.ingestor.store.close, pool.queue.close):  # the job database checkpointed: one file left
        try:
            step()
        except Exception:  # noqa: BLE001 - logged; what was committed is on disk already
            log.exception("shutdown step %s failed", getattr(step, "__qualname__", step))
    return 0


if __name__ == "__main__":
    sys.exit(main())
