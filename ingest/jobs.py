"""Durable ingest jobs: an upload is looked at, then recorded in SQLite before it is acknowledged.

:meth:`JobQueue.submit` reads only the upload's header (:mod:`ingest.upload_header`: format, demo id,
task, declared counts) and hashes its bytes; the one full decode and validation runs in a parser
process of the worker (:mod:`ingest.worker`), whose error a failed job carries (``problem``: status,
where, reason). The queue is one SQLite file (WAL, ``synchronous=FULL``: every commit is fsync'd before
:meth:`JobQueue.submit` returns), so an accepted job survives a crash of the service. Tables:

- ``jobs``: one row per accepted upload, states ``queued`` -> ``running`` -> ``done`` | ``failed``,
  taken in submission order (``seq``); ``completions`` counts transitions to done (the kill test
  checks it is 1) and ``attempts`` how often a worker took the job; a running job's ``owner`` is the
  queue handle that claimed it, alive while its lock file is locked (:mod:`ingest.job_owners`), so a
  start-up re-queues only the jobs of processes that are gone (:meth:`JobQueue.requeue_running`);
- ``payloads``: the upload bytes of jobs not yet done (dropped on completion);
- ``demos``: demo id -> content hash (and upload hash) of every demonstration a job has put into
  the store.

Dedup, exactly once: an upload whose bytes (``upload_hash``, sha256 of the raw upload) equal those of
what its demo id holds or will hold is answered with that job at submit. Other bytes become a job,
and the writer compares the parsed content (``content_hash``, :func:`ingest.formats.content_hash`,
the hash the store records) with the stored one: the same content (the same recording as JSON and
as ``.npz``, re-indented JSON) is done without a write; other content is a :class:`Conflict` (the
job fails with status 409) unless ``replace`` is asked for.

Each queued upload is also kept in a payload spool beside the file (:mod:`ingest.job_spool`), so a
deleted or damaged database loses no accepted upload (:mod:`ingest.job_repair` re-queues them).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable, Collection, Iterator, Mapping
from contextlib import contextmanager
from typing import Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field

from ingest.formats import DEFAULT_MAX_BYTES
from ingest.input_limits import InputLimits
from ingest.job_owners import OwnerLock, new_owner, owner_alive, owners_dir, share_queue, sweep
from ingest.job_spool import PayloadSpool, default_spool_dir
from ingest.upload_header import read_header

JobState = Literal["queued", "running", "done", "failed"]
STATES: tuple[str, ...] = ("queued", "running", "done", "failed")
#: A job whose claiming process died this often (killed mid-job, each time) is failed instead of
#: re-queued: an upload that takes its whole worker down must not do so forever (the PostgreSQL
#: queue's ``MAX_ATTEMPTS``, the same number).
MAX_TAKES = 5
_T = TypeVar("_T")


def upload_hash(payload: bytes) -> str:
    """sha256 of an upload's bytes (hashlib lets other threads run meanwhile).

    >>> upload_hash(b"{}")[:12]
    '44136fa355b3'
    """
    return hashlib.sha256(payload).hexdigest()


class Conflict(Exception):
    """The demo id exists with different content and replace was not asked for (HTTP 409).

    Parameters
    ----------
    demo_id : str
        The demonstration.
    existing_hash : str
        The content hash the demo id holds (or will hold once the queue drains).
    new_hash : str
        The content hash of the refused upload.
    """

    def __init__(self, demo_id: str, existing_hash: str, new_hash: str):
        self.demo_id = demo_id
        self.existing_hash = existing_hash
        self.new_hash = new_hash
        super().__init__(f"demonstration {demo_id!r} exists with different content; ask for replace to overwrite it")


class JobProblem(BaseModel):
    """Why a job failed, as the synchronous answer would have said it (``?wait=true`` answers it)."""

    status: int = Field(description="the HTTP status of the failure: 422 invalid upload, 409 conflict")
    where: str | None = Field(None, description="the field or JSON path at fault")
    reason: str | None = Field(None, description="the reason for `where`")


class Job(BaseModel):
    """One ingest job, as the API reports it."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "job": "9f1c2e0a4b7d4e21a3c5d6e7f8091a2b", "demo_id": "lack-example-101-00", "task": "ikea_lack",
        "state": "done", "error": None, "created": 1718000000.0, "updated": 1718000001.5,
        "content_hash": "3b4f...", "upload_hash": "9a1c...", "replace": False,
    }]})

    job: str = Field(description="job id")
    demo_id: str
    task: str
    state: JobState
    error: str | None = Field(None, description="why the job failed")
    problem: JobProblem | None = Field(None, description="a failed job: the status, field and reason of its error")
    created: float = Field(description="unix time the job was accepted")
    updated: float = Field(description="unix time of the last state change")
    content_hash: str = Field(description="sha256 of the demonstration's canonical content (what the store "
                              "records); empty until the worker has parsed the upload")
    upload_hash: str = Field("", description="sha256 of the upload's bytes")
    replace: bool = False
    attempts: int = Field(0, description="how often a worker took the job")
    completions: int = Field(0, description="transitions to done (1 for a done job)")
    reparse: bool = Field(False, description="a re-parse of the demonstration's kept recording with its task's "
                          "current parser settings (POST /tasks/{task}/reparse)")


