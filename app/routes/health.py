"""``/health`` (store reachable, queue depth) and ``/metrics`` (Prometheus text)."""

from __future__ import annotations

import os

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, PlainTextResponse

from app.deps import GuardDep, JobsDep, MetricsDep, PoolDep, RuntimeDep, StoreDep
from app.models.health import Health
from ingest.jobs import JobQueue

router = APIRouter(tags=["operations"])


def _job_counts(jobs: JobQueue) -> tuple[int, dict[str, int]]:
    return int(jobs.depth()), {str(k): int(v) for k, v in dict(jobs.counts()).items()}


@router.get("/health", response_model=Health, summary="liveness: store reachable, writes possible, ingest queue depth",
            responses={503: {"model": Health, "description": "degraded: the store does not answer, or writes fail"}})
def health(store: StoreDep, jobs: JobsDep, runtime: RuntimeDep) -> JSONResponse:
    """200 when the store answers and the data directory takes writes; 503 (`degraded`, with the
    `reason`) when not, while the ingest writer is waiting out a storage fault, or when a start-up
    check found damage it could not repair. `checks` lists what the start-up checks found."""
    ok = store.ping()
    reason = None if ok else "the store does not answer"
    if reason is None:
        reason = runtime.data.write_probe()
    if reason is None and runtime.workers.unrepaired:
        reason = runtime.workers.unrepaired[0]
    if reason is None and runtime.workers.degraded is not None:
        reason = runtime.workers.degraded if jobs.depth() else None  # nothing left to retry: cleared below
    if reason is None:
        runtime.workers.degraded = None
    depth, counts = _job_counts(jobs)
    body = Health(status="ok" if reason is None else "degraded", reason=reason,
                  store="reachable" if ok else "unreachable", backend=type(store).__name__, queue_depth=depth, jobs=counts,
                  checks=list(runtime.workers.problems), process=os.getpid())
    return JSONResponse(body.model_dump(exclude_none=True), status_code=200 if reason is None else 503)


@router.get("/metrics", summary="Prometheus metrics: requests, latencies, jobs, SPARQL guards",
            response_class=PlainTextResponse,
            responses={200: {"content": {"text/plain": {"example": 'taskkb_http_requests_total{method="GET",route="/health",status="200"} 3\n'}}}})
async def metrics(store: StoreDep, jobs: JobsDep, guard: GuardDep, pool: PoolDep,
                  recorded: MetricsDep) -> PlainTextResponse:
    """Requests and latencies by route, the store's liveness, the ingest queue and the SPARQL guards."""
    depth, counts = await run_in_threadpool(_job_counts, jobs)
    up = await run_in_threadpool(store.ping)
    timeouts, rejected = guard.timeouts, guard.rejected
    if pool is not None:
        timeouts, rejected = timeouts + pool.timeouts, rejected + pool.rejected
    gauges = {
        "taskkb_store_up": ("1 when the store answers.", {(): 1 if up else 0}),
        "taskkb_ingest_queue_depth": ("Ingest jobs waiting or running.", {(): depth}),
        "taskkb_ingest_jobs": ("Ingest jobs by state.", {(("state", k),): v for k, v in counts.items()}),
        "taskkb_sparql_timeouts_total": ("Researcher queries answered 503 after the timeout.", {(): timeouts}),
        "taskkb_sparql_rejected_total": ("Researcher queries refused because every worker was busy.",
                                         {(): rejected}),
        "taskkb_sparql_worker_deaths_total": ("Researcher queries whose worker process died (memory limit).",
                                              {(): pool.died if pool is not None else 0}),
    }
    return PlainTextResponse(recorded.render(gauges), media_type="text/plain; version=0.0.4")
