"""Start-up checks and repair of the SQLite job database: nothing accepted is dropped silently.

:func:`open_checked` opens :class:`ingest.jobs.JobQueue` after three checks, each reported (the log
and the returned findings, which ``/health`` lists) and repaired where it can be:

1. **the write-ahead log** (``jobs.sqlite-wal``) is read frame by frame before SQLite replays it
   (:func:`wal_frames`): bytes after the last whole frame, or a header that is not one, are garbage
   SQLite ignores; committed transactions after a damaged frame are dropped by SQLite's replay, and
   are counted by comparing the frames of the log's own generation with what SQLite accepted;
2. **the database file**: a file SQLite cannot open (zeroed, overwritten) or one ``PRAGMA quick_check``
   finds damaged (truncated) is moved aside to ``jobs.sqlite.damaged-<UTC time>`` (with its log, kept
   for forensics), a fresh database is built, and every row that still reads from the damaged copy is
   salvaged into it (:func:`salvage`);
3. **the payload spool** (:mod:`ingest.job_spool`, one file per queued upload): a spooled job the
   database does not hold (deleted, zeroed, rows lost with the log) is queued again, a queued job that
   lost its payload row gets it back, a finished job's leftover file is removed (:func:`reconcile`).

What cannot be recovered (a queued job whose upload is in neither place) is failed with a reason
rather than left to crash the writer, and reported.

Several processes may open one file at once (``taskkb serve --workers N``, ``taskkb worker`` beside an
API process): the checks run under an exclusive ``flock`` on ``<db>.repair.lock``
(:func:`repair_lock`), so one process repairs while the others wait, then open the repaired database
(their own checks find it sound). Without it two processes both moved a damaged file aside, and one
moved the other's freshly salvaged database aside as well.
"""

from __future__ import annotations

import fcntl
import logging
import os
import shutil
import sqlite3
import struct
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from ingest.job_owners import queue_in_use
from ingest.job_spool import SpoolError
from ingest.jobs import JobQueue

__all__ = ["open_checked", "repair_lock", "wal_frames", "WalScan", "salvage", "reconcile"]

log = logging.getLogger("taskkb.ingest")

_WAL_MAGIC = (0x377F0682, 0x377F0683)
_WAL_HEADER = 32
_FRAME_HEADER = 24


@dataclass(frozen=True)
class WalScan:
    """What :func:`wal_frames` read from a write-ahead log.

    Attributes
    ----------
    size : int
        Bytes in the file.
    valid_header : bool
        Whether the file starts with a WAL header (SQLite ignores the whole file otherwise).
    frames : int
        Whole frames after the header.
    trailing : int
        Bytes after the last whole frame (garbage: SQLite never writes a partial frame it keeps).
    commits : tuple of int
        Index (0-based) of every commit frame of the header's generation (same salts), in order.
    """

    size: int
    valid_header: bool
    frames: int
    trailing: int
    commits: tuple[int, ...]


def wal_frames(path: str) -> WalScan | None:
    """Read a SQLite write-ahead log's frame headers (no checksums: SQLite checks those on replay).

    Parameters
    ----------
    path : str
        The ``-wal`` file.

    Returns
    -------
    WalScan or None
        None when there is no file or it is empty.

    Notes
    -----
    The format is SQLite's (https://www.sqlite.org/fileformat2.html#walformat): a 32-byte header
    (magic, version, page size, checkpoint sequence, two salts, checksum), then frames of a 24-byte
    header (page number, database size for a commit frame else 0, the two salts, checksum) and one
    page. Frames with other salts are left from an earlier generation of the log and are ignored by
    SQLite, as are frames after the first bad checksum. O(frames) reads of 24 bytes.

    Examples
    --------
    >>> import sqlite3, tempfile, os
    >>> d = tempfile.mkdtemp(); db = os.path.join(d, "x.sqlite")
    >>> con = sqlite3.connect(db, isolation_level=None); _ = con.execute("PRAGMA journal_mode=WAL")
    >>> _ = con.execute("CREATE TABLE t (x)"); _ = con.execute("INSERT INTO t VALUES (1)")
    >>> scan = wal_frames(db + "-wal")
    >>> scan.valid_header, scan.trailing, len(scan.commits) >= 1
    (True, 0, True)
    >>> con.close()
    """
    try:
        size = os.path.getsize(path)
    except FileNotFoundError:
        return None
    if size == 0:
        return None
    with open(path, "rb") as f:
        head = f.read(_WAL_HEADER)
        if len(head) < _WAL_HEADER:
            return WalScan(size, False, 0, size, ())
        magic, _version, page, _seq, salt1, salt2 = struct.unpack(">6I", head[:24])
        if magic not in _WAL_MAGIC or page < 512 or page > 65536 or page & (page - 1):
            return WalScan(size, False, 0, size, ())
        frame = _FRAME_HEADER + page
        frames, trailing = divmod(size - _WAL_HEADER, frame)
        commits = []
        for i in range(frames):
            f.seek(_WAL_HEADER + i * frame)
            _pgno, commit, s1, s2 = struct.unpack(">4I", f.read(16))
            if (s1, s2) == (salt1, salt2) and commit:
                commits.append(i)
    return WalScan(size, True, frames, trailing, tuple(commits))


