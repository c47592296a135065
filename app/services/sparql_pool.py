"""Researcher SPARQL in worker processes that can be stopped: a memory limit, a deadline enforced
by killing, a short queue shared fairly between clients.

pyoxigraph cannot cancel a query, and ORDER BY or an aggregate computes everything before its first
row, so a query evaluated in the server process holds a core and its memory until it ends (6 GB in
6 s for a two-pattern ORDER BY). Here each query runs in one of ``workers`` processes (``spawn``ed)
with an address-space limit (``RLIMIT_AS``): a query that needs more dies with its process, and
one still running at its deadline is killed (SIGKILL); either way the answer is 503 and a fresh
process replaces it. Planner lookups never wait for these processes.

Where the processes read the store from depends on the store:

- the embedded on-disk store: checkpoints (:meth:`ontology.store.Store.checkpoint`: RocksDB hard
  links, milliseconds): a new one after each write, opened read-only, so every query sees every
  write that returned before it was admitted, and no process reads files the server is writing
  (opening RocksDB read-only beside a writer is undefined behaviour in pyoxigraph 0.5, which has no
  secondary mode);
- the memory store (``--memory``): the same, but a checkpoint is an N-Quads dump of the store
  (O(store size) per write that a query follows), which each process loads into its own memory
  (counted against its limit);
- a remote store (``shared``: a SPARQL server): each process gets a copy of the store handle
  (URLs, credentials) and sends the query to the server itself. The server evaluates; what the
  process bounds is the answer: read, parsed and serialised under its memory limit, and the
  connection closed when the process is killed at the deadline. The server may go on evaluating a
  query it was sent (its own timeout: ``oxigraph serve --timeout-s``).

An update on a checkpointed store is first applied to a writable checkpoint of its own in a worker,
under the same limits; only if that finishes is it applied to the store, so a runaway update is
stopped before it touches the data. On a remote store the worker applies it to the server directly
(nothing to try it on): killed at its deadline, it is no longer waited for, but the server may
still apply it.

Admission: at most ``workers`` running and ``queue`` waiting; one client address has at most
``per_client`` of them; a freed process goes to the waiting clients in turn (round robin), so one
client's burst does not starve another. Beyond that the answer is 503 with Retry-After at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import os
import resource
import shutil
import signal
import threading
import time
from collections import Counter, OrderedDict, deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from multiprocessing.connection import Connection

from app.protocol.guards import Busy, Deadline, QueryTimeout, QueryTooLarge
from app.protocol.request import Operation, ProtocolError
from ontology.processes import helper_process_start, limit_malloc_arenas, lower_thread_priority, name_thread
from ontology.store import Store, open_store

__all__ = ["NotReady", "QueryPool", "WorkerDied", "WorkerLost"]


class WorkerDied(RuntimeError):
    """The worker process ended during the query (its memory limit, most likely): 503."""


class NotReady(QueryTimeout):
    """The worker process had not finished starting within :data:`START_WAIT` s: 503, and the
    process, not at fault, goes back to the pool still starting (the next query finds it ready)."""


class WorkerLost(WorkerDied):
    """The worker process ended before the query was evaluated (starting, or opening the store): not
    the query's fault, so the pool runs it once more on a fresh process."""


@dataclass
class _Job:
    """What a worker process needs for one operation (pickled over its pipe)."""

    kind: str  # "query": path is a checkpoint opened read-only | "update": a writable copy of its own
    path: str
    op: Operation
    accept: str | None
    fmt: str | None
    base: str | None
    max_rows: int
    timeout: float
    store: Store | None = None  # a shared (remote) store's handle, sent when the process opens it (path: "shared")
    budget: float = 0.0  # seconds the process has for it from when it gets it (set by :meth:`_Worker.call`)


#: Seconds a query waits for its worker process to finish starting (imports, limits) before 503;
#: not counted in its deadline.
START_WAIT = 60.0
#: Seconds past a query's deadline before its process is killed: time for a query that checks its
#: own deadline (one yielding rows) to answer 503 itself, and keep its process.
KILL_GRACE = 1.0


