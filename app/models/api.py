"""Pydantic models of the service's own responses: errors, health, jobs, SPARQL results (for OpenAPI)."""

from __future__ import annotations

from typing import Any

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


class Health(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"status": "ok", "store": "reachable", "backend": "oxigraph", "queue_depth": 0,
         "jobs": {"done": 3}}]})

    status: str = Field(description="`ok`, or `degraded` when the store does not answer")
    store: str = Field(description="`reachable` or `unreachable`")
    backend: str = Field(description="the store backend class")
    queue_depth: int = Field(description="ingest jobs waiting or running")
    jobs: dict[str, int] = Field(default_factory=dict, description="jobs by state")


class JobAccepted(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"job": "9c1e4b", "demo_id": "lack-101-00", "state": "queued"}]})

    job: str = Field(description="job id: poll GET /jobs/{job}")
    demo_id: str = Field(description="the demonstration the upload will become")
    state: str = Field(description="queued | running | done | failed")


class JobView(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "9c1e4b", "demo_id": "lack-101-00", "state": "done", "error": None}]})

    id: str
    demo_id: str | None = None
    state: str = Field(description="queued | running | done | failed")
    error: Any = Field(None, description="why a failed job failed")
    detail: dict[str, Any] = Field(default_factory=dict, description="everything else the queue records")


class Deleted(BaseModel):
    deleted: str = Field(description="the id that no longer exists")


class SparqlJsonResults(BaseModel):
    """The SPARQL 1.1 Query Results JSON Format (SELECT or ASK), for documentation only."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"head": {"vars": ["name"]}, "results": {"bindings": [{"name": {"type": "literal", "value": "hold_table_top"}}]}}]})

    head: dict[str, Any]
    results: dict[str, Any] | None = None
    boolean: bool | None = None
