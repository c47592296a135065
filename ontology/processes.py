"""What every taskkb process asks of the operating system: freed memory goes back to it, helper
processes (SPARQL workers, parser processes) end with the process that started them, and background
threads yield the processor to the ones answering requests.

Memory: glibc's malloc raises its trim and mmap thresholds each time a large block is freed (the
"dynamic threshold", up to 32 MiB), after which freed memory stays in the process. RocksDB frees its
memtables in 1 MiB blocks after every flush, so a long-running writer's RSS grew by what it had ever
flushed. Fixed thresholds (``mallopt``) keep RSS at what is in use. Elsewhere than glibc this is a no-op.
Parser processes are the exception: a parse makes numpy temporaries of a few MiB by the hundred, and
with fixed 128 KiB thresholds each is a fresh ``mmap`` whose pages fault in again (a 193 s recording
parsed about 2x slower, `bench/bench_parser_memory.py`). They keep glibc's dynamic thresholds and give freed memory back after each job
instead (:func:`trim_freed_memory`).

Parents: a ``spawn``ed child outlives a parent killed by SIGKILL (its parent becomes init, ppid 1),
holding its memory and the store's checkpoint files: its pipes to the parent never report EOF,
because spawned children hold both ends of multiprocessing queues. A watch thread in the child
notices the parent's death within a fraction of a second (``PR_SET_PDEATHSIG`` in addition where the
starting thread is known to live as long as the child).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, TypeVar

__all__ = ["called_now", "die_with_parent", "helper_process_start", "limit_malloc_arenas", "lower_thread_priority",
           "lower_threads_named", "name_thread", "return_freed_memory", "trim_freed_memory", "writer_helper_start"]

T = TypeVar("T")

_M_TRIM_THRESHOLD = -1  # glibc's mallopt parameters (malloc.h)
_M_MMAP_THRESHOLD = -3
_M_ARENA_MAX = -8
_PR_SET_PDEATHSIG = 1  # prctl options (linux/prctl.h)
_PR_SET_NAME = 15


@functools.cache  # once per process: find_library runs ldconfig, and the parser trim asks after every job
def _libc() -> ctypes.CDLL | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None


def return_freed_memory(threshold: int = 128 * 1024) -> bool:
    """Fix glibc's trim and mmap thresholds at ``threshold`` bytes for this process (all threads).

    Parameters
    ----------
    threshold : int, optional
        Bytes: blocks at least this big are mmapped (and unmapped when freed), and free memory above
        this much at the top of a heap is given back. 128 KiB is glibc's own starting value.

    Returns
    -------
    bool
        Whether the thresholds were set (False: not glibc).

    Notes
    -----
    O(1); call it once, early (``create_app``, the worker and parser processes). Costs a few more
    ``munmap``/``brk`` calls, measured in ``bench/bench_soak.py``.

    Examples
    --------
    >>> return_freed_memory() in (True, False)
    True
    """
    libc = _libc()
    if libc is None or not hasattr(libc, "mallopt"):
        return False
    return bool(libc.mallopt(_M_TRIM_THRESHOLD, threshold)) and bool(libc.mallopt(_M_MMAP_THRESHOLD, threshold))


class _MallInfo2(ctypes.Structure):
    """glibc's ``struct mallinfo2`` (malloc.h, glibc >= 2.33)."""

    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                      "fsmblks", "uordblks", "fordblks", "keepcost")]


def trim_freed_memory(min_free: int = 16 * 2**20) -> bool:
    """Give the free memory of this process's malloc heaps back to the OS (``malloc_trim``) when
    more than ``min_free`` bytes of them are free (``mallinfo2``), as after parsing a big upload.

    Parameters
    ----------
    min_free : int, optional
        Free heap bytes below which nothing is done (a trim walks the heaps: ~2 ms for nothing).

    Returns
    -------
    bool
        Whether memory was trimmed (False: too little free, or not glibc >= 2.33).

    Notes
    -----
    O(heap size) when it trims, O(1) otherwise. For the parser processes (module docstring).

    Examples
    --------
    >>> trim_freed_memory(min_free=2**62)  # never that much free
    False
    """
    libc = _libc()
    if libc is None or not hasattr(libc, "mallinfo2") or not hasattr(libc, "malloc_trim"):
        return False
    libc.mallinfo2.restype = _MallInfo2
    if libc.mallinfo2().fordblks < min_free:
        return False
    return bool(libc.malloc_trim(0))


