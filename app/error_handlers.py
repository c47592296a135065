"""One JSON error shape (``app.models.errors.ErrorBody``) for every failure the service reports: the
answer itself, its OpenAPI entries, and the app's exception handlers."""

from __future__ import annotations

import logging
import sqlite3
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from app.models.errors import ErrorBody
from ontology.store import StoreError, storage_fault

log = logging.getLogger("taskkb.app")


def error_response(request: Request, status: int, message: str, *, where: str | None = None,
                   reason: str | None = None, headers: dict[str, str] | None = None) -> JSONResponse:
    """An :class:`ErrorBody` answer with ``status``, carrying the request id."""
    rid = getattr(request.state, "request_id", None)
    body = ErrorBody(error=message, status=status, where=where, reason=reason, request_id=rid)
    return JSONResponse(body.model_dump(exclude_none=True), status_code=status, headers=headers)


def _insufficient_storage(request: Request, reason: str) -> JSONResponse:
    """507: the disk refused the write; nothing was accepted or changed, retry once there is room."""
    return error_response(request, 507, f"{reason}: nothing was written; retry later", reason=reason,
                          headers={"Retry-After": "30"})


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries for the error codes a route can answer."""
    text = {400: "malformed request", 401: "missing or wrong bearer token", 404: "no such resource",
            403: "a write without a token from another origin or host", 409: "conflict with what is stored",
            413: "request body or result too large",
            415: "unsupported media type", 422: "invalid input (field and reason named)",
            503: "timed out, busy, or the store is unreachable", 507: "the disk is full or read-only"}
    return {c: {"model": ErrorBody, "description": text.get(c, "error")} for c in codes}


def add_error_handlers(app: FastAPI) -> None:
    """Answer HTTP errors, invalid input (422, field and reason), an unreachable store (503) and
    anything unexpected (500, logged) with an :class:`ErrorBody`."""

    @app.exception_handler(HTTPException)  # Starlette's: FastAPI's own 404 / 405 too, not only ours
    async def http_error(request: Request, exc: HTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        return error_response(request, exc.status_code, detail, headers=getattr(exc, "headers", None))

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        first = exc.errors()[0] if exc.errors() else {}
        where = ".".join(str(p) for p in first.get("loc", ()))
        reason = first.get("msg", "invalid")
        return error_response(request, 422, f"{where}: {reason}", where=where, reason=reason)

    @app.exception_handler(StoreError)
    async def store_error(request: Request, exc: StoreError) -> JSONResponse:
        if (reason := storage_fault(exc)) is not None:
            return _insufficient_storage(request, reason)
        return error_response(request, 503, "the store did not answer: retry later", headers={"Retry-After": "5"})

    async def storage_or_unexpected(request: Request, exc: Exception) -> JSONResponse:
        # the job table or the arrays on a full disk; registered by class, so the answer is the last
        # word (the catch-all below re-raises to the server, which then drops the connection)
        if (reason := storage_fault(exc)) is not None:
            return _insufficient_storage(request, reason)
        return await unexpected(request, exc)

    app.add_exception_handler(OSError, storage_or_unexpected)  # type: ignore[arg-type]
    app.add_exception_handler(sqlite3.Error, storage_or_unexpected)  # type: ignore[arg-type]

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error", extra={"fields": {"path": request.url.path}})
        return error_response(request, 500, f"internal error ({type(exc).__name__}); see the server log")
