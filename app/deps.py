"""Typed FastAPI dependencies: what a route may use, by type, instead of ``request.app.state.<x>``.

``create_app`` opens everything once and keeps it in one :class:`Runtime` on ``app.state.runtime``;
a route declares what it needs (``store: StoreDep``) and FastAPI hands it over. This follows the
``deps.py`` of FastAPI's full-stack template.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request

from app.cache import ResponseCache
from app.observability import Metrics
from app.protocol.guards import QueryGuard
from app.services.sparql_pool import QueryPool
from ingest.jobs import JobQueue
from ingest.pipeline import Ingestor
from ingest.worker import WorkerPool
from ontology.arrays import ArrayStore
from ontology.settings import DataDir, Settings
from ontology.store import Store


@dataclass
class Runtime:
    """Everything a running app holds open: one per ``create_app``."""

    settings: Settings
    data: DataDir  #: the data directory (a throwaway one when the settings name none)
    store: Store
    arrays: ArrayStore
    jobs: JobQueue
    ingestor: Ingestor
    workers: WorkerPool
    guard: QueryGuard
    cache: ResponseCache
    metrics: Metrics
    #: researcher SPARQL in killable processes (every store of ours: checkpoints, or a server's handle);
    #: None: the guard's threads (a store given to ``create_app`` that neither checkpoints nor is shared)
    sparql_pool: QueryPool | None = None
    scratch: bool = False  #: ``data`` is a temporary directory of this runtime's own, removed when it stops


# The dependencies are ``async def``: FastAPI runs a plain ``def`` dependency in its thread pool, a
# thread hop (and a capacity-limiter round) per dependency per request for an attribute lookup.

def _runtime(request: Request) -> Runtime:
    return request.app.state.runtime


async def get_runtime(request: Request) -> Runtime:
    """The app's :class:`Runtime` (set by ``create_app``)."""
    return _runtime(request)


async def get_settings(request: Request) -> Settings:
    """The app's :class:`Settings`."""
    return _runtime(request).settings


async def get_store(request: Request) -> Store:
    """The knowledge store."""
    return _runtime(request).store


async def get_arrays(request: Request) -> ArrayStore:
    """The trajectory array store."""
    return _runtime(request).arrays


async def get_jobs(request: Request) -> JobQueue:
    """The durable ingest job queue."""
    return _runtime(request).jobs


async def get_workers(request: Request) -> WorkerPool:
    """The ingest worker pool."""
    return _runtime(request).workers


async def get_guard(request: Request) -> QueryGuard:
    """The researcher-query guard (timeout, workers, result cap)."""
    return _runtime(request).guard


async def get_pool(request: Request) -> QueryPool | None:
    """The SPARQL worker processes, or None when the store can be read neither through checkpoints nor
    from another process."""
    return _runtime(request).sparql_pool


async def get_cache(request: Request) -> ResponseCache:
    """The cache of canned answers."""
    return _runtime(request).cache


async def get_metrics(request: Request) -> Metrics:
    """The request metrics."""
    return _runtime(request).metrics


RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]
ArraysDep = Annotated[ArrayStore, Depends(get_arrays)]
JobsDep = Annotated[JobQueue, Depends(get_jobs)]
WorkersDep = Annotated[WorkerPool, Depends(get_workers)]
GuardDep = Annotated[QueryGuard, Depends(get_guard)]
PoolDep = Annotated[QueryPool | None, Depends(get_pool)]
CacheDep = Annotated[ResponseCache, Depends(get_cache)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]
