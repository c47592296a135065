"""Response models of the skill library (``app/services/skills.py``): primitives and assistive actions.

The field names of :class:`PrimitiveOut` and :class:`AssistiveOut` follow the paper's two example
answers (section IV.C): ``action: (name, type)``, ``motion: [name]``, ``object: [name]``,
``trajectory: [list]``, ``assistiveType: [type]``, ``assistiveAction: [action]``.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

_TRAJ = [[0.01, -0.02, 0.11], [0.012, -0.019, 0.108]]


class ActionRef(BaseModel):
    """An action primitive by name and kind (the paper's ``action: (name, type)``)."""

    name: str = Field(description="primitive name, motion_object (e.g. hold_table_top)")
    type: str = Field(description="'main action', 'assistive action' or 'joint action'")


class NameRef(BaseModel):
    """A motion or object by name (the paper's ``motion: [name]``, ``object: [name]``)."""

    name: str


class Duration(BaseModel):
    """How long a primitive's occurrences took, over the demonstrations of its task."""

    mean: float = Field(description="seconds")
    min: float
    max: float


class PrimitiveOut(BaseModel):
    """An action primitive of the skill library (the paper's first example answer)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "action": {"name": "hold_table_top", "type": "assistive action"},
        "motion": {"name": "hold"}, "object": {"name": "table_top"}, "trajectory": _TRAJ,
        "role": "assistant", "count": 4, "duration": {"mean": 5.3, "min": 5.07, "max": 5.43},
        "task": "ikea_lack", "iri": "https://taskkb.org/data/task/ikea_lack#primitive-hold_table_top",
        "trajectory_id": "task/ikea_lack/hold_table_top/trajectory",
    }]})

    action: ActionRef
    motion: NameRef
    object: NameRef
    trajectory: list[list[float]] = Field(
        description="mean wrist path (50 points, x y z metres) in the object's frame, time-normalised; "
                    "empty when the task was learned from segments only (no tracks)")
    role: str = Field(description="main | assistant | joint")
    count: int = Field(description="occurrences over all demonstrations of the task")
    duration: Duration
    task: str
    iri: str
    trajectory_id: str | None = Field(None, description="GET /trajectories/{id}: mean and std arrays")


class AssistivePair(BaseModel):
    """One cooperative pair of a main action."""

    action: str = Field(description="the assistive action, or the sequence's names joined by ','")
    actions: list[str] = Field(description="the assistive actions in time order")
    constraint: str | None = Field(description="prior | meantime (the one that held in most demonstrations)")
    allen: str = Field(description="the most common Allen relation of the assistive span to the main action")
    support: int = Field(description="demonstrations in which the constraint held")
    prior_support: int = 0
    meantime_support: int = 0
    demonstrations: list[str] = Field(default_factory=list, description="where the pair was observed")


class TypeRef(BaseModel):
    """The headline pair's temporal constraint (the paper's ``assistiveType: [type]``)."""

    type: str


class AssistiveActionRef(BaseModel):
    """The headline pair's assistive action (the paper's ``assistiveAction: [action]``)."""

    action: str


class AssistiveOut(BaseModel):
    """A main action with its assistive actions (the paper's second example answer)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "action": {"name": "screw_table_leg1", "type": "main action"},
        "motion": {"name": "screw"}, "object": {"name": "table_leg1"}, "trajectory": _TRAJ,
        "assistiveType": {"type": "meantime"}, "assistiveAction": {"action": "hold_table_top"},
        "task": "ikea_lack", "role": "main",
        "assistive": [
            {"action": "hold_table_top", "actions": ["hold_table_top"], "constraint": "meantime",
             "allen": "contains", "support": 2, "prior_support": 0, "meantime_support": 2,
             "demonstrations": ["lack-example-101-00", "lack-example-101-01"]},
            {"action": "grasp_table_leg1,move_table_leg1_by_assistant,handover_table_leg1",
             "actions": ["grasp_table_leg1", "move_table_leg1_by_assistant", "handover_table_leg1"],
             "constraint": "prior", "allen": "before", "support": 2, "prior_support": 2, "meantime_support": 0,
             "demonstrations": ["lack-example-101-00", "lack-example-101-01"]},
        ],
    }]})

    action: ActionRef
    motion: NameRef
    object: NameRef
    trajectory: list[list[float]]
    assistiveType: TypeRef | None = Field(description="the headline pair's constraint")  # noqa: N815 - the paper's name
    assistiveAction: AssistiveActionRef | None = Field(description="the headline pair's assistive action")  # noqa: N815
    assistive: list[AssistivePair] = Field(description="every pair, best supported first")
    task: str
    role: str