def limit_malloc_arenas(arenas: int = 1) -> bool:
    """Let glibc create at most ``arenas`` malloc arenas in this process (all threads share them).

    Parameters
    ----------
    arenas : int, optional
        Arenas, the main one included. glibc otherwise gives a thread that finds an arena locked
        a new one (up to 8 per core), and each reserves 64 MiB of address space.

    Returns
    -------
    bool
        Whether the limit was set (False: not glibc).

    Notes
    -----
    O(1); call it before the threads start. Under ``RLIMIT_AS`` (the SPARQL workers) those
    reservations count as memory, and how many there are depends on how the threads were scheduled:
    on a loaded machine a worker that opens a store could reach its limit before any query ran.

    Examples
    --------
    >>> limit_malloc_arenas(2) in (True, False)
    True
    """
    libc = _libc()
    if libc is None or not hasattr(libc, "mallopt"):
        return False
    return bool(libc.mallopt(_M_ARENA_MAX, arenas))


def lower_thread_priority(nice: int) -> bool:
    """Give the calling thread, and only it, the scheduling niceness ``nice`` (Linux: a thread is a
    task of its own, ``setpriority(PRIO_PROCESS, tid)``).

    Parameters
    ----------
    nice : int
        0 (unchanged) to 19 (the lowest priority); raising it needs no privilege.

    Returns
    -------
    bool
        Whether it was set (False: 0 asked, not Linux, or refused). A thread already at a higher
        niceness keeps it.

    Notes
    -----
    O(1). The ingest writer thread of ``taskkb serve`` runs at niceness 10 by default: when it and
    the event loop both want the two cores of a small machine, the kernel runs the event loop first,
    so lookups under upload load wait less (``bench/bench_lookup_cpu.py --env TASKKB_WRITER_NICE=0``).
    The writer still gets every cycle nothing else wants. The interpreter lock it may hold while
    descheduled is handed over within the switch interval, as from any thread.

    Examples
    --------
    >>> lower_thread_priority(0)
    False
    """
    if nice <= 0 or not sys.platform.startswith("linux"):
        return False
    return _lower(threading.get_native_id(), nice)


def _lower(tid: int, nice: int) -> bool:
    """Thread ``tid`` at niceness ``nice`` (at most 19) or the one it has, whichever is higher: never
    raised back (a thread started by one already lowered, a server run under `nice`). False if the
    kernel refused or the thread is gone."""
    try:
        os.setpriority(os.PRIO_PROCESS, tid, max(min(int(nice), 19), os.getpriority(os.PRIO_PROCESS, tid)))
    except OSError:
        return False
    return True


def lower_threads_named(prefix: str, nice: int) -> int:
    """Give every thread of this process whose OS name starts with ``prefix`` the niceness ``nice``
    (as :func:`lower_thread_priority`, never raised back): for threads a library starts, such as
    RocksDB's flush and compaction threads (``rocksdb:high``, ``rocksdb:low``).

    Returns
    -------
    int
        How many threads were set (0: none of that name, 0 asked, or not Linux).

    Notes
    -----
    O(threads of the process); threads the library starts later keep their own niceness.

    Examples
    --------
    >>> lower_threads_named("no-such-thread", 10)
    0
    """
    if nice <= 0 or not sys.platform.startswith("linux"):
        return 0
    done = 0
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                named = f.read().startswith(prefix)
        except OSError:  # a thread that ended meanwhile
            continue
        if named and _lower(int(tid), nice):
            done += 1
    return done


def name_thread(name: str) -> bool:
    """Give the calling thread the name ``name`` in the operating system (``top -H``, ``ps -L``,
    ``/proc/PID/task/TID/comm``; Linux keeps 15 bytes of it), as Python's thread names are its own.

    Returns
    -------
    bool
        Whether it was set (False: not Linux).

    Examples
    --------
    >>> name_thread("taskkb-example") in (True, False)
    True
    """
    libc = _libc()
    if libc is None:
        return False
    return libc.prctl(_PR_SET_NAME, ctypes.c_char_p(name.encode()[:15]), 0, 0, 0) == 0


