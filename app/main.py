"""The app factory: ``create_app(settings) -> FastAPI``.

It opens one :class:`~app.deps.Runtime` (store, array store, job queue, worker pool, guards, cache,
metrics) and registers the routes (``app/routes``, thin over ``app/services``) and the error
handlers; routes take what they need from the runtime through the typed dependencies of
``app/deps.py``.
"""

from __future__ import annotations

import logging
import os
import shutil
import sys
import tempfile
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles

from app import __version__
from app.cache import CachedAnswers, ResponseCache, warm_around
from app.deps import Runtime
from app.error_handlers import add_error_handlers
from app.observability import Metrics, ObservabilityMiddleware, configure_logging
from app.protocol.guards import QueryGuard
from app.routes import (
    console,
    demonstrations,
    docs,
    graph_store,
    health,
    parser_settings,
    skills,
    sparql,
    tasks,
)
from app.services.demonstrations import input_caps, load_bundled
from app.services.sparql_pool import QueryPool
from app.web import STATIC, STATIC_URL
from ingest.pipeline import Ingestor
from ingest.worker import WorkerPool, open_queue
from ontology.arrays import ArrayStore
from ontology.processes import die_with_parent, return_freed_memory
from ontology.settings import DataDir, Settings
from ontology.store import Store, StoreError, open_store
from ontology.tbox import ensure_tbox

log = logging.getLogger("taskkb")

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


def open_runtime(settings: Settings, store: Store) -> Runtime:
    """Array store, job queue, ingestor and worker pool under the data directory, and the web parts."""
    scratch = settings.layout is None
    data = settings.layout or DataDir(tempfile.mkdtemp(prefix="taskkb-"))  # a throwaway server still queues jobs
    arrays = ArrayStore(data.arrays)
    ingestor = Ingestor(store, arrays, min_node_support=settings.min_node_support,
                        cache_demos=settings.writer_cache_demos, cache_tasks=settings.writer_cache_tasks)
    jobs = open_queue(settings.queue, data.jobs, settings.queue_lease)
    store.version_source = jobs.version  # every writer counts there: lookups memoised across processes
    from app.services.parser_settings import settings_dir

    workers = WorkerPool(jobs, ingestor, processes=settings.worker_processes, max_bytes=settings.max_body_bytes,
                         parser_dir=settings_dir(data.root),  # PUT /tasks/{task}/parser
                         recordings_dir=settings.recordings_dir(data),  # POST /tasks/{task}/reparse
                         caps=input_caps(settings),  # checked in the parser processes
                         nice=settings.writer_nice,  # lookups first
                         learner_process=settings.learner_process)
    guard = QueryGuard(settings.sparql_workers, settings.sparql_timeout, settings.sparql_max_rows)
    cache = ResponseCache(jobs.version, on_invalidate=jobs.bump_version)
    workers.publish = warm_around(cache, settings.cache_warm_answers)  # answers current with each upload
    pool = None
    if store.snapshot_aware or store.shared:  # other processes can read it: evaluate where a query can be killed
        pool = QueryPool(store, data.sparql_checkpoints, workers=settings.sparql_workers, queue=settings.sparql_queue,
                         per_client=settings.sparql_per_client, timeout=settings.sparql_timeout,
                         update_timeout=settings.sparql_update_timeout, max_rows=settings.sparql_max_rows,
                         memory_mb=settings.sparql_memory_mb, lazy=scratch,  # a throwaway server: at its first query
                         nice=settings.sparql_nice)  # planner lookups first
    return Runtime(settings=settings, data=data, store=store, arrays=arrays, jobs=jobs, ingestor=ingestor,
                   workers=workers, guard=guard, cache=cache, metrics=Metrics(), sparql_pool=pool,
                   scratch=scratch)



