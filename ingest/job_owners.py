"""Who holds a claimed job of the SQLite queue, and whether that process is still alive.

Every :class:`ingest.jobs.JobQueue` that claims jobs writes its ``owner`` on them and holds an
exclusive ``flock`` on a file of its own, ``<db>.owners/<key>``, for as long as it is open. The kernel
drops the lock when the process ends, however it ends (``kill -9``, out of memory, a power cut ends
everything anyway), so "alive" is "its lock file is locked": no pid that the system can hand to
another process, no clock, no heartbeat, and it holds across pid namespaces (containers on one host
sharing the data volume). The SQLite queue is one host's anyway: its WAL needs shared memory.

A start-up (:meth:`ingest.jobs.JobQueue.requeue_running`) so puts back only the jobs whose owner is
gone, never those another live ``taskkb worker`` or API process is working on.

The file is created under a temporary name, locked, then renamed into place, so a checker never sees
an owner file that exists but is not locked yet.

Beside it, every open queue holds a shared ``flock`` on ``<db>.users.lock`` (:func:`share_queue`), so
the start-up checks can tell whether they are alone (:func:`queue_in_use`): a write-ahead log that
another live process is writing and checkpointing is not a crash's leftover, and is not judged as one.
"""

from __future__ import annotations

import fcntl
import os
import re
import socket
import time
import uuid

__all__ = ["OwnerLock", "new_owner", "owner_alive", "owner_key", "owners_dir", "queue_in_use", "share_queue", "sweep"]

_KEY = re.compile(r"^[0-9a-f]{32}$")
#: A ``.tmp`` file this old was left by a process that died while registering (seconds).
_STALE_TMP = 60.0


def owners_dir(db_path: str) -> str:
    """The folder of the owner lock files of the queue at ``db_path``.

    >>> owners_dir("/srv/data/jobs.sqlite")
    '/srv/data/jobs.sqlite.owners'
    """
    return db_path + ".owners"


def new_owner() -> str:
    """A fresh owner id: a random key, then (for people reading the table) the host and process id.

    >>> o = new_owner(); owner_key(o) == o.split("@")[0] and f"/{os.getpid()}" in o
    True
    """
    return f"{uuid.uuid4().hex}@{socket.gethostname()}/{os.getpid()}"


def owner_key(owner: str) -> str | None:
    """The key (lock file name) of an owner id, or None for one that is not ours (never a path).

    >>> owner_key("0123456789abcdef0123456789abcdef@host/12"), owner_key("../../etc@x")
    ('0123456789abcdef0123456789abcdef', None)
    """
    key = owner.split("@", 1)[0]
    return key if _KEY.match(key) else None


