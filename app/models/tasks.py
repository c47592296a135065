"""Response models of the learned tasks (``app/services/tasks.py``): the list and what can be done next."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class TaskSummary(BaseModel):
    """A learned task: how many demonstrations, primitives and cooperative pairs it has."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"task": "ikea_lack", "demonstrations": 2, "primitives": 11, "pairs": 6,
         "iri": "https://taskkb.org/data/task/ikea_lack#task"}]})

    task: str
    demonstrations: int
    primitives: int
    pairs: int
    iri: str


class NextNode(BaseModel):
    """An action that can be done next (``GET /tasks/{task}/next``), with the robot's side of it."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "screw_table_leg1", "primitive": "screw_table_leg1", "role": "main", "agents": ["main"],
         "motion": "screw", "object": "table_leg1", "paired_with": "hold_table_top@screw_table_leg1",
         "duration": 4.1, "ready": False, "prepare": [], "sustain": ["hold_table_top@screw_table_leg1"],
         "sustains": None}]})

    id: str = Field(description="the task-graph node id (the same key as the nodes of /graph)")
    primitive: str | None
    role: str | None = Field(description="who does it: main, assistant (the robot) or joint (both)")
    agents: list[str] = Field(description="the agents it occupies while it runs")
    motion: str | None
    object: str | None
    paired_with: str | None
    duration: float | None = Field(description="its mean duration in the demonstrations, seconds")
    ready: bool = Field(description="it may start now: nothing to prepare, and every sustain action is running")
    prepare: list[str] = Field(description="prior assistive actions not yet done, in order: they end before it starts")
    sustain: list[str] = Field(description="meantime actions that must be running while it runs (start them first)")
    sustains: str | None = Field(description="for a meantime action: the main action it must run around; "
                                             "it ends once that action is done")


class TaskVariant(BaseModel):
    """A variant of a task: its demonstrations with one part set, and the model learned from them."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": "table_leg1+table_leg2", "parts": ["table_leg1", "table_leg2"], "demonstrations": 4,
         "demo_ids": ["d1", "d2", "d3", "d4"], "primary": True, "model": {"task": "ikea_lack", "nodes": []}}]})

    id: str = Field(description="the variant id (its parts joined by '+'): ?variant= of /graph and /next")
    parts: list[str] = Field(description="the objects of role part its demonstrations act on")
    demonstrations: int
    demo_ids: list[str]
    primary: bool = Field(description="the task's model (most demonstrations; then more parts)")
    model: dict[str, Any] = Field(description="its task model, as /graph?format=json&variant= answers it")
