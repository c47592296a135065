"""The one JSON error shape of every 4xx/5xx answer."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class ErrorBody(BaseModel):
    """Every 4xx/5xx answer: a message a person can act on, and where it applies when known."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"error": "unknown action 'screw_table_leg9'", "status": 404, "request_id": "3f2c9a0e1b7d4c55"}]})

    error: str = Field(description="what went wrong and how to fix it")
    status: int = Field(description="the HTTP status code")
    where: str | None = Field(None, description="the field or JSON path at fault, for bad input")
    reason: str | None = Field(None, description="the reason for `where`")
    request_id: str | None = Field(None, description="echoed in the X-Request-ID header and the logs")
