"""The web console at ``/``: one page (``app/web/static/index.html``) whose script reads the same JSON
endpoints planners use (``/demonstrations``, ``/tasks/...``, ``/primitives``, ``/sparql``); its
views are addressed by the URL fragment (``/#/demo/{id}``, ``/#/task/{task}``, ``/#/skills``,
``/#/sparql``). Its files are served from ``/static`` (mounted in ``app/main.py``)."""

from __future__ import annotations

import json

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse

from app.services import sparql as sparql_service
from app.web import STATIC

router = APIRouter(include_in_schema=False)


@router.get("/")
async def console() -> FileResponse:
    """The console page (no data inside: the script fetches it)."""
    return FileResponse(STATIC / "index.html", media_type="text/html", headers={"Cache-Control": "no-cache"})


@router.get("/console")
async def console_alias() -> RedirectResponse:
    """``/console`` is where some look first."""
    return RedirectResponse("/", status_code=307)


@router.get("/console/examples.json")
async def examples() -> JSONResponse:
    """The SPARQL page's examples: the worked ones of ``app/web/static/examples.json`` (their
    prefixes prepended by the page), then the query cookbook's (``queries/cookbook``), whole."""
    doc = json.loads((STATIC / "examples.json").read_text())
    doc["examples"] = [{**e, "group": "worked"} for e in doc["examples"]]
    doc["examples"] += await run_in_threadpool(sparql_service.cookbook_examples)
    return JSONResponse(doc)
