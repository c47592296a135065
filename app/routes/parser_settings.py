"""A task's parser settings over HTTP: ``GET`` (open) and ``PUT`` (token) ``/tasks/{task}/parser``,
and ``POST /tasks/{task}/reparse`` (token).

Uploads of the task (tracks/1) are parsed with them from then on; each demonstration's graph records
the settings it was made with (PROV-O). A reparse parses the task's kept recordings again with them,
one job per recording.
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, Path, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from app.auth import require_token
from app.deps import CacheDep, JobsDep, RuntimeDep, SettingsDep, StoreDep, WorkersDep
from app.error_handlers import error_response, responses
from app.models.parser_settings import ParserSettings, ParserSettingsIn, ReparseAccepted
from app.services import parser_settings as service
from ingest.formats import FormatError

router = APIRouter(tags=["tasks"])

_TASK = Path(..., description="the task name", examples=["ikea_lack"], pattern=r"^[A-Za-z0-9_.:\-]+$",
             max_length=200)


@router.get("/tasks/{task}/parser", response_model=ParserSettings, summary="the parser settings of a task",
            responses=responses(422))
def get_parser(runtime: RuntimeDep, store: StoreDep, task: str = _TASK) -> ParserSettings:
    """Every parser setting and the rule table the task's uploads are parsed with (the defaults until a PUT)."""
    return service.get(store, runtime.data.root, task)


@router.put("/tasks/{task}/parser", response_model=ParserSettings, dependencies=[Depends(require_token)],
            summary="set the parser settings of a task (token)", responses=responses(401, 422))
def put_parser(request: Request, body: ParserSettingsIn, runtime: RuntimeDep, store: StoreDep, cache: CacheDep,
               task: str = _TASK) -> ParserSettings | Response:
    """Store the task's settings (the settings not given keep their defaults) and rule table; later
    tracks/1 uploads of the task are parsed with them, by every worker and API process on the store.
    A bad setting is a 422 naming it; nothing changes."""
    try:
        out = service.put(store, runtime.data.root, task, body)
    except FormatError as exc:
        return error_response(request, 422, f"{exc.where}: {exc.reason}", where=exc.where, reason=exc.reason)
    cache.invalidate()  # the store changed (its settings graph): every process's cached answers go
    return out


@router.post("/tasks/{task}/reparse", response_model=ReparseAccepted, status_code=202,
             dependencies=[Depends(require_token)], summary="parse a task's kept recordings again (token)",
             responses=responses(401, 404, 422))
async def reparse(request: Request, store: StoreDep, jobs: JobsDep, workers: WorkersDep, settings: SettingsDep,
                  cache: CacheDep, task: str = _TASK) -> Response:
    """One job per stored tracks/1 recording of the task: parsed again with the task's current settings
    (`GET /tasks/{task}/parser`), replacing its demonstration; poll each on `GET /jobs/{job}`. The task's
    demonstrations that cannot be parsed again (uploaded as segments/1, or ingested before recordings
    were kept) are listed with why. 404 when the task has no demonstration."""
    out = await run_in_threadpool(service.reparse, store, jobs, workers, task, settings.max_body_bytes)
    if out is None:
        return error_response(request, 404, f"task {task!r} has no demonstration: GET /demonstrations lists them")
    await run_in_threadpool(cache.invalidate)
    return JSONResponse(out.model_dump(), status_code=202)
