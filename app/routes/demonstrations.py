"""Upload, list, inspect, draw and delete demonstrations; poll ingest jobs.

An upload's header is checked and the upload recorded durably (``ingest.jobs``) before the 202; the
worker pool then decodes and validates it (once, in a parser process), segments it, writes its named
graph and recomputes its task. ``?wait=true`` answers 201 once done, or the job's error (422 naming
the field, 409 for other content under a taken id) as the synchronous answer would.
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.encoders import jsonable_encoder
from fastapi.responses import JSONResponse
from starlette.datastructures import FormData

from app.auth import require_token
from app.cache import cached_json
from app.deps import CacheDep, JobsDep, SettingsDep, StoreDep, WorkersDep
from app.error_handlers import error_response, responses
from app.models.demonstrations import Deleted, DemoDetail, DemoPage, DemoPatch, DemoPatched, JobAccepted
from app.services import demonstrations as service
from app.services import tasks as task_service
from app.services.demonstrations import input_caps
from ingest.formats import FormatError
from ingest.jobs import Conflict, Job

router = APIRouter(tags=["demonstrations"])


def failed_job_response(request: Request, job: Job) -> Response:
    """A failed job's error as the synchronous answer: its problem's status, field and reason."""
    if job.problem is not None:
        return error_response(request, job.problem.status, job.error or "failed", where=job.problem.where,
                              reason=job.problem.reason)
    return error_response(request, 422, f"the demonstration could not be ingested: {job.error}",
                          where="", reason=job.error or "failed")

_DEMO = Path(..., description="the demonstration id", examples=["lack-example-101-00"])
_UPLOAD_DOC = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"type": "object", "description": "a tracks/1 or segments/1 document "
                                    "(JSON Schemas: `taskkb schemas DIR`)"},
                         "example": {"format": "segments/1", "demo_id": "demo-1", "task": "ikea_lack",
                                     "agents": {"h1": {"role": "main"}, "h2": {"role": "assistant"}},
                                     "segments": [{"agent": "h1", "hand": "h1.right", "motion": "screw",
                                                   "object": "table_leg1", "target": "table_top", "start": 1.0, "end": 4.0},
                                                  {"agent": "h2", "hand": "h2.left", "motion": "hold",
                                                   "object": "table_top", "start": 0.5, "end": 4.5}]}},
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary", "description": ".json or .npz; with `format`: the recording "
                 "file(s) in that importer's format (repeat the part for several files)"},
        "mapping": {"type": "string", "format": "binary", "description": "with `format`: the mapping/1 file (YAML or "
                    "JSON) that says which stream is which hand or object"},
        "format": {"type": "string", "description": "an importer: optitrack, c3d, rosbag, keypoints (or ?format=)"}}}},
    "application/octet-stream": {"schema": {"type": "string", "format": "binary", "description": "an .npz upload"}},
}}}


async def _payload(request: Request) -> tuple[bytes, str] | Response:
    ctype = (request.headers.get("content-type") or "").split(";")[0].strip().lower()
    fmt = request.query_params.get("format")
    if ctype == "multipart/form-data":
        form = await request.form()
        given = form.get("format")
        fmt = fmt or (given if isinstance(given, str) and given else None)
        if fmt is not None or form.get("mapping") is not None:  # a recording in an importer's format
            return await _import_payload(request, form, fmt)
        upload = form.get("file")
        if upload is None or isinstance(upload, str):
            return error_response(request, 422, "the multipart upload needs a `file` part", where="file", reason="missing")
        return await upload.read(), upload.filename or ""
    if fmt is not None:
        return error_response(request, 415, f"?format={fmt} needs multipart/form-data with the recording as `file` "
                              "part(s) and its mapping as a `mapping` part", where="format", reason="not multipart")
    body = await request.body()
    if ctype in ("application/json", "text/json", ""):
        return body, request.query_params.get("filename", "upload.json")
    if ctype in ("application/octet-stream", "application/x-npz", "application/zip"):
        return body, request.query_params.get("filename", "upload.npz")
    return error_response(request, 415, f"unsupported Content-Type {ctype!r}: send application/json, "
                          "multipart/form-data (field `file`) or application/octet-stream (.npz)")


async def _import_payload(request: Request, form: FormData, fmt: str | None) -> tuple[bytes, str] | Response:
    """A multipart upload of a recording in an importer's format (``format``), its file(s) and its
    ``mapping``, packed into one job payload (the worker converts it)."""
    names = ", ".join(service.importers())
    if fmt is None:
        return error_response(request, 422, f"a `mapping` part comes with a recording format: ?format= one of {names}",
                              where="format", reason="missing")
    mapping = form.get("mapping")
    if mapping is None or isinstance(mapping, str):
        return error_response(request, 422, f"an upload in the {fmt!r} format needs its mapping/1 file (YAML or JSON) "
                              "as a `mapping` part", where="mapping", reason="missing")
    files = [(u.filename or "recording", await u.read()) for u in form.getlist("file") if not isinstance(u, str)]
    try:
        return await run_in_threadpool(service.import_payload, fmt, await mapping.read(), mapping.filename or "mapping.json",
                                       files)
    except FormatError as exc:
        where = exc.where if exc.where in ("format", "file") else f"mapping.{exc.where}".rstrip(".")
        return error_response(request, 422, f"invalid upload: {exc}", where=where, reason=exc.reason)


@router.post("/demonstrations", status_code=202, response_model=JobAccepted, openapi_extra=_UPLOAD_DOC,
             dependencies=[Depends(require_token)], summary="upload a demonstration (token)",
             responses={201: {"model": Job, "description": "processed (with `?wait=true`)"},
                        **responses(401, 409, 413, 415, 422, 503)})
async def upload(
    request: Request, settings: SettingsDep, jobs: JobsDep, workers: WorkersDep, cache: CacheDep,
    wait: bool = Query(False, description="answer 201 once processed instead of 202 at once"),
    replace: bool = Query(False, description="replace a stored demonstration with the same id"),
    format: str | None = Query(None, description="a recording in an importer's format (optitrack, c3d, rosbag, "  # noqa: A002
                               "keypoints): multipart with `file` part(s) and a `mapping` part; converted by the worker"),
    timeout: float = Query(120.0, gt=0, le=600, description="with wait: seconds to wait before answering 202"),
) -> Response:
    """A tracks/1 or segments/1 document (JSON body, multipart `file`, or `.npz`). Its header (format,
    ids, declared counts) is checked before the answer; the worker validates the rest. A bad upload is
    422 naming the field and reason, other content under a taken id 409: at once with `?wait=true`,
    else as the failed job's `error` and `problem` on `GET /jobs/{id}`."""
    got = await _payload(request)
    if isinstance(got, Response):
        return got
    payload, filename = got
    try:
        job = await run_in_threadpool(jobs.submit, payload, filename, replace, settings.max_body_bytes,
                                      caps=input_caps(settings))
    except FormatError as exc:
        return error_response(request, 422, f"invalid demonstration: {exc}", where=exc.where, reason=exc.reason)
    except Conflict as exc:  # a queue that still decides at submit
        return error_response(request, 409, str(exc), where="demo_id", reason="exists with different content")
    location = {"Location": f"/jobs/{job.job}"}
    workers.notify()
    if wait:
        job = await run_in_threadpool(workers.wait, job.job, timeout)
        if job.state == "done":  # the writer's finish of the job already moved every cache's stamp
            return JSONResponse(jsonable_encoder(job), status_code=201, headers=location)
        if job.state == "failed":
            return failed_job_response(request, job)
    return JSONResponse(JobAccepted(job=job.job, demo_id=job.demo_id, state=job.state).model_dump(),
                        status_code=202, headers=location)


