"""The app factory: ``create_app(settings) -> FastAPI``.

Routes are thin (``app/routes``) over the services (``app/services``); the store, the array store,
the job queue and the worker pool are opened here and live on ``app.state``.
"""

from __future__ import annotations

import logging
import os
import tempfile
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware

from app.cache import ResponseCache
from app.deps import Runtime
from app.errors import error_response
from app.observability import Metrics, ObservabilityMiddleware, configure_logging
from app.routes import demonstrations, graph_store, health, planner, sparql, tasks
from app.settings import Settings
from app.sparql.guards import QueryGuard
from ingest.jobs import JobQueue
from ingest.pipeline import Ingestor
from ingest.worker import WorkerPool
from ontology.arrays import ArrayStore
from ontology.store import Store, StoreError, open_store

log = logging.getLogger("taskkb.app")

DESCRIPTION = """Task knowledge learned from human-human demonstrations of assembling an IKEA LACK table
(You, Ji, Yang, Liu): action primitives, cooperative pairs, task graphs and task models, for robot
planners (the canned endpoints) and researchers (SPARQL 1.1 Protocol, Graph Store Protocol).

Writes (uploads, deletes, SPARQL Update, Graph Store writes) need `Authorization: Bearer <token>`
when the server has a token. `/sparql` without `default-graph-uri` queries the union of all graphs."""

TAGS = [
    {"name": "planner", "description": "what a robot planner asks (paper section IV.C-D)"},
    {"name": "tasks", "description": "learned task graphs and task models"},
    {"name": "demonstrations", "description": "upload, inspect and delete demonstrations"},
    {"name": "sparql", "description": "SPARQL 1.1 Protocol for researchers"},
    {"name": "graph store", "description": "SPARQL 1.1 Graph Store HTTP Protocol"},
    {"name": "operations", "description": "health and metrics"},
]


def _open_runtime(settings: Settings, store: Store) -> Runtime:
    """Array store, job queue, ingestor and worker pool under the data directory, and the web parts."""
    data = settings.data_dir or tempfile.mkdtemp(prefix="taskkb-")  # a throwaway server still queues jobs
    arrays = ArrayStore(os.path.join(data, "arrays"))
    ingestor = Ingestor(store, arrays)
    jobs = JobQueue(os.path.join(data, "jobs.sqlite"))
    workers = WorkerPool(jobs, ingestor, processes=settings.worker_processes, max_bytes=settings.max_body_bytes)
    guard = QueryGuard(settings.sparql_workers, settings.sparql_timeout, settings.sparql_max_rows)
    cache = ResponseCache(lambda: _jobs_version(jobs))
    return Runtime(settings=settings, store=store, arrays=arrays, jobs=jobs, ingestor=ingestor, workers=workers,
                   guard=guard, cache=cache, metrics=Metrics())


def _jobs_version(jobs: JobQueue) -> Any:
    counts = dict(jobs.counts())
    return tuple(sorted((str(k), int(v)) for k, v in counts.items() if str(k) not in ("queued", "running")))


def create_app(settings: Settings | None = None, store: Store | None = None) -> FastAPI:
    """The taskkb web app over ``store`` (opened from ``settings`` when not given)."""
    settings = settings or Settings.from_env()
    configure_logging()
    owns_store = store is None
    if store is None:
        store = open_store(settings.store, settings.data_dir)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.workers.start()
        if settings.load_bundled:
            from app.commands.serve import load_bundled

            load_bundled(app)
        yield
        app.state.workers.stop()
        app.state.guard.shutdown()
        if owns_store:
            store.close()

    app = FastAPI(title="taskkb", version="0.1.0", description=DESCRIPTION, openapi_tags=TAGS, lifespan=lifespan)
    runtime = _open_runtime(settings, store)
    app.state.runtime = runtime
    # the untyped names, until every route takes its dependencies from app.deps
    for name in ("settings", "store", "arrays", "jobs", "ingestor", "workers", "guard", "cache", "metrics"):
        setattr(app.state, name, getattr(runtime, name))

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, exc: HTTPException):
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        return error_response(request, exc.status_code, detail, headers=getattr(exc, "headers", None))

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError):
        first = exc.errors()[0] if exc.errors() else {}
        where = ".".join(str(p) for p in first.get("loc", ()))
        reason = first.get("msg", "invalid")
        return error_response(request, 422, f"{where}: {reason}", where=where, reason=reason)

    @app.exception_handler(StoreError)
    async def store_error(request: Request, exc: StoreError):
        return error_response(request, 503, f"the store did not answer: {exc}")

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception):
        log.exception("unhandled error", extra={"fields": {"path": request.url.path}})
        return error_response(request, 500, f"internal error ({type(exc).__name__}); see the server log")

    for module in (planner, tasks, demonstrations, sparql, graph_store, health):
        app.include_router(module.router)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["*"], expose_headers=["X-Request-ID", "Location"])
    app.add_middleware(ObservabilityMiddleware, metrics=app.state.metrics, max_body=settings.max_body_bytes,
                       log_requests=settings.log_requests)
    return app

