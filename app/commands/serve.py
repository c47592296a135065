"""``taskkb serve``: the HTTP service (planner endpoints, SPARQL 1.1 Protocol, Graph Store Protocol)."""

from __future__ import annotations

import argparse
import glob
import logging
import os
import sys

from app.cli import CliError

HELP = "serve the planner endpoints, /sparql and the Graph Store Protocol over HTTP"
log = logging.getLogger("taskkb.serve")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument("--data", default=None, help="data directory (env TASKKB_DATA); none = in memory")
    p.add_argument("--store", default=None, help="`memory` or a SPARQL endpoint URL (env TASKKB_STORE)")
    p.add_argument("--token", default=None, help="bearer token for writes (env TASKKB_TOKEN); generated if absent")
    p.add_argument("--no-token", action="store_true", help="leave writes open (local use only)")
    p.add_argument("--load-bundled", action="store_true",
                   help="on a first start with an empty store, ingest the bundled LACK demonstrations")
    p.add_argument("--sparql-timeout", type=float, default=None, help="seconds per /sparql query (default 10)")
    p.add_argument("--sparql-max-rows", type=int, default=None, help="result rows before 413 (default 100000)")
    p.add_argument("--workers", type=int, default=None, help="ingest worker processes (default 1)")


def bundled_files() -> list[str]:
    import ingest

    return sorted(glob.glob(os.path.join(os.path.dirname(ingest.__file__), "bundled", "*.tracks.json")))


def load_bundled(app) -> int:
    """Queue the bundled demonstrations when the store holds none; returns how many were queued."""
    state = app.state
    if state.jobs is None:
        log.warning("cannot load the bundled demonstrations: no ingest queue")
        return 0
    from ontology.vocab import BASE

    if any(g.startswith(f"{BASE}demo/") for g in state.store.graphs()):
        return 0
    jobs = []
    for path in bundled_files():
        with open(path, "rb") as f:
            jobs.append(state.jobs.submit(f.read(), filename=os.path.basename(path)))
    if state.workers is not None:
        state.workers.notify()
        for job in jobs:
            state.workers.wait(job.job, timeout=600)
    log.info("bundled demonstrations loaded", extra={"fields": {"count": len(jobs)}})
    return len(jobs)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from app.auth import stored_token
    from app.main import create_app
    from app.settings import Settings

    try:
        settings = Settings.from_env(data_dir=args.data, store=args.store, token=args.token,
                                     load_bundled=args.load_bundled or None, sparql_timeout=args.sparql_timeout,
                                     sparql_max_rows=args.sparql_max_rows, worker_processes=args.workers)
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    if settings.data_dir:
        os.makedirs(settings.data_dir, exist_ok=True)
    if args.no_token:
        settings.token = None
    elif settings.token is None:
        settings.token = stored_token(settings.data_dir)
        where = f" (kept in {os.path.join(settings.data_dir, 'token')})" if settings.data_dir else ""
        print(f"taskkb: writes need `Authorization: Bearer {settings.token}`{where}", file=sys.stderr, flush=True)
    try:
        app = create_app(settings)
    except Exception as exc:  # noqa: BLE001 - an unopenable store is a user error (path, lock, URL)
        raise CliError(f"cannot start: {exc}") from exc
    print(f"taskkb: serving on http://{args.host}:{args.port} (docs at /docs)", file=sys.stderr, flush=True)
    uvicorn.run(app, host=args.host, port=args.port, access_log=False, log_level="warning")
    return 0