@router.get("/jobs/{job_id}", response_model=Job, summary="an ingest job's state", responses=responses(404))
async def job(request: Request, jobs: JobsDep,
              job_id: str = Path(..., description="the id POST /demonstrations answered")) -> Response:
    """The job's state (queued, running, done, failed), and why a failed one failed."""
    found = await run_in_threadpool(jobs.get, job_id)
    if found is None:
        return error_response(request, 404, f"unknown job {job_id!r}")
    return JSONResponse(jsonable_encoder(found))


@router.get("/demonstrations", response_model=DemoPage, summary="the stored demonstrations, paginated",
            responses=responses(422))
async def demonstrations(
    request: Request, store: StoreDep, cache: CacheDep,
    offset: int = Query(0, ge=0, le=10**9), limit: int = Query(50, ge=1, le=1000),
    task: str | None = Query(None, description="only this task", examples=["ikea_lack"]),
) -> Response:
    """The stored demonstrations (of one task, or of all) in id order, `limit` from `offset`."""
    return await cached_json(cache, request, lambda: service.list_demonstrations(store, offset, limit, task))


@router.get("/demonstrations/{demo_id}", response_model=DemoDetail, summary="a demonstration: segments and occurrences",
            responses=responses(404))
async def demonstration(request: Request, store: StoreDep, cache: CacheDep, demo_id: str = _DEMO) -> Response:
    """The demonstration's header, its segments and its per-agent action occurrences."""
    out = await cached_json(cache, request, lambda: service.get_demonstration(store, demo_id))
    return error_response(request, 404, f"unknown demonstration {demo_id!r}") if out is None else out