def _wal_findings(scan: WalScan | None, accepted_frames: int) -> list[str]:
    """What a WAL scan and SQLite's count of the frames it replayed say was ignored or dropped."""
    if scan is None:
        return []
    out = []
    if not scan.valid_header:
        out.append(f"the job database's write-ahead log had no valid header: its {scan.size} bytes were ignored")
        return out
    if scan.trailing:
        out.append(f"the job database's write-ahead log had {scan.trailing} bytes of garbage after its last frame "
                   "(ignored; the committed transactions before it were kept)")
    dropped = [i for i in scan.commits if i >= accepted_frames]
    if dropped:
        out.append(f"the job database's write-ahead log was damaged at frame {accepted_frames}: {len(dropped)} committed "
                   "transaction(s) after it could not be read and were dropped by SQLite (queued uploads among them "
                   "come back from the payload spool; finished jobs in them are gone from the job history)")
    return out


def _move_aside(db_path: str) -> str:
    """Rename the database and its ``-wal``/``-shm`` to ``<db>.damaged-<UTC time>[-wal|-shm]``."""
    aside = f"{db_path}.damaged-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
    n = 1
    while os.path.exists(aside):
        n += 1
        aside = f"{db_path}.damaged-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}-{n}"
    for ext in ("-wal", "-shm", ""):  # the database last: a crash between leaves the log beside the copy
        if os.path.exists(db_path + ext):
            os.replace(db_path + ext, aside + ext)
    return aside


def _read_rows(con: sqlite3.Connection, table: str) -> tuple[list[str], list[tuple], str | None]:
    """Columns and every row of ``table`` that reads back, and the error that stopped the read."""
    try:
        cur = con.execute(f"SELECT * FROM {table}")  # noqa: S608 - a fixed table name of ours
    except sqlite3.DatabaseError as exc:
        return [], [], str(exc)
    cols = [c[0] for c in cur.description]
    rows: list[tuple] = []
    try:
        while batch := cur.fetchmany(256):
            rows.extend(batch)
    except sqlite3.DatabaseError as exc:
        return cols, rows, str(exc)
    return cols, rows, None


def salvage(damaged: str, queue: JobQueue) -> tuple[dict[str, int], list[str]]:
    """Copy every row of a damaged job database that still reads into ``queue`` (a fresh one).

    Parameters
    ----------
    damaged : str
        The damaged database (its ``-wal`` beside it is replayed, on a copy: the file is kept as found).
    queue : JobQueue
        The fresh queue that takes the rows.

    Returns
    -------
    (dict, list of str)
        Rows salvaged per table (``jobs``, ``payloads``, ``demos``), and why a table stopped reading.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with open(os.path.join(d, "zeroed.sqlite"), "wb") as f: _ = f.write(bytes(8192))
    >>> fresh = JobQueue(os.path.join(d, "jobs.sqlite"))
    >>> counts, errors = salvage(os.path.join(d, "zeroed.sqlite"), fresh)
    >>> counts, errors
    ({'jobs': 0, 'payloads': 0, 'demos': 0}, ['file is not a database'])
    """
    counts = {"jobs": 0, "payloads": 0, "demos": 0}
    errors: list[str] = []
    with tempfile.TemporaryDirectory(prefix="taskkb-salvage-") as tmp:
        copy = os.path.join(tmp, "copy.sqlite")
        shutil.copyfile(damaged, copy)
        if os.path.exists(damaged + "-wal"):
            shutil.copyfile(damaged + "-wal", copy + "-wal")
        con = sqlite3.connect(copy, isolation_level=None)
        try:
            tables: dict[str, tuple[list[str], list[tuple]]] = {}
            for table in counts:
                cols, rows, error = _read_rows(con, table)
                if error and error not in errors:
                    errors.append(error)
                tables[table] = (cols, rows)
        finally:
            con.close()

    def tx(db: sqlite3.Connection) -> None:
        for table, (cols, rows) in tables.items():
            have = [r[1] for r in db.execute(f"PRAGMA table_info({table})")]
            keep = [i for i, c in enumerate(cols) if c in have and c != "seq"]
            if not keep:
                continue
            names = ", ".join(cols[i] for i in keep)
            marks = ", ".join("?" * len(keep))
            for row in rows:
                cur = db.execute(f"INSERT OR IGNORE INTO {table} ({names}) VALUES ({marks})",  # noqa: S608
                                 [row[i] for i in keep])
                counts[table] += cur.rowcount

    queue._tx(tx)
    return counts, errors


