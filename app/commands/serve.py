"""``taskkb serve``: the HTTP service (planner endpoints, SPARQL 1.1 Protocol, Graph Store Protocol)."""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING, Any

from app.commands import DEFAULT_DATA, CliError, add_limit_arguments, limit_flags, settings

if TYPE_CHECKING:
    from ontology.settings import Settings

HELP = "serve the planner endpoints, /sparql and the Graph Store Protocol over HTTP"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The server's flags; each one left out falls back to its ``TASKKB_*`` variable, then the default."""
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument("--data", default=None, help=f"data directory (env TASKKB_DATA; default {DEFAULT_DATA})")
    p.add_argument("--store", default=None, help="`memory` or a SPARQL endpoint URL (env TASKKB_STORE)")
    p.add_argument("--memory", action="store_true",
                   help="a throwaway server: store in memory, jobs in a scratch directory, all gone at exit")
    p.add_argument("--token", default=None, help="bearer token for writes (env TASKKB_TOKEN); generated if absent")
    p.add_argument("--no-token", action="store_true", help="leave writes open (local use only)")
    p.add_argument("--load-bundled", action="store_true",
                   help="on a first start with an empty store, ingest the bundled LACK demonstrations")
    p.add_argument("--sparql-timeout", type=float, default=None, help="seconds per /sparql query (default 10)")
    p.add_argument("--sparql-max-rows", type=int, default=None, help="result rows before 413 (default 100000)")
    p.add_argument("--sparql-memory-mb", type=int, default=None,
                   help="address-space limit of each SPARQL worker process (default 2048)")
    p.add_argument("--sparql-remote-allow", default=None,
                   help="comma-separated IRI prefixes SERVICE and LOAD may reach (default: none, 400)")
    p.add_argument("--store-flush-mb", type=float, default=None,
                   help="MiB written to the on-disk store before its memory is flushed to disk (default 8; 0 = never)")
    p.add_argument("--workers", type=int, default=None,
                   help="API processes on the one port (env TASKKB_SERVE_WORKERS, default 1); more than one needs a "
                   "remote --store. (Before, --workers meant ingest parser processes: that is --parsers now.)")
    p.add_argument("--parsers", type=int, default=None,
                   help="ingest parser processes of each API process (env TASKKB_PARSERS, default 1; 0 = in the "
                   "writer thread)")
    p.add_argument("--queue", default=None, help="the job queue (env TASKKB_QUEUE): postgresql://... shared "
                   "by several processes; none = SQLite under --data")
    p.add_argument("--recordings", default=None, help="where the kept tracks/1 recordings are (env TASKKB_RECORDINGS; "
                   "default DATA/recordings): every API process and `taskkb worker` must read the same directory")
    p.add_argument("--no-store-check", action="store_true",
                   help="skip reading the on-disk store's table files back against their checksums at start-up "
                   "(env TASKKB_STORE_CHECK=false)")
    p.add_argument("--no-ingest", action="store_true",
                   help="accept uploads but leave the ingest to `taskkb worker` processes (env TASKKB_SERVE_INGEST=false)")
    add_limit_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Open the data directory (or run in memory), settle the write token, serve until interrupted."""
    import uvicorn

    from app.auth import stored_token
    from app.main import create_app

    given = settings(data_dir=args.data, store=args.store, token=args.token, load_bundled=args.load_bundled or None,
                     sparql_timeout=args.sparql_timeout, sparql_max_rows=args.sparql_max_rows,
                     sparql_memory_mb=args.sparql_memory_mb, sparql_remote_allow=args.sparql_remote_allow,
                     worker_processes=args.parsers, serve_workers=args.workers, queue=args.queue,
                     store_flush_mb=args.store_flush_mb,
                     recordings=args.recordings,
                     serve_ingest=False if args.no_ingest else None,
                     store_check=False if args.no_store_check else None,
                     **limit_flags(args.limits, args.set_limits))
    if args.memory:
        given.store, given.data_dir = "memory", None
    elif given.store == "memory":
        raise CliError("an in-memory store loses every accepted upload at exit: pass --memory to mean that, "
                       f"or --data DIR (default {DEFAULT_DATA})")
    elif given.data_dir is None:
        given.data_dir = DEFAULT_DATA  # durable by default: the 202 of an upload is a promise
    if given.serve_workers > 1:
        _check_shared_store(given)
    if given.layout is not None:
        os.makedirs(given.layout.root, exist_ok=True)
    if args.no_token:
        given.token = None
        print("taskkb: no token: writes are taken only from this machine's own origin on loopback",
              file=sys.stderr, flush=True)
    elif given.token is None:
        given.token, generated = stored_token(given.data_dir)
        where = f" (kept in {given.layout.token})" if given.layout is not None else ""
        if generated:  # printed once: later starts name the file, never the secret
            print(f"taskkb: writes need `Authorization: Bearer {given.token}`{where}", file=sys.stderr, flush=True)
        else:
            print(f"taskkb: writes need the bearer token{where}", file=sys.stderr, flush=True)
    where = os.path.abspath(given.layout.root) if given.layout is not None else "memory only (gone when the server stops)"
    banner = (f"taskkb: data in {where}\n"
              f"taskkb: serving on http://{args.host}:{args.port}/ (the console; API docs at /docs)")
    # uvicorn's C parser and libuv loop by default: less of the web process's CPU per cached lookup
    server: dict[str, Any] = dict(host=args.host, port=args.port, access_log=False, log_level="warning", http=given.http_parser,
                                  loop=given.event_loop)
    if given.serve_workers > 1:
        from app.main import PARENT_ENV, SETTINGS_ENV

        os.environ[SETTINGS_ENV] = given.model_dump_json()  # each API process reads it (app_from_environment)
        os.environ[PARENT_ENV] = str(os.getpid())  # ... and ends with this process, even a kill -9-ed one
        print(f"{banner} with {given.serve_workers} API processes", file=sys.stderr, flush=True)
        uvicorn.run("app.main:app_from_environment", factory=True, workers=given.serve_workers, **server)
        return 0
    try:
        app = create_app(given)
    except Exception as exc:  # noqa: BLE001 - an unopenable store is a user error (path, lock, URL)
        raise CliError(f"cannot start: {exc}") from exc
    print(banner, file=sys.stderr, flush=True)
    uvicorn.run(app, **server)
    return 0


def _check_shared_store(given: Settings) -> None:
    """Several API processes share one store, so it must be a server: the embedded store (RocksDB) is
    opened by one process only, and a store in memory is each process's own (both ``exclusive``). The
    store is opened (and probed) here once, so a wrong URL fails before any API process starts."""
    from ontology.store import open_store

    n = given.serve_workers
    if given.store == "memory":
        what = "a store in memory is each process's own"
    elif given.store is None or "://" not in given.store:
        what = "the embedded store (RocksDB) opens in one process only"
    else:
        try:
            store = open_store(given.store, given.data_dir, settings=given)
        except Exception as exc:  # noqa: BLE001 - an unopenable store is a user error (URL, lock, credentials)
            raise CliError(f"cannot start: {exc}") from exc
        exclusive = store.exclusive
        store.close()
        if not exclusive:
            return
        what = "this store opens in one process only"
    raise CliError(f"--workers {n} runs {n} API processes sharing one store, and {what}: give a remote store "
                   "(--store oxigraph+http://HOST:7878, see docs/deploy.md), or --workers 1. For ingest parser "
                   f"processes (what --workers meant before) use --parsers {n}")