_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  job TEXT UNIQUE NOT NULL,
  demo_id TEXT NOT NULL,
  task TEXT NOT NULL,
  content_hash TEXT NOT NULL,
  filename TEXT NOT NULL DEFAULT '',
  replace INTEGER NOT NULL DEFAULT 0,
  state TEXT NOT NULL,
  error TEXT,
  created REAL NOT NULL,
  updated REAL NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0,
  completions INTEGER NOT NULL DEFAULT 0,
  owner TEXT
);
CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, seq);
CREATE INDEX IF NOT EXISTS jobs_demo ON jobs(demo_id, seq);
CREATE TABLE IF NOT EXISTS payloads (job TEXT PRIMARY KEY, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS demos (demo_id TEXT PRIMARY KEY, content_hash TEXT NOT NULL, job TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS version (id INTEGER PRIMARY KEY, n INTEGER NOT NULL);
"""

_COLS = ("job, demo_id, task, state, error, created, updated, content_hash, replace, attempts, completions, reparse,"
         " upload_hash, problem")
_NAMES = [c.strip() for c in _COLS.split(",")]


def _count_write(db: sqlite3.Connection) -> None:
    """One more on the store's write counter (:meth:`JobQueue.version`), inside ``db``'s transaction."""
    db.execute("INSERT INTO version (id, n) VALUES (1, 1) ON CONFLICT(id) DO UPDATE SET n = n + 1")


class JobQueue:
    """The durable job table. Thread-safe; several processes may open the same file.

    Parameters
    ----------
    db_path : str
        The SQLite file (created with its folder if missing).
    spool_dir : str, optional
        Where each queued upload is kept outside the database (:class:`ingest.job_spool.PayloadSpool`;
        default ``<stem>-payloads`` beside the file).
    """

    def __init__(self, db_path: str, spool_dir: str | None = None):
        self.path = db_path
        self.spool = PayloadSpool(spool_dir or default_spool_dir(db_path))
        self.startup_findings: list[str] = []  #: what the start-up repair found (:func:`ingest.job_repair.open_checked`)
        os.makedirs(os.path.dirname(os.path.abspath(db_path)), exist_ok=True)
        self._lock = threading.RLock()
        self._writer = threading.Lock()  # write_lock's in-process half
        self._db = sqlite3.connect(db_path, timeout=30.0, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.execute("PRAGMA busy_timeout=30000")
        self.owner = new_owner()  #: what this handle's claims carry (:mod:`ingest.job_owners`)
        self._owners = owners_dir(db_path)
        self._owner_lock: OwnerLock | None = None  # taken at the first claim
        self._users: int | None = share_queue(db_path)  # "open here" (the start-up checks ask)
        with self._lock:
            if not self._current(self._db):  # a read only when up to date (it opens on a read-only disk)
                self._tx(self._migrate)  # one transaction: two processes opening an old file do not both alter it
        # version()'s own connection and lock: a lookup checking its cached answer never waits for a
        # write of this process (the writer's commit, fsync'd, holds ``_lock`` meanwhile)
        self._version_lock = threading.Lock()
        self._version_db = sqlite3.connect(db_path, timeout=30.0, isolation_level=None, check_same_thread=False)
        self._seen: tuple[int, int] | None = None  # (data_version, write counter) last read

    @staticmethod
    def _current(db: sqlite3.Connection) -> bool:
        """Whether the database has every table, index and column of this version."""
        have = {name for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'index')")}
        if not {"jobs", "payloads", "demos", "version", "jobs_state", "jobs_demo"} <= have:
            return False
        cols = {row[1] for row in db.execute("PRAGMA table_info(jobs)")}
        return ({"reparse", "upload_hash", "problem", "owner"} <= cols
                and "upload_hash" in {row[1] for row in db.execute("PRAGMA table_info(demos)")})

    @staticmethod
    def _migrate(db: sqlite3.Connection) -> None:
        """Create the tables, or bring those of an older job database up to date, in place."""
        for statement in _SCHEMA.split(";"):
            if statement.strip():
                db.execute(statement)
        cols = {row[1] for row in db.execute("PRAGMA table_info(jobs)")}
        if "reparse" not in cols:  # a job table made before re-parsing existed
            db.execute("ALTER TABLE jobs ADD COLUMN reparse INTEGER NOT NULL DEFAULT 0")
        if "upload_hash" not in cols:  # ... before uploads were parsed in the worker only
            db.execute("ALTER TABLE jobs ADD COLUMN upload_hash TEXT NOT NULL DEFAULT ''")
            db.execute("ALTER TABLE jobs ADD COLUMN problem TEXT")
        if "owner" not in cols:  # ... before claims recorded who holds them (its running jobs: owner gone)
            db.execute("ALTER TABLE jobs ADD COLUMN owner TEXT")
        if "upload_hash" not in {row[1] for row in db.execute("PRAGMA table_info(demos)")}:
            db.execute("ALTER TABLE demos ADD COLUMN upload_hash TEXT")

    # -- helpers ----------------------------------------------------------------------------

    def _tx(self, fn: Callable[[sqlite3.Connection], _T]) -> _T:
        """``fn`` in one IMMEDIATE transaction: a writer at a time, committed (fsync'd) on return
        (also the start-up repair's, :mod:`ingest.job_repair`)."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                out = fn(self._db)
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")
            return out

    @staticmethod
    def _job_from_row(row: tuple | None) -> Job | None:
        """The :class:`Job` of a ``SELECT {_COLS}`` row (None for no row)."""
        if row is None:
            return None
        fields = dict(zip(_NAMES, row, strict=True))
        fields["problem"] = json.loads(fields["problem"]) if fields["problem"] else None
        return Job(**fields)

    # -- the API ----------------------------------------------------------------------------

    def submit(self, payload: bytes, filename: str = "", replace: bool = False,
               max_bytes: int = DEFAULT_MAX_BYTES, reparse: bool = False, caps: InputLimits | None = None) -> Job:
        """Look at an upload's header and record it as a queued job (durable when this returns).

        Only the header is read here (:func:`ingest.upload_header.read_header`); the worker decodes
        and validates the upload, and a job whose upload is invalid fails with the error (``problem``).

        Parameters
        ----------
        payload : bytes
            The upload (JSON, or ``.npz`` tracks).
        filename : str, optional
            Its file name (kept for the parser: ``.npz`` selects the npz reader).
        replace : bool, optional
            Overwrite other content under the same demo id.
        max_bytes : int, optional
            Largest upload accepted.
        reparse : bool, optional
            Parse again what the demo id holds (its kept recording): a new job that replaces the
            demonstration even when the content is the same.
        caps : InputLimits, optional
            What one upload may hold (the header's declared counts are checked here).

        Returns
        -------
        Job
            The new queued job; for the same bytes as what the demo id holds (or will hold), the job
            that already holds it (done, or still queued / running).

        Raises
        ------
        ingest.formats.FormatError
            The header is plainly bad (nothing recorded).
        """
        head = read_header(payload, filename=filename, max_bytes=max_bytes, caps=caps)
        raw = upload_hash(payload)
        now = time.time()
        replace = replace or reparse

        def tx(db: sqlite3.Connection) -> Job:
            expected = self._expected_upload(db, head.demo_id, replace)
            if expected is not None and expected[1] == raw and not reparse:
                found = self._job_from_row(db.execute(f"SELECT {_COLS} FROM jobs WHERE job=?", (expected[0],)).fetchone())
                if found is not None:
                    return found
            job_id = uuid.uuid4().hex
            db.execute(
                "INSERT INTO jobs (job, demo_id, task, content_hash, upload_hash, filename, replace, reparse, state,"
                " created, updated) VALUES (?, ?, ?, '', ?, ?, ?, ?, 'queued', ?, ?)",
                (job_id, head.demo_id, head.task, raw, filename, int(replace), int(reparse), now, now),
            )
            db.execute("INSERT INTO payloads (job, data) VALUES (?, ?)", (job_id, sqlite3.Binary(payload)))
            found = self._job_from_row(db.execute(f"SELECT {_COLS} FROM jobs WHERE job=?", (job_id,)).fetchone())
            assert found is not None
            spooled.append(job_id)
            self.spool.put({**found.model_dump(), "filename": filename}, payload)  # before the commit: never acked unspooled
            return found

        spooled: list[str] = []
        try:
            return self._tx(tx)
        except BaseException:
            self.spool.discard(spooled)  # rolled back: its copy goes too
            raise

    @staticmethod
    def _expected_upload(db: sqlite3.Connection, demo_id: str, replace: bool) -> tuple[str, str | None] | None:
        """(job, upload hash) of what the demo id will hold once the queue drains: the latest pending
        job, else the stored demonstration's (None for one stored before uploads were hashed). A
        pending job that does not replace does not stand for a ``replace`` upload (it may yet fail
        as a conflict)."""
        row = db.execute(
            "SELECT job, upload_hash, replace FROM jobs WHERE demo_id=? AND state IN ('queued','running')"
            " ORDER BY seq DESC LIMIT 1", (demo_id,),
        ).fetchone()
        if row is not None and replace and not row[2]:
            return None
        if row is None:
            row = db.execute("SELECT job, upload_hash FROM demos WHERE demo_id=?", (demo_id,)).fetchone()
        return (row[0], row[1] or None) if row else None

    def get(self, job_id: str) -> Job | None:
        """The job ``job_id``, or None if there is none."""
        with self._lock:
            return self._job_from_row(self._db.execute(f"SELECT {_COLS} FROM jobs WHERE job=?", (job_id,)).fetchone())

    def list(self, state: str | None = None, limit: int = 100) -> list[Job]:
        """Jobs in submission order.

        Parameters
        ----------
        state : str, optional
            Only jobs in this state (one of :data:`STATES`).
        limit : int, optional
            At most this many.

        Returns
        -------
        list of Job
            The oldest ``limit`` jobs (of ``state``).
        """
        with self._lock:
            if state is None:
                rows = self._db.execute(f"SELECT {_COLS} FROM jobs ORDER BY seq LIMIT ?", (limit,)).fetchall()
            else:
                rows = self._db.execute(f"SELECT {_COLS} FROM jobs WHERE state=? ORDER BY seq LIMIT ?",
                                        (state, limit)).fetchall()
        return [j for j in map(self._job_from_row, rows) if j is not None]

    def depth(self) -> int:
        """Jobs not finished yet (queued or running)."""
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM jobs WHERE state IN ('queued','running')").fetchone()[0])

    def counts(self) -> dict[str, int]:
        """How many jobs are in each state (every state of :data:`STATES`, 0 included)."""
        with self._lock:
            rows = dict(self._db.execute("SELECT state, COUNT(*) FROM jobs GROUP BY state").fetchall())
        return {s: int(rows.get(s, 0)) for s in STATES}

    # -- the worker's side ------------------------------------------------------------------

    def claim(self) -> tuple[Job, bytes, str] | None:
        """Take the oldest queued job (see :meth:`claim_many`).

        Returns
        -------
        tuple of (Job, bytes, str) or None
            The job (now running), its payload and file name; None when nothing is queued.
        """
        got = self.claim_many(1)
        return got[0] if got else None

    def claim_many(self, limit: int, max_bytes: int | None = None) -> list[tuple[Job, bytes, str]]:
        """Take up to ``limit`` queued jobs, oldest first, in ONE transaction (one fsync).

        Parameters
        ----------
        limit : int
            Most jobs to take.
        max_bytes : int, optional
            Stop taking more once the payloads reach this many bytes (the first job is always taken).

        Returns
        -------
        list of (Job, bytes, str)
            Each job taken (now running, ``attempts`` counted, ``owner`` this handle's) with its payload
            and file name.

        Notes
        -----
        Jobs of owners that died since (a ``kill -9``-ed worker on the same file) are put back first,
        in the same transaction, so a live worker takes them over without a restart (one ``flock``
        test per distinct owner of a running job).
        """
        self._hold_owner()

        def tx(db: sqlite3.Connection) -> list[tuple[Job, bytes, str]]:
            del spent[:]  # a retried transaction starts over
            self._requeue_gone(db, mine=False, spent=spent)
            out: list[tuple[Job, bytes, str]] = []
            total = 0
            now = time.time()
            ids = db.execute("SELECT job FROM jobs WHERE state='queued' ORDER BY seq LIMIT ?", (max(0, limit),)).fetchall()
            for (job_id,) in ids:
                payload = db.execute("SELECT data FROM payloads WHERE job=?", (job_id,)).fetchone()
                assert payload is not None
                size = len(payload[0])
                if out and max_bytes is not None and total + size > max_bytes:
                    break
                db.execute("UPDATE jobs SET state='running', attempts=attempts+1, updated=?, owner=? WHERE job=?",
                           (now, self.owner, job_id))
                job = self._job_from_row(db.execute(f"SELECT {_COLS} FROM jobs WHERE job=?", (job_id,)).fetchone())
                filename = db.execute("SELECT filename FROM jobs WHERE job=?", (job_id,)).fetchone()[0]
                assert job is not None
                out.append((job, bytes(payload[0]), filename))
                total += size
            return out

        spent: list[str] = []
        got = self._tx(tx)
        self.spool.discard(spent)
        return got

    def complete(self, job_id: str) -> bool:
        """Mark a running job done and record its demonstration (see :meth:`finish`).

        Returns
        -------
        bool
            False if it was not running.
        """
        return self.finish([(job_id, None)])[0]

    def fail(self, job_id: str, error: str, problem: JobProblem | None = None) -> None:
        """Mark a running job failed with ``error`` (see :meth:`finish`)."""
        self.finish([(job_id, error)], problems={job_id: problem} if problem else None)

    def finish(self, outcomes: list[tuple[str, str | None]], hashes: Mapping[str, str] | None = None,
               problems: Mapping[str, JobProblem] | None = None) -> list[bool]:
        """Mark running jobs done or failed, in the order given, in ONE transaction (one fsync).

        A done job records its demonstration (demo id -> content hash, upload hash); each finished
        job's payload is dropped.

        Parameters
        ----------
        outcomes : list of (str, str or None)
            Job id and error: None for done, the error message for failed.
        hashes : mapping of str to str, optional
            Job id -> the content hash the worker parsed (recorded on the job and its demonstration).
        problems : mapping of str to JobProblem, optional
            Job id -> the status, field and reason of a failed job's error.

        Returns
        -------
        list of bool
            Per job: False if it was not running with this handle as its owner (the guard that makes
            completion happen once: a job put back and taken by another process is theirs to finish).
        """

        def tx(db: sqlite3.Connection) -> list[bool]:
            now = time.time()
            out = []
            for job_id, error in outcomes:
                if (hashes or {}).get(job_id):
                    db.execute("UPDATE jobs SET content_hash=? WHERE job=? AND state='running' AND owner=?",
                               (hashes[job_id], job_id, self.owner))  # type: ignore[index]
                if error is None:
                    cur = db.execute(
                        "UPDATE jobs SET state='done', error=NULL, problem=NULL, completions=completions+1, updated=?,"
                        " owner=NULL WHERE job=? AND state='running' AND owner=?", (now, job_id, self.owner))
                    ok = cur.rowcount == 1
                    if ok:
                        demo_id, digest, raw = db.execute("SELECT demo_id, content_hash, upload_hash FROM jobs WHERE job=?",
                                                          (job_id,)).fetchone()
                        db.execute("INSERT OR REPLACE INTO demos (demo_id, content_hash, job, upload_hash)"
                                   " VALUES (?, ?, ?, ?)", (demo_id, digest, job_id, raw or None))
                else:
                    problem = (problems or {}).get(job_id)
                    cur = db.execute("UPDATE jobs SET state='failed', error=?, problem=?, updated=?, owner=NULL"
                                     " WHERE job=? AND state='running' AND owner=?",
                                     (error, problem.model_dump_json() if problem else None, now, job_id,
                                      self.owner))
                    ok = cur.rowcount == 1
                if ok:
                    db.execute("DELETE FROM payloads WHERE job=?", (job_id,))
                out.append(ok)
            if any(ok and error is None for ok, (_, error) in zip(out, outcomes, strict=True)):
                _count_write(db)  # the jobs that read done were written: the store changed
            return out

        done = self._tx(tx)
        self.spool.discard([job_id for (job_id, _), ok in zip(outcomes, done, strict=True) if ok])
        return done

    def requeue_running(self) -> int:
        """Put back in the queue the ``running`` jobs whose owner is gone (their order is kept): this
        handle's own, those of processes that died (their lock file is unlocked,
        :mod:`ingest.job_owners`), and those claimed before owners were recorded. Jobs another live
        process holds (a second ``taskkb worker``, an API process on the same file) stay theirs.

        Returns
        -------
        int
            How many jobs were re-queued.

        Notes
        -----
        One transaction; one ``flock`` test per distinct owner of a running job, O(running jobs).
        The lock files of the owners found gone are removed.
        """
        spent: list[str] = []
        n = int(self._tx(lambda db: self._requeue_gone(db, mine=True, spent=spent)))
        self.spool.discard(spent)
        sweep(self._owners, keep=self.owner)
        return n

    def _requeue_gone(self, db: sqlite3.Connection, mine: bool, spent: list[str]) -> int:
        """Inside a transaction: the running jobs of owners that are gone back to ``queued``; with
        ``mine`` also this handle's own and those claimed before owners were recorded (no owner). A
        job of a dead owner taken :data:`MAX_TAKES` times is failed instead (its payload dropped, its id
        added to ``spent``: the caller drops its spool file once the transaction is committed)."""
        owners = [o for (o,) in db.execute("SELECT DISTINCT owner FROM jobs WHERE state='running'")]
        gone = [o for o in owners if (mine and (o is None or o == self.owner))
                or (o is not None and o != self.owner and not owner_alive(self._owners, o))]
        now = time.time()
        for o in gone:
            if o == self.owner:  # this process is alive: its worker decides (a crashed parser, a full disk)
                continue
            jobs = [j for (j,) in db.execute("SELECT job FROM jobs WHERE state='running' AND owner IS ? AND attempts >= ?",
                                               (o, MAX_TAKES))]
            for job in jobs:
                db.execute("UPDATE jobs SET state='failed', error=?, owner=NULL, updated=? WHERE job=?",
                           (f"gave up after {MAX_TAKES} attempts: the process working on it died each time", now, job))
                db.execute("DELETE FROM payloads WHERE job=?", (job,))
            spent.extend(jobs)
        return sum(db.execute("UPDATE jobs SET state='queued', owner=NULL, updated=? WHERE state='running'"
                              " AND owner IS ?", (now, o)).rowcount for o in gone)

    def _hold_owner(self) -> None:
        """Take this handle's owner lock (once): its claims are seen alive while this process runs."""
        with self._lock:
            if self._owner_lock is None:
                self._owner_lock = OwnerLock(self._owners, self.owner)

    def release(self, job_ids: Collection[str]) -> int:
        """Put jobs this worker claimed back in the queue without holding the claim against them:
        ``attempts`` goes back down (a write the disk refused is not the job's fault, and
        ``MAX_ATTEMPTS`` counts crashes of the parser).

        Parameters
        ----------
        job_ids : collection of str
            Jobs this handle claimed (``running``); others (another process's) are left as they are.

        Returns
        -------
        int
            How many jobs were put back.
        """
        ids = list(job_ids)
        now = time.time()
        return int(self._tx(lambda db: sum(db.execute(
            "UPDATE jobs SET state='queued', attempts=MAX(attempts-1, 0), updated=?, owner=NULL"
            " WHERE job=? AND state='running' AND owner=?", (now, j, self.owner)).rowcount for j in ids)))

    def forget(self, demo_id: str) -> None:
        """The demonstration was deleted: an upload of it is new again."""
        self._tx(lambda db: db.execute("DELETE FROM demos WHERE demo_id=?", (demo_id,)))

    # -- several processes on one host (``taskkb worker``), and their response caches ------------

    def version(self) -> int:
        """The store's write counter: what changes whenever a process wrote the store through this
        queue (a finished job that wrote, in :meth:`finish`'s transaction, or a write recorded by
        :meth:`bump_version`), and only then: an accepted upload, a claim or a failed job leave it, so
        a response cache keeps its answers over them (each change makes every reader recompute).

        O(1), whatever the number of jobs: SQLite's ``data_version`` of a connection of its own (it
        changes whenever another connection, this handle's writes included, in any process, commits)
        is read first, and the counter only when that moved. It never waits for a write of this
        handle (its own connection and lock: a commit's fsync holds the other).

        Returns
        -------
        int
            Equal to an earlier value only if the store was not written through the queue in between;
            one more per recorded write.
        """
        with self._version_lock:  # reads only: it answers on a read-only disk
            data_version = int(self._version_db.execute("PRAGMA data_version").fetchone()[0])
            if self._seen is None or self._seen[0] != data_version:
                row = self._version_db.execute("SELECT n FROM version WHERE id=1").fetchone()
                self._seen = (data_version, int(row[0]) if row else 0)
            return self._seen[1]

    def bump_version(self) -> None:
        """Record a write made outside a job (a deletion, a SPARQL update, a Graph Store write)."""
        self._tx(_count_write)

    @contextmanager
    def write_lock(self) -> Iterator[None]:
        """One store writer at a time across the processes of this host (``flock`` beside the file)."""
        with self._writer, open(self.path + ".writer.lock", "a+b") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def integrity(self) -> str | None:
        """What ``PRAGMA quick_check`` found wrong with the job database, or None when it is sound
        (checked at start-up: a damaged table is reported, not silently trusted)."""
        with self._lock:
            rows = [str(r[0]) for r in self._db.execute("PRAGMA quick_check").fetchall()]
        return None if rows == ["ok"] else "; ".join(rows[:5])

    def dedup_records(self) -> dict[str, str]:
        """demo id -> content hash of every demonstration the queue believes stored (what makes a
        re-upload of the same content "done" without writing it)."""
        with self._lock:
            return {str(d): str(h) for d, h in self._db.execute("SELECT demo_id, content_hash FROM demos")}

    def close(self) -> None:
        """Checkpoint the write-ahead log into the database, close the connection and give up the
        owner lock (a clean stop leaves one self-contained file and no lock file)."""
        with self._version_lock:
            self._version_db.close()
        with self._lock:
            try:
                self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            except sqlite3.Error:  # another process still reading: its last close checkpoints
                pass
            self._db.close()
            if self._owner_lock is not None:  # after the close: its jobs are seen gone only once it is
                self._owner_lock.release()
                self._owner_lock = None
            if self._users is not None:
                os.close(self._users)
                self._users = None