def _limit_memory(limit: int) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _serve(conn: Connection, memory_bytes: int, parent: int, nice: int = 0) -> None:
    """A worker process: answer jobs from ``conn`` until it closes (one ``(status, body, mime)`` each),
    or until the server process ``parent`` dies (SIGKILLed, it cannot stop its workers itself); at
    niceness ``nice``, so that planner lookups go first when a query and they want the same cores."""
    from app.services import sparql as service

    # started by the pool's start() and its own restart threads, which live as long as the pool: the
    # kernel's signal is enough, and no watch thread takes address space under the RLIMIT_AS below
    helper_process_start(parent, kernel_signal=True, watch=False)  # and a big query's memory goes back to the OS
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server stops its workers; Ctrl-C is for the server
    limit_malloc_arenas(1)  # the address space under the limit is then what the store and the query use
    name_thread("taskkb-sparql")  # its name in ps and top
    lower_thread_priority(nice)  # before any other thread starts: they inherit it
    _limit_memory(memory_bytes)
    conn.send("ready")
    store: Store | None = None
    opened: str | None = None
    while True:
        try:
            job: _Job = conn.recv()
        except (EOFError, OSError):
            return
        try:
            if job.kind == "update":
                copy = job.store if job.store is not None else open_store(job.path)  # shared: the store itself
                conn.send("opened")  # from here a death is the job's
                try:
                    service.update(copy, job.op, job.base)
                finally:
                    copy.close()
                conn.send((204, b"", ""))
                continue
            if opened != job.path:
                store, opened = None, None
                store = job.store if job.store is not None else open_store(job.path, read_only=True)
                opened = job.path
                conn.send("opened")
            deadline = Deadline(time.monotonic() + (job.budget or job.timeout), job.max_rows)
            body, mime = service.evaluate(store, job.op, deadline, job.accept, job.fmt, job.base)  # type: ignore[arg-type]
            conn.send((200, body, mime))
        except ProtocolError as exc:
            conn.send((exc.status, str(exc).encode(), "error"))
        except QueryTooLarge as exc:
            conn.send((413, str(exc).encode(), "error"))
        except QueryTimeout as exc:
            conn.send((503, str(exc).encode(), "timeout"))
        except MemoryError:
            conn.send((503, b"the query needs more memory than a SPARQL worker may use: narrow it", "error"))


class _Worker:
    """One worker process and the parent's end of its pipe."""

    def __init__(self, ctx: multiprocessing.context.SpawnContext, memory_bytes: int, nice: int = 0):
        self._ctx = ctx
        self._memory = memory_bytes
        self._nice = nice
        self.path: str | None = None  # the checkpoint the process has open
        self._start()

    def _start(self) -> None:
        mine, theirs = self._ctx.Pipe()
        self.proc = self._ctx.Process(target=_serve, args=(theirs, self._memory, os.getpid(), self._nice), daemon=True,
                                      name="taskkb-sparql")
        self.proc.start()
        theirs.close()
        self.conn = mine
        self.ready = False

    def wait_ready(self, timeout: float) -> bool:
        """Whether the process finished starting (imports, limits) within ``timeout`` s."""
        if not self.ready and self.conn.poll(max(0.0, timeout)):
            self.ready = self.conn.recv() == "ready"
        return self.ready

    def call(self, job: _Job, timeout: float, opens: bool) -> tuple[int, bytes, str]:
        """Send ``job`` (``opens``: the process opens ``job.path`` first, and says so), wait at most
        ``timeout`` s; QueryTimeout (the process is killed), WorkerLost (it ended before the job ran:
        starting, opening) or WorkerDied (it ended running the job); NotReady (nothing sent: the
        process is still starting after :data:`START_WAIT` s, and left to start). A process still
        starting (the pool's first, or a replacement whose start was slow) is waited for first, and
        so is its opening of the store (at most :data:`START_WAIT` s each): that is the server's work,
        not the query's, so ``timeout`` counts from when the process has the store open."""
        started = False
        try:
            if not self.wait_ready(START_WAIT):
                if self.proc.is_alive():
                    raise NotReady("the SPARQL worker processes are still starting: retry in a moment")
                raise EOFError("the SPARQL worker ended while starting")
            job.budget = max(0.0, timeout)  # the process counts it from when it has the store open
            self.conn.send(job)
            if opens:  # opening a checkpoint (a replacement's first) is the server's work, not the query's
                if not self.conn.poll(START_WAIT):
                    self.kill()
                    raise QueryTimeout("deadline")
                if self.conn.recv() != "opened":
                    raise OSError("the SPARQL worker answered out of turn")
            started = True
            # a query that yields rows stops itself at its deadline (a 503 without a kill); one that
            # computes before its first row (ORDER BY, aggregates) is killed a moment later
            end = time.monotonic() + timeout + KILL_GRACE
            if not self.conn.poll(max(0.0, end - time.monotonic())):
                self.kill()
                raise QueryTimeout("deadline")
            return self.conn.recv()
        except (EOFError, OSError) as exc:
            self.kill()
            raise (WorkerDied if started else WorkerLost)(str(exc)) from exc

    def kill(self) -> None:
        """Stop the process now (SIGKILL) and close the pipe; idempotent."""
        with contextlib.suppress(Exception):
            self.proc.kill()
            self.proc.join(5)
        with contextlib.suppress(Exception):
            self.conn.close()

    def restart(self, attempts: int = 3) -> None:
        """A fresh process in place of this one, back in the pool once it can answer (a query does not
        pay for the start); one that dies starting is started again, at most ``attempts`` times."""
        for _ in range(attempts):
            self.kill()
            self.path = None
            self._start()
            with contextlib.suppress(EOFError, OSError):
                if self.wait_ready(120):
                    return
        # still not ready: its first call waits for it, or reports WorkerLost and is replaced