@router.get("/demonstrations/{demo_id}/timeline.svg", summary="a demonstration's timeline (SVG)",
            responses={200: {"content": {"image/svg+xml": {}}}, **responses(404)})
async def timeline(request: Request, store: StoreDep, demo_id: str = _DEMO) -> Response:
    """The segments per hand over time, as drawn by ``taskkb timeline``."""
    return await _timeline(request, store, demo_id, "svg")


@router.get("/demonstrations/{demo_id}/timeline.png", summary="a demonstration's timeline (PNG)",
            responses={200: {"content": {"image/png": {}}}, **responses(404)})
async def timeline_png(request: Request, store: StoreDep, demo_id: str = _DEMO) -> Response:
    """The same picture as ``timeline.svg``, as PNG."""
    return await _timeline(request, store, demo_id, "png")


async def _timeline(request: Request, store: StoreDep, demo_id: str, fmt: str) -> Response:
    picture = await run_in_threadpool(service.demonstration_timeline, store, demo_id, fmt)
    if picture is None:
        return error_response(request, 404, f"unknown demonstration {demo_id!r}")
    return Response(picture, media_type="image/svg+xml" if fmt == "svg" else "image/png")


@router.delete("/demonstrations/{demo_id}", response_model=Deleted, dependencies=[Depends(require_token)],
               summary="delete a demonstration and recompute its task (token)", responses=responses(401, 404))
async def delete(request: Request, workers: WorkersDep, cache: CacheDep, demo_id: str = _DEMO) -> Response:
    """The demonstration's graph and arrays go; its task is recomputed from the others."""
    try:
        found = await run_in_threadpool(workers.delete, demo_id)
    finally:
        await run_in_threadpool(cache.invalidate)  # a write to the job database: not on the event loop
    if not found:
        return error_response(request, 404, f"unknown demonstration {demo_id!r}")
    return JSONResponse(Deleted(deleted=demo_id).model_dump())


@router.patch("/demonstrations/{demo_id}", response_model=DemoPatched, dependencies=[Depends(require_token)],
              summary="set a demonstration aside or restore it; its task is recomputed (token)",
              responses=responses(401, 404, 409, 422))
async def patch(request: Request, body: DemoPatch, workers: WorkersDep, store: StoreDep, cache: CacheDep,
                demo_id: str = _DEMO) -> Response:
    """`{"excluded": true}` leaves the demonstration out of its task's skill library and model (an odd
    demonstration that disagrees with the others); `{"excluded": false}` takes it back. It stays stored
    either way. 409 when it is the last demonstration of its task not set aside."""
    try:
        rec = await run_in_threadpool(workers.set_excluded, demo_id, body.excluded)
    except ValueError as exc:
        return error_response(request, 409, str(exc), where="excluded", reason="a task needs one demonstration")
    finally:
        await run_in_threadpool(cache.invalidate)
    if rec is None:
        return error_response(request, 404, f"unknown demonstration {demo_id!r}: GET /demonstrations lists them")
    model = await run_in_threadpool(task_service.task_model, store, rec["task"])
    aside = list((model or {}).get("excluded", []))
    return JSONResponse(DemoPatched(demo_id=demo_id, task=rec["task"], excluded=demo_id in aside,
                                    excluded_in_task=aside).model_dump())
