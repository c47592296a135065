"""One JSON error shape (``app.models.api.ErrorBody``) for every failure the service reports."""

from __future__ import annotations

from typing import Any

from fastapi import Request
from fastapi.responses import JSONResponse

from app.models.api import ErrorBody


def error_response(request: Request, status: int, message: str, *, where: str | None = None,
                   reason: str | None = None, headers: dict[str, str] | None = None) -> JSONResponse:
    rid = getattr(request.state, "request_id", None)
    body = ErrorBody(error=message, status=status, where=where, reason=reason, request_id=rid)
    return JSONResponse(body.model_dump(exclude_none=True), status_code=status, headers=headers)


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries for the error codes a route can answer."""
    text = {400: "malformed request", 401: "missing or wrong bearer token", 404: "no such resource",
            409: "conflict with what is stored", 413: "request body or result too large",
            415: "unsupported media type", 422: "invalid input (field and reason named)",
            503: "timed out, busy, or the store is unreachable"}
    return {c: {"model": ErrorBody, "description": text.get(c, "error")} for c in codes}