class _Checkpoints:
    """The store's checkpoints under ``root``: the current one (remade after a write), each deleted
    once it is neither current nor held (by a running job or a worker process that has it open)."""

    def __init__(self, store: Store, root: str):
        self.store = store
        self.root = root
        shutil.rmtree(root, ignore_errors=True)  # a previous run's, never in use now
        os.makedirs(root, exist_ok=True)
        self._lock = threading.Lock()
        self._current: tuple[int, str] | None = None
        self._held: Counter[str] = Counter()
        self._n = 0

    def _new_path(self, prefix: str) -> str:
        self._n += 1
        return os.path.join(self.root, f"{prefix}{self._n}")

    def hold_current(self) -> str:
        """The checkpoint of the store as it is now (made if the store was written since), held once."""
        with self._lock:
            writes = self.store.writes
            if self._current is None or self._current[0] != writes:
                path = self.store.checkpoint(self._new_path("q"))
                old, self._current = self._current, (writes, path)
                if old is not None:
                    self._maybe_delete(old[1])
            path = self._current[1]
            self._held[path] += 1
            return path

    def hold(self, path: str) -> None:
        """Hold ``path`` once more (a worker opened it)."""
        with self._lock:
            self._held[path] += 1

    def release(self, path: str | None) -> None:
        """Drop one hold of ``path``; deleted when unheld and not current."""
        if path is None:
            return
        with self._lock:
            self._held[path] -= 1
            self._maybe_delete(path)

    def _maybe_delete(self, path: str) -> None:
        if self._held[path] <= 0 and (self._current is None or self._current[1] != path):
            del self._held[path]
            shutil.rmtree(path, ignore_errors=True)

    def private_copy(self) -> str | None:
        """A fresh writable checkpoint for one update's trial run (the caller deletes it)."""
        with self._lock:
            return self.store.checkpoint(self._new_path("u"))

    def close(self) -> None:
        """Delete every checkpoint."""
        shutil.rmtree(self.root, ignore_errors=True)


class _Shared:
    """A ``shared`` store (a SPARQL server) as the processes' source: no checkpoints, each process
    gets a copy of the store's handle once and sends its queries and updates to the server."""

    path = "shared"

    def __init__(self, store: Store):
        self.store = store

    def hold_current(self) -> str:
        return self.path

    def hold(self, path: str) -> None:
        """Nothing to hold: the server keeps its own data."""

    def release(self, path: str | None) -> None:
        """Nothing held."""

    def private_copy(self) -> str | None:
        """None: an update goes to the server itself."""
        return None

    def close(self) -> None:
        """Nothing to delete."""