def die_with_parent(parent: int, *, kernel_signal: bool = False, watch: bool = True, every: float = 0.25,
                    grace: float | None = None) -> None:
    """Make this (child) process exit when its parent ``parent`` dies; exit now if it already has.

    A daemon thread checks ``os.getppid()`` every ``every`` s: once the parent is gone the child has
    been re-parented (to init or a subreaper) and calls ``os._exit(1)``; with ``grace`` it first
    sends itself SIGTERM (its own clean shutdown: an API process of ``taskkb serve --workers N``
    finishes its requests and closes its job queue) and exits only if that takes longer than
    ``grace`` seconds. With ``kernel_signal`` the
    kernel also sends SIGKILL (``PR_SET_PDEATHSIG``, Linux), which ends even a child stuck in native
    code that holds the GIL; only for children started from a thread that lives as long as they
    should, because the kernel signals when the parent *thread* that started the child exits.

    Parameters
    ----------
    parent : int
        The parent's pid, as the parent saw it (``os.getpid()`` there, passed to the child).
    kernel_signal : bool, optional
        Ask the kernel for SIGKILL on the parent thread's exit, too.
    watch : bool, optional
        Start the watch thread (with ``kernel_signal``, a process under a tight ``RLIMIT_AS`` may
        leave it out: a thread reserves its stack and a malloc arena of address space).
    every : float, optional
        Seconds between two checks of the watch thread.
    grace : float, optional
        SIGTERM first, ``os._exit(1)`` after this many seconds (None: exit at once).

    Notes
    -----
    O(1) per check (one ``getppid`` call). A helper child holds nothing that needs cleaning up once
    its parent is gone (the parent's checkpoints and jobs are recovered at its next start); a child
    that holds files of its own (a job queue) asks for ``grace``.

    Examples
    --------
    In a child started with ``args=(os.getpid(),)`` (not run here: it would tie this process to its
    parent):

    >>> def child_main(parent: int) -> None:
    ...     die_with_parent(parent, kernel_signal=True)
    ...     ...  # the child's work
    """
    if kernel_signal and (libc := _libc()) is not None and hasattr(libc, "prctl"):
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent died before this call: nobody would tell us
        os._exit(1)
    if not watch:
        return

    def check() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        if grace is not None:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(grace)
        os._exit(1)

    threading.Thread(target=check, name="taskkb-parent-watch", daemon=True).start()


def helper_process_start(parent: int, kernel_signal: bool = False, watch: bool = True,
                         fixed_thresholds: bool = True) -> None:
    """What a helper process runs first: :func:`die_with_parent` and :func:`return_freed_memory`.

    A ``ProcessPoolExecutor`` ``initializer`` (with ``initargs=(os.getpid(),)``): it lives here, in a
    module that imports nothing of taskkb, so the parser processes import only what they parse with.

    Parameters
    ----------
    parent : int
        The parent's pid, as the parent saw it.
    kernel_signal, watch : bool, optional
        See :func:`die_with_parent`.
    fixed_thresholds : bool, optional
        Whether to fix malloc's thresholds (:func:`return_freed_memory`); False for the parser
        processes (:func:`writer_helper_start`).

    Examples
    --------
    >>> from concurrent.futures import ProcessPoolExecutor
    >>> ProcessPoolExecutor(1, initializer=helper_process_start, initargs=(os.getpid(),))  # doctest: +ELLIPSIS
    <concurrent.futures.process.ProcessPoolExecutor object at ...>
    """
    die_with_parent(parent, kernel_signal=kernel_signal, watch=watch)
    if fixed_thresholds:
        return_freed_memory()


def writer_helper_start(parent: int, nice: int = 0, name: str = "taskkb-parser") -> None:
    """What a process working for the ingest writer runs first (a parser process; the learner process,
    ``ingest.learner``): :func:`helper_process_start` with glibc's dynamic malloc thresholds kept (the
    module docstring says why; the worker trims after each job), under its own name, at the niceness
    of the writer it works for.

    Parameters
    ----------
    parent : int
        The parent's pid, as the parent saw it.
    nice : int, optional
        Its scheduling niceness (:func:`lower_thread_priority`), whichever thread started it: the
        same as the writer thread's, so a parse or a learn, like a write, gives way to the requests.
    name : str, optional
        Its name in ps and top (:func:`name_thread`).
    """
    helper_process_start(parent, fixed_thresholds=False)
    name_thread(name)
    lower_thread_priority(nice)


def called_now(fn: Callable[..., T], *args: Any) -> Future[T]:
    """``fn(*args)`` run here and now, as the done Future a process pool's ``submit`` would give:
    its result, or the exception it raised (so a caller treats both the same way).

    >>> called_now(int, "7").result(), type(called_now(int, "x").exception()).__name__
    (7, 'ValueError')
    """
    fut: Future[T] = Future()
    try:
        fut.set_result(fn(*args))
    except Exception as exc:  # noqa: BLE001 - delivered like a process's failure
        fut.set_exception(exc)
    return fut
