"""Response models of the demonstrations and their ingest jobs (``app/services/demonstrations.py``)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class JobAccepted(BaseModel):
    """The 202 answer to an upload: the job to poll."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"job": "9c1e4b", "demo_id": "lack-101-00", "state": "queued"}]})

    job: str = Field(description="job id: poll GET /jobs/{job}")
    demo_id: str = Field(description="the demonstration the upload will become")
    state: str = Field(description="queued | running | done | failed")


class JobView(BaseModel):
    """An ingest job as the queue records it."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "9c1e4b", "demo_id": "lack-101-00", "state": "done", "error": None}]})

    id: str
    demo_id: str | None = None
    state: str = Field(description="queued | running | done | failed")
    error: Any = Field(None, description="why a failed job failed")
    detail: dict[str, Any] = Field(default_factory=dict, description="everything else the queue records")


class Deleted(BaseModel):
    """The answer to a delete."""

    deleted: str = Field(description="the id that no longer exists")


class DemoPatch(BaseModel):
    """A change to a stored demonstration (``PATCH /demonstrations/{id}``)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"excluded": True}]})

    excluded: bool = Field(description="true: set it aside (its task is recomputed without it); false: restore it")


class DemoPatched(BaseModel):
    """What a ``PATCH /demonstrations/{id}`` did."""

    demo_id: str
    task: str
    excluded: bool = Field(description="whether it is now set aside")
    excluded_in_task: list[str] = Field(description="every demonstration of its task now set aside")


class DemoSummary(BaseModel):
    """A stored demonstration, in a list."""

    demo_id: str
    task: str
    format: str = Field(description="tracks/1 or segments/1")
    content_hash: str
    duration: float = Field(description="seconds")
    occurrences: int
    ingested: datetime | None = Field(None, description="when it was ingested (ISO 8601, UTC: its graph's "
                                      "prov:generatedAtTime); null for graphs written before this was recorded")


class DemoPage(BaseModel):
    """A page of the stored demonstrations."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"total": 1, "offset": 0, "limit": 50, "items": [
            {"demo_id": "lack-example-101-00", "task": "ikea_lack", "format": "segments/1",
             "content_hash": "5d41...", "duration": 24.1, "occurrences": 12,
             "ingested": "2026-12-15T12:30:05.120000Z"}]}]})

    total: int
    offset: int
    limit: int
    items: list[DemoSummary]


class OccurrenceOut(BaseModel):
    """A per-agent action occurrence of a demonstration."""

    id: str
    primitive: str | None
    role: str
    motion: str
    object: str
    target: str | None = None
    start: float
    end: float
    agents: list[str]
    hands: list[str]
    trajectory_id: str | None = None


class DemoDetail(BaseModel):
    """A stored demonstration: its header, segments and occurrences."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"demo_id": "lack-example-101-00", "task": "ikea_lack", "format": "segments/1", "content_hash": "5d41...",
         "duration": 24.1, "ingested": "2026-12-15T12:30:05.120000Z", "agents": {"h1": {"role": "main", "kind": "human"}},
         "segments": [{"agent": "h1", "hand": "h1.right", "motion": "screw", "object": "table_leg1",
                       "start": 5.33, "end": 9.53}],
         "occurrences": [{"id": "o5", "primitive": "screw_table_leg1", "role": "main", "motion": "screw",
                              "object": "table_leg1", "target": "table_top", "start": 5.33, "end": 9.53,
                              "agents": ["h1"], "hands": ["h1.right"], "trajectory_id": None}]}]})

    demo_id: str
    task: str
    format: str = Field(description="tracks/1 or segments/1")
    content_hash: str
    duration: float = Field(description="seconds")
    ingested: datetime | None = Field(None, description="when it was ingested (ISO 8601, UTC: its graph's "
                                      "prov:generatedAtTime); null for graphs written before this was recorded")
    agents: dict[str, Any]
    segments: list[dict[str, Any]] = Field(description="the segments/1 segments (what the timeline is drawn from)")
    occurrences: list[OccurrenceOut] = Field(description="per-agent action occurrences (idle dropped, handovers joint)")