def reconcile(queue: JobQueue) -> list[str]:
    """Make the job table and its payload spool agree (see the module's point 3).

    Parameters
    ----------
    queue : JobQueue
        The queue (its ``spool``).

    Returns
    -------
    list of str
        What was repaired or lost (empty when they agreed; a queued job spooled for the first time, as
        after an upgrade, is not reported).

    Examples
    --------
    >>> import tempfile, os, json
    >>> from ingest.parser.simulate import simulate
    >>> d = tempfile.mkdtemp(); db = os.path.join(d, "jobs.sqlite")
    >>> q = JobQueue(db)
    >>> tracks, _ = simulate(0, legs=2, demo_id="d1")
    >>> job = q.submit(json.dumps(tracks).encode(), filename="d1.json")
    >>> q.close(); os.unlink(db)         # the database is lost, the spool is not
    >>> q = JobQueue(db); print(reconcile(q)[0])
    re-queued 1 accepted upload(s) the job database did not hold, from the payload spool (e.g. demonstration 'd1')
    >>> [(j.job == job.job, j.state) for j in q.list()]
    [(True, 'queued')]
    """
    spool = queue.spool
    findings: list[str] = []
    restored: list[str] = []
    refilled = removed = 0
    lost: list[str] = []
    unreadable: list[str] = []

    def tx(db: sqlite3.Connection) -> None:
        nonlocal refilled, removed
        rows = {job: (state, bool(has)) for job, state, has in db.execute(
            "SELECT j.job, j.state, p.job IS NOT NULL FROM jobs j LEFT JOIN payloads p ON p.job = j.job"
            " WHERE j.state IN ('queued','running')")}
        spooled = spool.jobs()
        finished = {job for (job,) in db.execute(
            f"SELECT job FROM jobs WHERE state IN ('done','failed') AND job IN ({', '.join('?' * len(spooled))})",
            spooled)} if spooled else set()
        entries = []
        for job in spooled:
            if job in finished:
                spool.discard([job])
                removed += 1
                continue
            if job in rows and rows[job][1]:  # the database holds it whole: the copy is not read
                continue
            try:
                got = spool.read(job)
            except SpoolError as exc:
                unreadable.append(f"{exc}: kept as {spool.set_aside(job)}")
                continue
            if got is not None:
                entries.append(got)
        now = time.time()
        for meta, payload in sorted(entries, key=lambda e: e[0]["created"]):
            job = meta["job"]
            if job not in rows:
                db.execute(
                    "INSERT INTO jobs (job, demo_id, task, content_hash, filename, replace, reparse, state, created,"
                    " updated, upload_hash) VALUES (?, ?, ?, ?, ?, ?, ?, 'queued', ?, ?, ?)",
                    (job, meta["demo_id"], meta["task"], meta["content_hash"], meta["filename"], int(meta["replace"]),
                     int(meta["reparse"]), meta["created"], now, meta.get("upload_hash") or ""))
                db.execute("INSERT OR REPLACE INTO payloads (job, data) VALUES (?, ?)", (job, sqlite3.Binary(payload)))
                restored.append(meta["demo_id"])
            elif not rows[job][1]:
                db.execute("INSERT INTO payloads (job, data) VALUES (?, ?)", (job, sqlite3.Binary(payload)))
                refilled += 1
        have = set(spool.jobs())
        for job, (_state, has_payload) in rows.items():
            if job in have:
                continue
            if has_payload:  # queued before the spool existed: spool it now
                demo = db.execute("SELECT job, demo_id, task, content_hash, filename, replace, reparse, created,"
                                  " upload_hash FROM jobs WHERE job=?", (job,)).fetchone()
                data = db.execute("SELECT data FROM payloads WHERE job=?", (job,)).fetchone()[0]
                spool.put(dict(zip(("job", "demo_id", "task", "content_hash", "filename", "replace", "reparse",
                                    "created", "upload_hash"), demo, strict=True)), bytes(data))
            else:
                db.execute("UPDATE jobs SET state='failed', error=?, updated=? WHERE job=?",
                           ("the upload was lost with a damaged job database: upload it again", now, job))
                lost.append(job)

    queue._tx(tx)
    if restored:
        findings.append(f"re-queued {len(restored)} accepted upload(s) the job database did not hold, from the "
                        f"payload spool (e.g. demonstration {restored[0]!r})")
    if refilled:
        findings.append(f"restored the upload of {refilled} queued job(s) whose payload row was lost, from the spool")
    if lost:
        findings.append(f"{len(lost)} queued job(s) had lost their upload (in neither the database nor the spool) "
                        f"and were marked failed (e.g. job {lost[0]})")
    findings.extend(f"a payload spool file does not read back ({u})" for u in unreadable)
    if removed:
        log.info("removed %d payload spool file(s) of finished jobs", removed)
    return findings


