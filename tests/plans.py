"""Solving the planning exports with the real Aries planner (unified-planning + up-aries) and checking
the plans against a model's temporal constraints; shared by the export and the HTTP tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ingest.export.durative import UNIT
from ingest.export.planning import action_names


def aries(files: dict[str, str], tmp_path: Path) -> Any:
    """Write the domain and problem files, parse them with unified-planning and solve with Aries."""
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    get_environment().credits_stream = None
    paths = []
    for name, text in files.items():
        (tmp_path / name).write_text(text)
        paths.append(str(tmp_path / name))
    domain = next(p for p in paths if Path(p).name.startswith("domain"))
    problem = next(p for p in paths if Path(p).name.startswith("problem"))
    prob = PDDLReader().parse_problem(domain, problem)
    with OneshotPlanner(name="aries") as planner:
        result = planner.solve(prob)
    assert result.plan is not None, result.status
    return result.plan


def schedule(model: dict[str, Any], plan: Any) -> dict[str, tuple[float, float]]:
    """A temporal plan as node -> (start, end) in seconds; every node exactly once."""
    back = action_names(model)
    out: dict[str, tuple[float, float]] = {}
    for start, action, duration in plan.timed_actions:
        node = back[action.action.name]
        assert node not in out, f"{node} planned twice"
        s = float(start) * UNIT
        out[node] = (s, s + float(duration) * UNIT)
    assert sorted(out) == sorted(n["id"] for n in model["nodes"]), "every node planned once"
    return out


def check_temporal_plan(model: dict[str, Any], plan: dict[str, tuple[float, float]]) -> None:
    """Every hold contains its screw, every prior / precedence source ends before its target starts,
    no agent does two things at once (a joint action occupies both)."""
    eps = 1e-6
    kinds = {c["kind"] for c in model["temporal"]["constraints"]}
    assert "meantime" in kinds and "prior" in kinds, kinds
    for c in model["temporal"]["constraints"]:
        a, b = plan[c["source"]], plan[c["target"]]
        if c["kind"] == "meantime":
            assert a[0] <= b[0] + eps and b[1] <= a[1] + eps, f"{c}: {a} does not contain {b}"
        else:
            assert a[1] <= b[0] + eps, f"{c}: {a} does not end before {b}"
    agents = {n["id"]: n["agents"] for n in model["temporal"]["nodes"]}
    for agent in ("main", "assistant"):
        spans = sorted(plan[v] for v, ag in agents.items() if agent in ag)
        for (s1, e1), (s2, e2) in zip(spans, spans[1:], strict=False):
            assert e1 <= s2 + eps, f"the {agent} does two things at once: {(s1, e1)} and {(s2, e2)}"


def check_hddl_plan(model: dict[str, Any], actions: list[str]) -> None:
    """A sequential HTN plan: every node once (a meantime assistive one as start and end), each hold's
    start before its screw before its end with no other hold started between, every other constraint
    in order."""
    back = action_names(model)
    meantime = model["temporal"]["meantime"]
    assert len(actions) == len(set(actions)), "every action once"
    ends = {a for a in actions if back[a] in meantime and a.endswith("_end")}
    at = {back[a]: k for k, a in enumerate(actions) if a not in ends}
    end = {back[a]: k for k, a in enumerate(actions) if a in ends}
    assert sorted(at) == sorted(n["id"] for n in model["nodes"])
    for c in model["temporal"]["constraints"]:
        if c["kind"] == "meantime":
            assert at[c["source"]] < at[c["target"]] < end[c["source"]], c
            inside = actions[at[c["source"]] + 1:end[c["source"]]]
            assert not any(back[a] in meantime for a in inside), (c, inside)
        else:
            assert end.get(c["source"], at[c["source"]]) < at[c["target"]], c
