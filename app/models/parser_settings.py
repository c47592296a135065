"""The parser settings of a task (``app/services/parser_settings.py``): what ``GET`` answers and ``PUT`` takes."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class ParserSettingsIn(BaseModel):
    """``PUT /tasks/{task}/parser``: settings (``ParserConfig`` fields; the others keep their defaults)
    and, optionally, the task's rule table (``rules/1``; null: the LACK table)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"settings": {"inhand_distance": 0.06, "min_duration": 0.25}, "rules": None}]})

    settings: dict[str, Any] = Field(default_factory=dict, description="parser setting name -> value")
    rules: dict[str, Any] | None = Field(None, description="a rules/1 table; null for the default (LACK) table")


class ParserSettings(BaseModel):
    """A task's parser settings: every setting with its value, the rule table, and whether the task has
    its own (``custom``) or uses the defaults."""

    task: str
    custom: bool = Field(description="the task has settings of its own (PUT); false: the defaults")
    settings: dict[str, Any] = Field(description="every ParserConfig setting and its value")
    rules: dict[str, Any] = Field(description="the rules/1 table uploads of this task are parsed with")


class ReparseJob(BaseModel):
    """One re-parse job: poll ``GET /jobs/{job}``."""

    job: str = Field(description="job id: poll GET /jobs/{job}")
    demo_id: str
    state: str = Field(description="queued | running | done | failed")


class NotReparsable(BaseModel):
    """A demonstration of the task that cannot be parsed again, and why."""

    demo_id: str
    reason: str


class ReparseAccepted(BaseModel):
    """The 202 answer to ``POST /tasks/{task}/reparse``: one job per kept recording."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "task": "ikea_lack", "jobs": [{"job": "9c1e4b", "demo_id": "lack-sim-01", "state": "queued"}],
        "not_reparsable": [{"demo_id": "lack-example-101-00", "reason": "uploaded as segments/1: there is no "
                            "recording to parse"}]}]})

    task: str
    jobs: list[ReparseJob] = Field(description="one job per demonstration whose recording is kept")
    not_reparsable: list[NotReparsable] = Field(description="the task's other demonstrations, each with why")