class QueryPool:
    """Researcher queries and updates on ``store`` in ``workers`` killable processes (see the module).

    Parameters
    ----------
    store : Store
        A ``snapshot_aware`` store (the embedded one, on disk or in memory: checkpoints) or a
        ``shared`` one (a SPARQL server: the processes send it the queries).
    root : str
        Directory for its checkpoints (on the store's file system: hard links); emptied at start;
        unused for a shared store.
    workers, queue, per_client : int
        Processes; queries that may wait; queries one client address may have admitted (0: workers
        + queue // 2).
    timeout, update_timeout : float
        Seconds from admission to the answer for a query, for an update's trial run.
    max_rows : int
        Result rows (or triples) before 413.
    memory_mb : int
        Address-space limit of each process.
    lazy : bool
        Start the processes at the first query instead of at :meth:`start` (a throwaway server that
        may never be asked one).
    nice : int
        Scheduling niceness of the processes (:func:`ontology.processes.lower_thread_priority`; 0:
        the server's): planner lookups, answered by the server process, go first.

    Attributes
    ----------
    timeouts, rejected, died, lost : int
        Queries answered 503 for their deadline, refused as busy, ended by their process's death;
        processes that ended before their query ran (it was run again on a fresh one).
    """

    def __init__(self, store: Store, root: str, *, workers: int, queue: int, per_client: int, timeout: float,
                 update_timeout: float, max_rows: int, memory_mb: int, lazy: bool = False, nice: int = 0):
        self.store = store
        self.nice = nice
        self.workers = workers
        self.capacity = workers + queue
        self.per_client = per_client or workers + queue // 2
        self.timeout = timeout
        self.update_timeout = update_timeout
        self.max_rows = max_rows
        self.memory_bytes = memory_mb * 2**20
        self.timeouts = self.rejected = self.died = self.lost = 0
        if not (store.snapshot_aware or store.shared):
            raise ValueError(f"{type(store).__name__} can be read neither through checkpoints nor from another process")
        self._checkpoints: _Checkpoints | _Shared = _Checkpoints(store, root) if store.snapshot_aware else _Shared(store)
        self._ctx = multiprocessing.get_context("spawn")
        self._threads = ThreadPoolExecutor(max_workers=workers + 1, thread_name_prefix="sparql-pool")
        self._procs: list[_Worker] = []
        self._idle: list[_Worker] = []
        self._waiting: OrderedDict[str, deque[asyncio.Future[_Worker]]] = OrderedDict()
        self._admitted: Counter[str] = Counter()
        self._write_lock = threading.Lock()
        self._replacing: set[asyncio.Task[None]] = set()  # the loop keeps only weak references to tasks
        self.lazy = lazy
        self._deferred = False  # started lazily, processes not yet there

    def start(self) -> None:
        """Start the processes (they import and open lazily; the first query waits for that); with
        ``lazy``, only at the first query."""
        if self.lazy:
            self._deferred = True
            return
        self._spawn()

    def _spawn(self) -> None:
        self._deferred = False
        self._procs = [_Worker(self._ctx, self.memory_bytes, self.nice) for _ in range(self.workers)]
        self._idle = list(self._procs)

    def stop(self) -> None:
        """Kill the processes and delete the checkpoints."""
        for w in self._procs:
            w.kill()
        self._threads.shutdown(wait=False, cancel_futures=True)
        self._checkpoints.close()

    # -- admission and fair share (event-loop thread only) --

    def _admit(self, client: str) -> None:
        if sum(self._admitted.values()) >= self.capacity:
            self.rejected += 1
            raise Busy(f"{self.workers} SPARQL workers busy and {self.capacity - self.workers} queries waiting: "
                       "retry later")
        if self._admitted[client] >= self.per_client:
            self.rejected += 1
            raise Busy(f"this client already has {self.per_client} SPARQL queries running or waiting: "
                       "wait for their answers")
        self._admitted[client] += 1

    def _leave(self, client: str) -> None:
        self._admitted[client] -= 1
        if self._admitted[client] <= 0:
            del self._admitted[client]

    async def _acquire(self, client: str, deadline: float) -> _Worker:
        if self._deferred:
            self._spawn()
        if self._idle and not self._waiting:
            return self._idle.pop()
        fut: asyncio.Future[_Worker] = asyncio.get_running_loop().create_future()
        self._waiting.setdefault(client, deque()).append(fut)
        await asyncio.wait({fut}, timeout=max(0.0, deadline - time.monotonic()))
        if fut.done():
            return fut.result()
        fut.cancel()
        queue = self._waiting.get(client)
        if queue is not None and fut in queue:
            queue.remove(fut)
            if not queue:
                del self._waiting[client]
        self.timeouts += 1
        raise QueryTimeout(f"the query waited {self.timeout:g} s for a SPARQL worker: retry later")

    def _release(self, worker: _Worker) -> None:
        while self._waiting:  # round robin: the first waiting client gets it, then goes to the back
            client, queue = next(iter(self._waiting.items()))
            fut = queue.popleft()
            if queue:
                self._waiting.move_to_end(client)
            else:
                del self._waiting[client]
            if not fut.done():
                fut.set_result(worker)
                return
        self._idle.append(worker)

    async def _replace(self, worker: _Worker) -> None:
        self._checkpoints.release(worker.path)
        await asyncio.get_running_loop().run_in_executor(self._threads, worker.restart)
        self._release(worker)

    # -- running --

    def _run_query(self, worker: _Worker, job: _Job, deadline: float) -> tuple[int, bytes, str]:
        path = self._checkpoints.hold_current()
        try:
            opens = worker.path != path
            if opens:  # the process will open this one and drop the one it has
                self._checkpoints.hold(path)
                self._checkpoints.release(worker.path)
                worker.path = path
            job.path = path
            job.store = self._checkpoints.store if opens and isinstance(self._checkpoints, _Shared) else None
            try:
                return worker.call(job, deadline - time.monotonic(), opens)
            except NotReady:  # a process still starting has opened nothing
                if opens:
                    self._checkpoints.release(path)
                    worker.path = None
                raise
        finally:
            self._checkpoints.release(path)

    def _run_update(self, worker: _Worker, job: _Job, deadline: float) -> tuple[int, bytes, str]:
        copy = self._checkpoints.private_copy()
        job.path, job.store = (copy, None) if copy is not None else (_Shared.path, self._checkpoints.store)
        try:
            return worker.call(job, deadline - time.monotonic(), True)
        finally:
            if copy is not None:
                shutil.rmtree(copy, ignore_errors=True)

    async def _run(self, worker: _Worker, job: _Job, deadline: float) -> tuple[int, bytes, str]:
        """``job`` on ``worker`` (which goes back to the pool, or is replaced if it ended or was
        killed); raises WorkerLost as it is, WorkerDied and QueryTimeout with the answer's text."""
        run = self._run_query if job.kind == "query" else self._run_update
        try:
            result = await asyncio.get_running_loop().run_in_executor(self._threads, run, worker, job, deadline)
        except NotReady:
            self._release(worker)  # not at fault: it goes on starting
            self.timeouts += 1
            raise
        except (QueryTimeout, WorkerDied) as exc:
            task = asyncio.get_running_loop().create_task(self._replace(worker))
            self._replacing.add(task)
            task.add_done_callback(self._replacing.discard)
            if isinstance(exc, WorkerLost):
                raise
            if isinstance(exc, WorkerDied):
                self.died += 1
                raise WorkerDied(f"the {job.kind} needed more than {self.memory_bytes >> 20} MiB "
                                 "(or its worker failed): narrow it") from None
            self.timeouts += 1
            raise QueryTimeout(f"the {job.kind} took longer than {job.timeout:g} s: add a LIMIT or narrow it") from None
        except BaseException:
            self._release(worker)
            raise
        self._release(worker)
        return result

    async def _on_worker(self, client: str, job: _Job, timeout: float) -> tuple[int, bytes, str]:
        self._admit(client)
        try:
            deadline = time.monotonic() + timeout
            for retry in (True, False):  # a process lost before the job ran: once more on a fresh one
                worker = await self._acquire(client, deadline)
                try:
                    result = await self._run(worker, job, deadline)
                    break
                except WorkerLost:
                    self.lost += 1
                    if not retry:
                        raise WorkerDied(f"no SPARQL worker could start the {job.kind}: retry later") from None
        finally:
            self._leave(client)
        status, body, kind = result
        if status == 503 and kind == "timeout":
            self.timeouts += 1
            raise QueryTimeout(f"the {job.kind} took longer than {timeout:g} s: add a LIMIT or narrow it")
        if status == 413:
            raise QueryTooLarge(body.decode())
        if status >= 400:
            raise ProtocolError(status, body.decode())
        return result

    async def query(self, op: Operation, accept: str | None, fmt: str | None, base: str | None,
                    client: str) -> tuple[bytes, str]:
        """(body, media type) of query ``op``; raises Busy, QueryTimeout, WorkerDied, QueryTooLarge,
        ProtocolError (as :func:`app.services.sparql.evaluate`)."""
        job = _Job("query", "", op, accept, fmt, base, self.max_rows, self.timeout)
        _, body, mime = await self._on_worker(client, job, self.timeout)
        return body, mime

    async def update(self, op: Operation, base: str | None, client: str) -> None:
        """Apply update ``op``: first on a private checkpoint in a worker (killed past
        ``update_timeout``, its memory limited), then, if that finished, on the store; on a shared
        store, by the worker on the server (under the same deadline)."""
        from app.services import sparql as service

        job = _Job("update", "", op, None, None, base, self.max_rows, self.update_timeout)
        await self._on_worker(client, job, self.update_timeout)
        if isinstance(self._checkpoints, _Shared):
            return  # applied by the worker, on the server

        def apply() -> None:
            with self._write_lock:
                service.update(self.store, op, base)

        await asyncio.get_running_loop().run_in_executor(self._threads, apply)
