"""The durable job queue in PostgreSQL, shared by API and worker processes on several hosts.

``TASKKB_QUEUE=postgresql://user@host/db`` selects it (``ingest.worker.open_queue``); it has the
interface and the guarantees of the SQLite :class:`ingest.jobs.JobQueue`:

- durable before the 202 (one committed transaction per submit);
- dedup as :class:`ingest.jobs.JobQueue`'s: the same upload bytes for a demo id answer with the job
  that holds it (per demo id, under a transaction advisory lock, so two API processes cannot both
  accept); other bytes are a job, and the writer answers the same content "done" and other content
  a :class:`~ingest.jobs.Conflict` (409) unless ``replace``;
- guarded completion: ``running`` -> ``done`` only by the worker that holds the job, once;
- retry on worker death: a claim is a lease (``lease_until``) that the holder's heartbeat thread
  extends; a job whose lease ran out (its worker was killed) is queued again by the next claim, and
  failed after :data:`MAX_ATTEMPTS` takes.

Claims are ``SELECT ... FOR UPDATE SKIP LOCKED`` (workers never wait on each other's rows), oldest
first, skipping a job while an older job of the same demo id is pending, so uploads of one
demonstration are written in submission order. :meth:`PostgresJobQueue.write_lock` (an advisory
lock) makes the store writes of all workers one at a time: a task's statistics are recomputed from
everything stored before. ``version`` counts the writes (finished jobs, deletions, API writes), for
the response caches of every process.
"""

from __future__ import annotations

import json
import threading
import time
import uuid
from collections.abc import Callable, Collection, Iterator, Mapping
from contextlib import contextmanager
from typing import TypeVar

import psycopg

from ingest.formats import DEFAULT_MAX_BYTES
from ingest.input_limits import InputLimits
from ingest.jobs import STATES, Job, JobProblem, upload_hash
from ingest.upload_header import read_header

__all__ = ["LEASE_SECONDS", "MAX_ATTEMPTS", "PostgresJobQueue"]

