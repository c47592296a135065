"""Response models of the operations endpoints (``/health``)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class Health(BaseModel):
    """What ``/health`` answers: the store's reachability and the ingest queue."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"status": "ok", "store": "reachable", "backend": "oxigraph", "queue_depth": 0,
         "jobs": {"done": 3}}]})

    status: str = Field(description="`ok`, or `degraded` when the store does not answer or writes fail")
    reason: str | None = Field(None, description="why `degraded` (the disk is full, read-only, the store unreachable)")
    store: str = Field(description="`reachable` or `unreachable`")
    backend: str = Field(description="the store backend class")
    queue_depth: int = Field(description="ingest jobs waiting or running")
    jobs: dict[str, int] = Field(default_factory=dict, description="jobs by state")
    checks: list[str] = Field(default_factory=list, description="what the start-up checks found in the job database "
                              "and the store (repaired, or the `reason` when not); empty when all agreed")
    process: int | None = Field(None, description="the id of the API process that answered (one of "
                                "`taskkb serve --workers N`, all on one port)")
