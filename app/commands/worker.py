"""``taskkb worker``: ingest workers as a process of their own (any host), on the shared store and queue.

Several ``taskkb worker`` processes (and ``taskkb serve --no-ingest`` API processes) share one remote
store (``--store`` / ``TASKKB_STORE``) and one job queue (``--queue`` / ``TASKKB_QUEUE``:
``postgresql://...`` across hosts, the SQLite file of ``--data`` on one host). Parsing runs in
parallel in every worker; store writes take the queue's write lock, one at a time. SIGTERM / SIGINT
stop it after the batch in hand (the SQLite queue checkpointed and closed); a ``kill -9`` leaves its jobs
to the others: on PostgreSQL once their lease runs out, on SQLite at their next claim (the claims' owner
lock is gone, :mod:`ingest.job_owners`). Its parser processes end with it.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading

from app.commands import CliError, add_limit_arguments, limit_flags, settings

HELP = "run ingest workers on the shared store and job queue until stopped"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The worker's flags; each one left out falls back to its ``TASKKB_*`` variable, then the default."""
    p.add_argument("--data", default=None, help="data directory: trajectory arrays (shared by every process), "
                   "and the SQLite queue without --queue (env TASKKB_DATA)")
    p.add_argument("--store", default=None, help="the store (env TASKKB_STORE), e.g. oxigraph+http://host:7878")
    p.add_argument("--queue", default=None, help="the job queue (env TASKKB_QUEUE): postgresql://... ; "
                   "none = SQLite under --data")
    p.add_argument("--processes", type=int, default=None, help="parser processes (env TASKKB_PARSERS, default 1)")
    p.add_argument("--recordings", default=None, help="where the kept tracks/1 recordings are, read by the API's "
                   "re-parse (env TASKKB_RECORDINGS; default DATA/recordings; a shared volume across hosts)")
    p.add_argument("--no-store-check", action="store_true",
                   help="skip reading the embedded store's table files back against their checksums at start-up "
                   "(env TASKKB_STORE_CHECK=false), as `taskkb serve --no-store-check`")
    add_limit_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Open store, arrays and queue, run a worker pool until SIGTERM / SIGINT."""
    from ingest.pipeline import Ingestor
    from ingest.worker import WorkerPool, open_queue
    from ontology.arrays import ArrayStore
    from ontology.processes import return_freed_memory
    from ontology.store import open_store

    given = settings(data_dir=args.data, store=args.store, queue=args.queue, worker_processes=args.processes,
                     recordings=args.recordings, store_check=False if args.no_store_check else None,
                     **limit_flags(args.limits, args.set_limits))
    if given.layout is None:
        raise CliError("taskkb worker needs a data directory (--data or TASKKB_DATA) for the trajectory arrays")
    os.makedirs(given.layout.root, exist_ok=True)
    return_freed_memory()  # an embedded store's flushed memtables go back to the OS
    try:
        # checked as `taskkb serve` checks it: damaged table files found now (an embedded store)
        store = open_store(given.store, given.data_dir, settings=given, check=True)
        queue = open_queue(given.queue, given.layout.jobs, given.queue_lease)
    except Exception as exc:  # noqa: BLE001 - an unopenable store or queue is a user error (URL, lock)
        raise CliError(f"cannot start: {exc}") from exc
    ingestor = Ingestor(store, ArrayStore(given.layout.arrays), min_node_support=given.min_node_support,
                        cache_demos=given.writer_cache_demos, cache_tasks=given.writer_cache_tasks)
    from ingest.input_limits import InputLimits

    pool = WorkerPool(queue, ingestor, processes=given.worker_processes, max_bytes=given.max_body_bytes,
                      parser_dir=os.path.join(given.layout.root, "parser"),  # settings files from before
                      recordings_dir=given.recordings_dir(given.layout),  # shared with the API processes
                      caps=InputLimits.from_settings(given), nice=given.writer_nice,
                      learner_process=given.learner_process)
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    pool.start()  # its start-up checks: the store's damage (Store.verify), the job database, dedup records
    for problem in pool.unrepaired:  # no /health here: said on stderr, and the worker goes on as serve does
        print(f"taskkb worker: start-up check: {problem}", file=sys.stderr, flush=True)
    owner = getattr(queue, "owner", None)  # the PostgreSQL queue's claim owner (the cluster test watches it)
    print(f"taskkb worker: ready{f' (claims as {owner})' if owner else ''}", file=sys.stderr, flush=True)
    while not done.wait(0.2):
        pass
    pool.stop()
    store.close()
    queue.close()
    return 0