class OwnerLock:
    """The lock file of one owner, held (``LOCK_EX``) until :meth:`release` or the process's end.

    Parameters
    ----------
    directory : str
        :func:`owners_dir` of the queue (created if missing).
    owner : str
        The owner id (:func:`new_owner`).

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp(); o = new_owner()
    >>> lock = OwnerLock(d, o); owner_alive(d, o)
    True
    >>> lock.release(); owner_alive(d, o)
    False
    """

    def __init__(self, directory: str, owner: str):
        key = owner_key(owner)
        if key is None:
            raise ValueError(f"not an owner id: {owner!r}")
        os.makedirs(directory, exist_ok=True)
        self.path = os.path.join(directory, key)
        tmp = f"{self.path}.{uuid.uuid4().hex[:8]}.tmp"
        fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # a new file: nobody else can hold it
            os.write(fd, f"{owner} since {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n".encode())
            os.replace(tmp, self.path)  # locked before anyone can see it under its name
        except BaseException:  # a full disk refused the line: nothing left open or behind
            os.close(fd)
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        self._fd: int | None = fd

    def release(self) -> None:
        """Remove the file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:  # gone already, or a read-only disk: unlocked, it reads as gone and is swept later
            pass
        finally:
            os.close(self._fd)
            self._fd = None


def owner_alive(directory: str, owner: str | None) -> bool:
    """Whether the process that holds ``owner``'s lock file is still running.

    Parameters
    ----------
    directory : str
        :func:`owners_dir` of the queue.
    owner : str or None
        The owner id on a running job (None: claimed before owners were recorded, so gone).

    Returns
    -------
    bool
        True while its lock is held; False for no file, an unlocked one, or a malformed id.

    Notes
    -----
    One ``open`` and one non-blocking ``flock``: O(1). A shared lock, so two checkers do not make
    each other see an owner alive.

    Examples
    --------
    >>> import tempfile
    >>> owner_alive(tempfile.mkdtemp(), new_owner()), owner_alive("/nowhere", None)
    (False, False)
    """
    key = owner_key(owner) if owner else None
    if key is None:
        return False
    try:
        fd = os.open(os.path.join(directory, key), os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return False
    return _held_elsewhere(fd, fcntl.LOCK_SH)


def sweep(directory: str, keep: str | None = None) -> int:
    """Remove the lock files of owners that are gone (crashed processes leave theirs).

    Parameters
    ----------
    directory : str
        :func:`owners_dir` of the queue.
    keep : str, optional
        An owner id whose file stays whatever its state (the caller's own).

    Returns
    -------
    int
        Files removed. O(files).

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp(); _ = open(os.path.join(d, "0" * 32), "w").close()
    >>> alive = OwnerLock(d, new_owner()); sweep(d), len(os.listdir(d))
    (1, 1)
    """
    try:
        names = os.listdir(directory)
    except FileNotFoundError:
        return 0
    mine = owner_key(keep) if keep else None
    removed = 0
    for name in names:
        path = os.path.join(directory, name)
        if name.endswith(".tmp"):
            try:
                if time.time() - os.path.getmtime(path) > _STALE_TMP:
                    os.unlink(path)
                    removed += 1
            except FileNotFoundError:
                pass
            continue
        if name == mine or not _KEY.match(name) or owner_alive(directory, name):
            continue
        try:
            os.unlink(path)
            removed += 1
        except FileNotFoundError:
            pass
    return removed


def _users_lock(db_path: str) -> int | None:
    """A descriptor of ``<db>.users.lock`` (created if missing; read-only on a read-only disk), or None."""
    path = db_path + ".users.lock"
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    except OSError:
        try:
            return os.open(path, os.O_RDONLY | os.O_CLOEXEC)
        except OSError:
            return None


def share_queue(db_path: str) -> int | None:
    """Hold a shared lock that says "this process has the queue at ``db_path`` open".

    Returns
    -------
    int or None
        The descriptor to close when the queue closes (that drops the lock), None when the lock file
        cannot be opened (a read-only directory without one).

    Examples
    --------
    >>> import tempfile
    >>> db = os.path.join(tempfile.mkdtemp(), "jobs.sqlite")
    >>> fd = share_queue(db); queue_in_use(db)
    True
    >>> os.close(fd); queue_in_use(db)
    False
    """
    fd = _users_lock(db_path)
    if fd is not None:
        fcntl.flock(fd, fcntl.LOCK_SH)
    return fd


def queue_in_use(db_path: str) -> bool:
    """Whether another open queue (in any process, this one included) holds :func:`share_queue`'s lock.

    One non-blocking exclusive ``flock`` attempt, O(1); False when the lock file cannot be opened.
    """
    fd = _users_lock(db_path)
    if fd is None:
        return False
    return _held_elsewhere(fd, fcntl.LOCK_EX)


def _held_elsewhere(fd: int, mode: int) -> bool:
    """Whether a non-blocking ``flock(fd, mode)`` is refused because another open file holds the
    lock; ``fd`` is closed either way (which also drops the lock, if taken). O(1)."""
    try:
        fcntl.flock(fd, mode | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False
