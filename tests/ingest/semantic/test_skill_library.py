"""Occurrences, primitives, pairs and constraints of the skill library (paper section III.C)."""

from __future__ import annotations

import copy

from testdata import load

from ingest.formats import Segments
from ingest.pipeline import demo_facts
from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.pairs import find_pairs
from ingest.semantic.skill_library import skill_library


def _library(paths):
    demos = [load(p) for p in paths]
    return skill_library(demos[0].task, [demo_facts(d, {}) for d in demos]), demos


def test_two_handed_hold_is_one_occurrence(segments_doc):
    doc = copy.deepcopy(segments_doc)
    hold = next(s for s in doc["segments"] if s["motion"] == "hold")
    other = next(h for h in {s["hand"] for s in doc["segments"] if s["agent"] == hold["agent"]} if h != hold["hand"])
    doc["segments"].append({**hold, "hand": other, "start": hold["start"] + 0.5, "end": hold["end"] + 0.3})
    before = extract_occurrences(Segments.model_validate(segments_doc))
    after = extract_occurrences(Segments.model_validate(doc))
    holds = [o for o in after if o.motion == "hold" and o.start <= hold["start"] < o.end]
    assert len(after) == len(before)
    assert len(holds) == 1 and sorted(holds[0].hands) == sorted([hold["hand"], other])
    assert holds[0].end == hold["end"] + 0.3


def test_handover_is_one_joint_occurrence(truth_files):
    for path in truth_files:
        demo = load(path)
        occs = extract_occurrences(demo)
        segs = [s for s in demo.segments if s.motion == "handover"]
        handovers = [o for o in occs if o.motion == "handover"]
        assert handovers and all(o.role == "joint" and len(o.agents) == 2 for o in handovers)
        assert len(handovers) == len({(s.object, s.start) for s in segs})
        assert not any(o.motion == "idle" for o in occs)
        roles = {a: i.role for a, i in demo.agents.items()}
        assert all(o.role == roles[o.agents[0]] for o in occs if o.role != "joint")


def test_primitives_one_per_role_motion_object_with_stats(truth_files):
    lib, demos = _library(truth_files)
    keys = {o.key for d in demos for o in extract_occurrences(d)}
    assert len(lib.primitives) == len(keys)
    assert len(set(lib.names.values())) == len(keys)  # unique names
    hold = lib.primitives["hold_table_top"]
    assert hold.role == "assistant" and hold.action_type == "assistive action"
    durations = [o.duration for d in demos for o in extract_occurrences(d) if o.key == ("assistant", "hold", "table_top")]
    assert hold.count == len(durations) == len(hold.occurrences)
    assert hold.min_duration == min(durations) and hold.max_duration == max(durations)
    screw = lib.primitives["screw_table_leg1"]
    assert screw.action_type == "main action" and screw.motion == "screw" and screw.object == "table_leg1"
    assert lib.primitives["handover_table_leg1"].action_type == "joint action"


def test_same_motion_and_object_in_two_roles_get_predictable_names(truth_files):
    lib, _ = _library(truth_files)
    # both the assistant (to the handover) and the main operator (to the table top) move each leg
    assert lib.primitives["move_table_leg1"].role == "main"
    assert lib.primitives["move_table_leg1_by_assistant"].role == "assistant"


def test_lack_constraints(truth_files):
    lib, demos = _library(truth_files)
    by = {(p.main, p.assistive): p for p in lib.pairs}
    hold = by[("screw_table_leg1", ("hold_table_top",))]
    assert hold.constraint == "meantime"
    assert hold.support == hold.meantime_support == len(demos)
    fetch = ("grasp_table_leg1", "move_table_leg1_by_assistant", "handover_table_leg1")
    for main in ("move_table_leg1", "screw_table_leg1"):
        p = by[(main, fetch)]
        assert p.constraint == "prior" and p.prior_support == len(demos)
        assert p.allen in ("before", "meets")
    assert by[("screw_table_leg1", fetch)].allen == "before"


def test_allen_relation_and_constraint_per_demonstration_are_consistent(truth_files):
    for path in truth_files:
        occs = extract_occurrences(load(path))
        for p in find_pairs(occs):
            a0, a1 = p.span
            if p.constraint == "prior":
                assert a1 <= p.main.start + 0.25
            elif p.constraint == "meantime":
                assert a0 <= p.main.start + 0.25 and a1 >= p.main.end - 0.25


def test_support_counts_demonstrations_where_the_constraint_held(truth_doc):
    # a second demonstration where the hold ends long before the screw does: not meantime there
    d1 = Segments.model_validate(truth_doc)
    doc2 = copy.deepcopy(truth_doc)
    doc2["demo_id"] = "variant"
    screw = next(s for s in doc2["segments"] if s["motion"] == "screw" and s["object"] == "table_leg1")
    hold = next(s for s in doc2["segments"] if s["motion"] == "hold" and s["start"] < screw["end"])
    hold["end"] = (screw["start"] + screw["end"]) / 2
    lib = skill_library("ikea_lack", [demo_facts(d1, {}), demo_facts(Segments.model_validate(doc2), {})])
    p = next(p for p in lib.pairs if p.main == "screw_table_leg1" and p.assistive == ("hold_table_top",))
    assert p.constraint == "meantime" and p.meantime_support == 1 and p.support == 1
    assert p.demonstrations == sorted([d1.demo_id, "variant"])
    assert sum(p.relations.values()) == 2