#: Seconds a claim holds a job without a heartbeat (the heartbeat renews it every third of this).
LEASE_SECONDS = 15.0
#: A job taken this often by workers that died is failed instead of retried.
MAX_ATTEMPTS = 5
_WRITE_LOCK = 0x7461736B  # advisory lock key of the store writers ("task")
_T = TypeVar("_T")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS taskkb_jobs (
  seq BIGSERIAL PRIMARY KEY,
  job TEXT UNIQUE NOT NULL,
  demo_id TEXT NOT NULL,
  task TEXT NOT NULL,
  content_hash TEXT NOT NULL,
  filename TEXT NOT NULL DEFAULT '',
  replace BOOLEAN NOT NULL DEFAULT false,
  state TEXT NOT NULL,
  error TEXT,
  created DOUBLE PRECISION NOT NULL,
  updated DOUBLE PRECISION NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0,
  completions INTEGER NOT NULL DEFAULT 0,
  owner TEXT,
  lease_until TIMESTAMPTZ
);
CREATE INDEX IF NOT EXISTS taskkb_jobs_state ON taskkb_jobs(state, seq);
CREATE INDEX IF NOT EXISTS taskkb_jobs_demo ON taskkb_jobs(demo_id, seq);
CREATE TABLE IF NOT EXISTS taskkb_payloads (job TEXT PRIMARY KEY, data BYTEA NOT NULL);
CREATE TABLE IF NOT EXISTS taskkb_demos (demo_id TEXT PRIMARY KEY, content_hash TEXT NOT NULL, job TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS taskkb_version (id INTEGER PRIMARY KEY, version BIGINT NOT NULL);
INSERT INTO taskkb_version (id, version) VALUES (1, 0) ON CONFLICT (id) DO NOTHING;
ALTER TABLE taskkb_jobs ADD COLUMN IF NOT EXISTS reparse BOOLEAN NOT NULL DEFAULT false;
ALTER TABLE taskkb_jobs ADD COLUMN IF NOT EXISTS upload_hash TEXT NOT NULL DEFAULT '';
ALTER TABLE taskkb_jobs ADD COLUMN IF NOT EXISTS problem TEXT;
ALTER TABLE taskkb_demos ADD COLUMN IF NOT EXISTS upload_hash TEXT;
"""

_COLS = ("job, demo_id, task, state, error, created, updated, content_hash, replace, attempts, completions, reparse,"
         " upload_hash, problem")
_NAMES = [c.strip() for c in _COLS.split(",")]


class PostgresJobQueue:
    """The job table in PostgreSQL (see the module docstring). Thread-safe.

    Parameters
    ----------
    dsn : str
        ``postgresql://...`` (libpq connection string).
    lease : float, optional
        Seconds a claim holds a job without a heartbeat.
    """

    def __init__(self, dsn: str, lease: float = LEASE_SECONDS):
        self.dsn = dsn
        self.lease = float(lease)
        self.owner = uuid.uuid4().hex  # this process's claims
        self._lock = threading.RLock()
        try:
            self._db = psycopg.connect(dsn, autocommit=True)
        except psycopg.Error as exc:
            raise RuntimeError(f"cannot reach the job queue at {_safe(dsn)}: {exc}") from exc
        with self._lock, self._db.transaction():
            self._db.execute("SELECT pg_advisory_xact_lock(%s)", (_WRITE_LOCK + 1,))  # one schema creator at a time
            self._db.execute(_SCHEMA)
        self._lock_db: psycopg.Connection | None = None
        self._write_mutex = threading.Lock()
        self._beat_stop = threading.Event()
        self._beat: threading.Thread | None = None

    # -- helpers

    def _tx(self, fn: Callable[[psycopg.Connection], _T]) -> _T:
        with self._lock, self._db.transaction():
            return fn(self._db)

    @staticmethod
    def _job(row: tuple | None) -> Job | None:
        if row is None:
            return None
        fields = dict(zip(_NAMES, row, strict=True))
        fields["problem"] = json.loads(fields["problem"]) if fields["problem"] else None
        return Job(**fields)

    def _bump(self, db: psycopg.Connection) -> None:
        db.execute("UPDATE taskkb_version SET version = version + 1 WHERE id = 1")

    # -- the API's side

    def submit(self, payload: bytes, filename: str = "", replace: bool = False,
               max_bytes: int = DEFAULT_MAX_BYTES, reparse: bool = False, caps: InputLimits | None = None) -> Job:
        """See :meth:`ingest.jobs.JobQueue.submit`."""
        replace = replace or reparse
        head = read_header(payload, filename=filename, max_bytes=max_bytes, caps=caps)
        raw = upload_hash(payload)
        now = time.time()

        def tx(db: psycopg.Connection) -> Job:
            db.execute("SELECT pg_advisory_xact_lock(hashtext(%s))", (head.demo_id,))
            row = db.execute("SELECT job, upload_hash, replace FROM taskkb_jobs WHERE demo_id=%s"
                             " AND state IN ('queued','running') ORDER BY seq DESC LIMIT 1", (head.demo_id,)).fetchone()
            if row is not None and replace and not row[2]:  # it may yet fail as a conflict: not ours
                row = (None, None)
            elif row is None:
                row = db.execute("SELECT job, upload_hash FROM taskkb_demos WHERE demo_id=%s", (head.demo_id,)).fetchone()
            if row is not None and row[1] == raw and not reparse:
                found = self._job(db.execute(f"SELECT {_COLS} FROM taskkb_jobs WHERE job=%s", (row[0],)).fetchone())
                if found is not None:
                    return found
            job_id = uuid.uuid4().hex
            db.execute("INSERT INTO taskkb_jobs (job, demo_id, task, content_hash, upload_hash, filename, replace, reparse,"
                       " state, created, updated) VALUES (%s, %s, %s, '', %s, %s, %s, %s, 'queued', %s, %s)",
                       (job_id, head.demo_id, head.task, raw, filename, bool(replace), bool(reparse), now, now))
            db.execute("INSERT INTO taskkb_payloads (job, data) VALUES (%s, %s)", (job_id, payload))
            found = self._job(db.execute(f"SELECT {_COLS} FROM taskkb_jobs WHERE job=%s", (job_id,)).fetchone())
            assert found is not None
            return found

        return self._tx(tx)

    def get(self, job_id: str) -> Job | None:
        """The job ``job_id``, or None."""
        with self._lock:
            return self._job(self._db.execute(f"SELECT {_COLS} FROM taskkb_jobs WHERE job=%s", (job_id,)).fetchone())

    def list(self, state: str | None = None, limit: int = 100) -> list[Job]:
        """Jobs in submission order (of ``state``), at most ``limit``."""
        with self._lock:
            if state is None:
                rows = self._db.execute(f"SELECT {_COLS} FROM taskkb_jobs ORDER BY seq LIMIT %s", (limit,)).fetchall()
            else:
                rows = self._db.execute(f"SELECT {_COLS} FROM taskkb_jobs WHERE state=%s ORDER BY seq LIMIT %s",
                                        (state, limit)).fetchall()
        return [j for j in map(self._job, rows) if j is not None]

    def depth(self) -> int:
        """Jobs queued or running."""
        with self._lock:
            row = self._db.execute("SELECT COUNT(*) FROM taskkb_jobs WHERE state IN ('queued','running')").fetchone()
        return int(row[0]) if row else 0

    def counts(self) -> dict[str, int]:
        """Jobs per state (every state, 0 included)."""
        with self._lock:
            rows = dict(self._db.execute("SELECT state, COUNT(*) FROM taskkb_jobs GROUP BY state").fetchall())
        return {s: int(rows.get(s, 0)) for s in STATES}

    def version(self) -> int:
        """The write counter: changes whenever any process wrote the store (for response caches)."""
        with self._lock:
            row = self._db.execute("SELECT version FROM taskkb_version WHERE id = 1").fetchone()
        return int(row[0]) if row else 0

    def bump_version(self) -> None:
        """Record a write made outside a job (a deletion, a SPARQL update, a Graph Store write)."""
        self._tx(self._bump)

    def forget(self, demo_id: str) -> None:
        """The demonstration was deleted: an upload of it is new again."""

        def tx(db: psycopg.Connection) -> None:
            db.execute("DELETE FROM taskkb_demos WHERE demo_id=%s", (demo_id,))
            self._bump(db)

        self._tx(tx)

    # -- the workers' side

    def claim(self) -> tuple[Job, bytes, str] | None:
        """Take the oldest claimable job (see :meth:`claim_many`)."""
        got = self.claim_many(1)
        return got[0] if got else None

    def claim_many(self, limit: int, max_bytes: int | None = None) -> list[tuple[Job, bytes, str]]:
        """Take up to ``limit`` queued jobs, oldest first, in one transaction (``FOR UPDATE SKIP LOCKED``).

        Jobs whose worker died (lease run out) are queued again first (failed after MAX_ATTEMPTS).
        A job waits while an older job of the same demo id is pending. The claims are this process's
        (``owner``) and its heartbeat keeps them.
        """
        self._requeue_expired()

        def tx(db: psycopg.Connection) -> list[tuple[Job, bytes, str]]:
            rows = db.execute(
                "SELECT j.job, j.filename, p.data FROM taskkb_jobs j JOIN taskkb_payloads p ON p.job = j.job"
                " WHERE j.state='queued' AND NOT EXISTS (SELECT 1 FROM taskkb_jobs e WHERE e.demo_id = j.demo_id"
                "   AND e.seq < j.seq AND e.state IN ('queued','running'))"
                " ORDER BY j.seq LIMIT %s FOR UPDATE OF j SKIP LOCKED", (max(0, limit),)).fetchall()
            out: list[tuple[Job, bytes, str]] = []
            total = 0
            now = time.time()
            for job_id, filename, data in rows:
                if out and max_bytes is not None and total + len(data) > max_bytes:
                    break
                db.execute("UPDATE taskkb_jobs SET state='running', attempts=attempts+1, updated=%s, owner=%s,"
                           " lease_until=now() + make_interval(secs => %s) WHERE job=%s",
                           (now, self.owner, self.lease, job_id))
                job = self._job(db.execute(f"SELECT {_COLS} FROM taskkb_jobs WHERE job=%s", (job_id,)).fetchone())
                assert job is not None
                out.append((job, bytes(data), filename))
                total += len(data)
            return out

        got = self._tx(tx)
        if got:
            self._start_heartbeat()
        return got

    def _requeue_expired(self) -> int:
        def tx(db: psycopg.Connection) -> int:
            now = time.time()
            db.execute("UPDATE taskkb_jobs SET state='failed', error=%s, updated=%s, owner=NULL"
                       " WHERE state='running' AND lease_until < now() AND attempts >= %s",
                       (f"gave up after {MAX_ATTEMPTS} attempts: its worker died each time", now, MAX_ATTEMPTS))
            cur = db.execute("UPDATE taskkb_jobs SET state='queued', updated=%s, owner=NULL, lease_until=NULL"
                             " WHERE state='running' AND lease_until < now()", (now,))
            return int(cur.rowcount or 0)

        return self._tx(tx)

    def _start_heartbeat(self) -> None:
        with self._lock:
            if self._beat is not None and self._beat.is_alive():
                return
            self._beat_stop.clear()
            self._beat = threading.Thread(target=self._heartbeat, name="taskkb-queue-heartbeat", daemon=True)
            self._beat.start()

    def _heartbeat(self) -> None:
        """Renew this process's leases every third of a lease, on a connection of its own."""
        try:
            db = psycopg.connect(self.dsn, autocommit=True)
        except psycopg.Error:
            return
        with db:
            while not self._beat_stop.wait(self.lease / 3):
                try:
                    db.execute("UPDATE taskkb_jobs SET lease_until = now() + make_interval(secs => %s)"
                               " WHERE state='running' AND owner=%s", (self.lease, self.owner))
                except psycopg.Error:
                    return  # the leases run out and other workers take the jobs: the safe side

    def complete(self, job_id: str) -> bool:
        """Mark a job this process holds done (see :meth:`finish`)."""
        return self.finish([(job_id, None)])[0]

    def fail(self, job_id: str, error: str) -> None:
        """Mark a job this process holds failed."""
        self.finish([(job_id, error)])

    def finish(self, outcomes: list[tuple[str, str | None]], hashes: Mapping[str, str] | None = None,
               problems: Mapping[str, JobProblem] | None = None) -> list[bool]:
        """Mark jobs done (error None) or failed, in one transaction; per job False if this process
        does not hold it running (the guard that makes completion happen once). ``hashes`` and
        ``problems`` as in :meth:`ingest.jobs.JobQueue.finish`."""

        def tx(db: psycopg.Connection) -> list[bool]:
            now = time.time()
            out = []
            for job_id, error in outcomes:
                if (digest := (hashes or {}).get(job_id)):
                    db.execute("UPDATE taskkb_jobs SET content_hash=%s WHERE job=%s AND state='running' AND owner=%s",
                               (digest, job_id, self.owner))
                if error is None:
                    cur = db.execute("UPDATE taskkb_jobs SET state='done', error=NULL, problem=NULL,"
                                     " completions=completions+1, updated=%s, owner=NULL, lease_until=NULL"
                                     " WHERE job=%s AND state='running' AND owner=%s"
                                     " RETURNING demo_id, content_hash, upload_hash", (now, job_id, self.owner))
                    row = cur.fetchone()
                    if row is not None:
                        db.execute("INSERT INTO taskkb_demos (demo_id, content_hash, job, upload_hash)"
                                   " VALUES (%s, %s, %s, %s) ON CONFLICT (demo_id) DO UPDATE SET"
                                   " content_hash = EXCLUDED.content_hash, job = EXCLUDED.job,"
                                   " upload_hash = EXCLUDED.upload_hash", (row[0], row[1], job_id, row[2] or None))
                    ok = row is not None
                else:
                    problem = (problems or {}).get(job_id)
                    cur = db.execute("UPDATE taskkb_jobs SET state='failed', error=%s, problem=%s, updated=%s,"
                                     " owner=NULL, lease_until=NULL WHERE job=%s AND state='running' AND owner=%s",
                                     (error, problem.model_dump_json() if problem else None, now, job_id, self.owner))
                    ok = (cur.rowcount or 0) == 1
                if ok:
                    db.execute("DELETE FROM taskkb_payloads WHERE job=%s", (job_id,))
                out.append(ok)
            if any(out):
                self._bump(db)
            return out

        return self._tx(tx)

    def release(self, job_ids: Collection[str]) -> int:
        """Put jobs this worker claimed back in the queue, ``attempts`` not counting the claim
        (see :meth:`ingest.jobs.JobQueue.release`); jobs held by other workers are left alone."""
        ids = list(job_ids)

        def tx(db: psycopg.Connection) -> int:
            cur = db.execute("UPDATE taskkb_jobs SET state='queued', attempts=GREATEST(attempts-1, 0), updated=%s,"
                             " owner=NULL, lease_until=NULL WHERE job = ANY(%s) AND state='running' AND owner=%s",
                             (time.time(), ids, self.owner))
            return int(cur.rowcount or 0)

        return self._tx(tx) if ids else 0

    def requeue_running(self) -> int:
        """Queue again the jobs this process held and those whose worker died (lease run out);
        jobs other live workers hold stay theirs."""

        def tx(db: psycopg.Connection) -> int:
            cur = db.execute("UPDATE taskkb_jobs SET state='queued', updated=%s, owner=NULL, lease_until=NULL"
                             " WHERE state='running' AND (owner=%s OR lease_until < now() OR owner IS NULL)",
                             (time.time(), self.owner))
            return int(cur.rowcount or 0)

        return self._tx(tx)

    @contextmanager
    def write_lock(self) -> Iterator[None]:
        """One store writer at a time across every worker process (a session advisory lock)."""
        with self._write_mutex:
            if self._lock_db is None:
                self._lock_db = psycopg.connect(self.dsn, autocommit=True)
            self._lock_db.execute("SELECT pg_advisory_lock(%s)", (_WRITE_LOCK,))
            try:
                yield
            finally:
                self._lock_db.execute("SELECT pg_advisory_unlock(%s)", (_WRITE_LOCK,))

    def close(self) -> None:
        """Stop the heartbeat and close the connections."""
        self._beat_stop.set()
        with self._lock:
            self._db.close()
            if self._lock_db is not None:
                self._lock_db.close()


def _safe(dsn: str) -> str:
    """A DSN without its password (for messages)."""
    import re

    return re.sub(r"(://[^:/@]+):[^@]*@", r"\1:***@", dsn)