def create_app(settings: Settings | None = None, store: Store | None = None) -> FastAPI:
    """The taskkb web app over ``store`` (opened from ``settings`` when not given)."""
    settings = settings or Settings()
    configure_logging()
    return_freed_memory()  # process-wide: RocksDB's flushed memtables go back to the OS (ontology.processes)
    # process-wide: the ingest writer thread (learning, RDF building) hands the interpreter to the event
    # loop after this long instead of Python's 5 ms, per handoff (bench/bench_lookup_cpu.py measures it)
    sys.setswitchinterval(settings.switch_interval_ms / 1000)
    owns_store = store is None
    if store is None:
        store = open_store(settings.store, settings.data_dir, settings=settings, check=True)  # damaged files found now
    runtime = open_runtime(settings, store)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        try:
            ensure_tbox(runtime.store)  # class questions over /sparql need the hierarchy in data:tbox
        except StoreError as exc:  # a remote store that is down: serve anyway, /health says 503
            log.warning("could not write the TBox graph: %s", exc)
        if settings.serve_ingest:
            runtime.workers.start()
        if runtime.sparql_pool is not None:
            runtime.sparql_pool.start()
        if settings.load_bundled:
            load_bundled(runtime.store, runtime.jobs, runtime.workers)
        yield
        steps = [runtime.workers.stop, runtime.guard.shutdown]
        if runtime.sparql_pool is not None:
            steps.append(runtime.sparql_pool.stop)
        steps.append(runtime.jobs.close)
        if owns_store:
            steps.append(runtime.store.close)
        for step in steps:  # each one, even when another fails (a full disk refuses the last flush)
            try:
                step()
            except Exception:  # noqa: BLE001 - logged; what was committed is on disk already
                log.exception("shutdown step %s failed", getattr(step, "__qualname__", step))
        if runtime.scratch:  # a throwaway server's job directory goes with it
            shutil.rmtree(runtime.data.root, ignore_errors=True)

    # /docs and /redoc come from app/routes/docs.py (vendored assets, no CDN)
    app = FastAPI(title="taskkb", version=__version__, description=DESCRIPTION, openapi_tags=TAGS, lifespan=lifespan,
                  docs_url=None, redoc_url=None)
    app.state.runtime = runtime  # read by app.deps only
    add_error_handlers(app)
    for module in (skills, tasks, parser_settings, demonstrations, sparql, graph_store, health, docs, console):
        app.include_router(module.router)
    app.mount(STATIC_URL, StaticFiles(directory=STATIC), name="static")
    app.openapi = docs.bearer_openapi(app)  # type: ignore[method-assign]
    app.add_middleware(CachedAnswers, cache=runtime.cache)  # innermost: CORS and metrics still apply
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["*"], expose_headers=["X-Request-ID", "Location"])
    app.add_middleware(ObservabilityMiddleware, metrics=runtime.metrics, max_body=settings.max_body_bytes,
                       log_requests=settings.log_requests)
    return app


#: The environment variable through which ``taskkb serve --workers N`` hands its resolved settings
#: (flags over environment over defaults, the token settled) to each of its API processes.
SETTINGS_ENV = "TASKKB_SERVE_SETTINGS"
#: ... and the pid of ``taskkb serve`` itself: each API process ends when it dies (even by ``kill -9``).
PARENT_ENV = "TASKKB_SERVE_PARENT"
#: Seconds an API process whose ``taskkb serve`` died has for its clean shutdown before it exits anyway.
ORPHAN_GRACE = 30.0


def app_from_environment() -> FastAPI:
    """The app of one API process of ``taskkb serve --workers N`` (uvicorn's factory, imported by name
    in each process): the settings the command resolved, read from :data:`SETTINGS_ENV` and removed
    from this process's environment (the parser processes it starts need not carry the token). It
    ends with ``taskkb serve``: when that process dies it shuts down as on SIGTERM (its queue closed),
    within :data:`ORPHAN_GRACE` seconds (:func:`ontology.processes.die_with_parent`)."""
    raw = os.environ.pop(SETTINGS_ENV, None)
    if (parent := os.environ.pop(PARENT_ENV, None)) is not None:
        die_with_parent(int(parent), grace=ORPHAN_GRACE)
    return create_app(Settings.model_validate_json(raw) if raw else Settings())
