"""Response models of the learned tasks (``app/services/tasks.py``): the list and what can be done next."""

from __future__ import annotations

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


class AssistiveBrief(BaseModel):
    """An assistive action of a next node, with its constraint and support."""

    action: str = Field(description="assistive action(s), joined by ','")
    constraint: str | None
    support: int


class NextNode(BaseModel):
    """A task-graph node whose predecessors are all done."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"node": "screw_table_leg1", "primitive": "screw_table_leg1", "role": "main", "motion": "screw",
         "object": "table_leg1", "paired_with": "hold_table_top@screw_table_leg1",
         "assistive": [{"action": "hold_table_top", "constraint": "meantime", "support": 2}]}]})

    node: str
    primitive: str | None
    role: str | None
    motion: str | None
    object: str | None
    paired_with: str | None
    assistive: list[AssistiveBrief] = Field(default_factory=list)
