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
