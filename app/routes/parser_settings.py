"""A task's parser settings over HTTP: ``GET`` (open) and ``PUT`` (token) ``/tasks/{task}/parser``.

Uploads of the task (tracks/1) are parsed with them from then on; each demonstration's graph records
the settings it was made with (PROV-O). Re-parsing the demonstrations already stored is not offered:
the store keeps their segments, not their recordings.
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, Path, Request, Response

from app.auth import require_token
from app.deps import RuntimeDep
from app.error_handlers import error_response, responses
from app.models.parser_settings import ParserSettings, ParserSettingsIn
from app.services import parser_settings as service
from ingest.formats import FormatError

router = APIRouter(tags=["tasks"])

_TASK = Path(..., description="the task name", examples=["ikea_lack"], pattern=r"^[A-Za-z0-9_.:\-]+$",
             max_length=200)


@router.get("/tasks/{task}/parser", response_model=ParserSettings, summary="the parser settings of a task",
            responses=responses(422))
def get_parser(runtime: RuntimeDep, task: str = _TASK) -> ParserSettings:
    """Every parser setting and the rule table the task's uploads are parsed with (the defaults until a PUT)."""
    return service.get(runtime.data.root, task)


@router.put("/tasks/{task}/parser", response_model=ParserSettings, dependencies=[Depends(require_token)],
            summary="set the parser settings of a task (token)", responses=responses(401, 422))
def put_parser(request: Request, body: ParserSettingsIn, runtime: RuntimeDep, task: str = _TASK) -> ParserSettings | Response:
    """Store the task's settings (the settings not given keep their defaults) and rule table; later
    tracks/1 uploads of the task are parsed with them. A bad setting is a 422 naming it; nothing changes."""
    try:
        return service.put(runtime.data.root, task, body)
    except FormatError as exc:
        return error_response(request, 422, f"{exc.where}: {exc.reason}", where=exc.where, reason=exc.reason)