@contextmanager
def repair_lock(db_path: str) -> Iterator[None]:
    """Hold the start-up repair lock of the job database at ``db_path`` (``<db>.repair.lock``,
    exclusive ``flock``; the kernel drops it if the holder dies). Blocks while another process holds it.

    >>> import tempfile, os
    >>> db = os.path.join(tempfile.mkdtemp(), "jobs.sqlite")
    >>> with repair_lock(db): os.path.exists(db + ".repair.lock")
    True
    """
    os.makedirs(os.path.dirname(os.path.abspath(db_path)), exist_ok=True)
    path = db_path + ".repair.lock"
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    except OSError:  # a read-only directory: lock the file if it is there (flock needs no write access)
        try:
            fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
        except OSError:  # nothing can be repaired on such a disk anyway; opening says why
            yield
            return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # drops the lock


def open_checked(db_path: str, spool_dir: str | None = None) -> JobQueue:
    """Open the job database after checking and repairing it (see the module docstring).

    Parameters
    ----------
    db_path : str
        The SQLite file.
    spool_dir : str, optional
        The payload spool (default beside the file, :func:`ingest.job_spool.default_spool_dir`).

    Returns
    -------
    JobQueue
        The queue; ``startup_findings`` lists what was found and repaired (also logged).

    Raises
    ------
    sqlite3.OperationalError
        The file cannot be opened at all (permissions, a read-only or failing disk): nothing is moved.

    Notes
    -----
    Runs under :func:`repair_lock`: of several processes opening the file at once, one checks and
    repairs, the others wait and then open what it left. The write-ahead log is judged only when no
    other process has the queue open (:func:`ingest.job_owners.queue_in_use`).

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); db = os.path.join(d, "jobs.sqlite")
    >>> with open(db, "wb") as f: _ = f.write(bytes(4096))     # zeroed
    >>> q = open_checked(db)
    >>> q.startup_findings[0].startswith("the job database could not be read (file is not a database)")
    True
    >>> q.depth(), any(n.startswith("jobs.sqlite.damaged-") for n in os.listdir(d))
    (0, True)
    """
    with repair_lock(db_path):
        return _open_checked(db_path, spool_dir)


def _open_checked(db_path: str, spool_dir: str | None) -> JobQueue:
    """:func:`open_checked` under its lock."""
    findings: list[str] = []
    # another live process's log is no crash's leftover: it writes and checkpoints it as we look
    scan = None if queue_in_use(db_path) else wal_frames(db_path + "-wal")
    queue: JobQueue | None = None
    problem: str | None = None
    try:
        queue = JobQueue(db_path, spool_dir)
        problem = queue.integrity()
    except sqlite3.OperationalError:
        raise
    except sqlite3.DatabaseError as exc:  # not a database, malformed
        problem = str(exc)
    if problem is None and queue is not None:
        accepted = queue._db.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone()
        findings.extend(_wal_findings(scan, int(accepted[1]) if accepted and accepted[1] >= 0 else 0))
    else:
        if queue is not None:
            queue._db.close()
            queue._version_db.close()
        aside = _move_aside(db_path)
        queue = JobQueue(db_path, spool_dir)
        counts, errors = salvage(aside, queue)
        findings.append(f"the job database could not be read ({problem}): moved aside to {os.path.basename(aside)} "
                        f"(kept for forensics) and a fresh one built; salvaged {counts['jobs']} job, "
                        f"{counts['payloads']} upload and {counts['demos']} dedup row(s)"
                        + (f" (reading stopped at: {errors[0]})" if errors else ""))
    findings.extend(reconcile(queue))
    for f in findings:
        log.warning("job database start-up check: %s", f)
    queue.startup_findings = findings
    return queue
