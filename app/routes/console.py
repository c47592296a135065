"""The web console at ``/``: one page (``app/web/static/index.html``) whose script reads the same JSON
endpoints planners use (``/demonstrations``, ``/tasks/...``, ``/primitives``, ``/sparql``); its
views are addressed by the URL fragment (``/#/demo/{id}``, ``/#/task/{task}``, ``/#/skills``,
``/#/sparql``). Its files are served from ``/static`` (mounted in ``app/main.py``)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import FileResponse, RedirectResponse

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
