"""Occurrences, primitive names, Allen relations and cooperative pairs on the example demonstrations."""

from __future__ import annotations

import pytest

from ingest.formats import parse_file
from ingest.semantic.names import primitive_names
from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.pairs import ALLEN, allen_relation, find_pairs, temporal_constraint
from ingest.taskgraph.sequences import sequences

# One witness interval pair per Allen relation (a relative to b = (10, 20)), tolerance 0.25.
WITNESSES = {
    "before": (0, 5), "meets": (0, 10), "overlaps": (5, 15), "finished_by": (5, 20),
    "contains": (5, 25), "starts": (10, 15), "equals": (10, 20), "started_by": (10, 25),
    "during": (12, 18), "finishes": (12, 20), "overlapped_by": (15, 25), "met_by": (20, 25),
    "after": (22, 30),
}


@pytest.mark.parametrize("relation", ALLEN)
def test_allen_relation_witnesses(relation: str) -> None:
    assert allen_relation(WITNESSES[relation], (10, 20)) == relation


def test_allen_tolerance_treats_near_endpoints_as_equal() -> None:
    assert allen_relation((10.1, 19.9), (10, 20), tol=0.25) == "equals"
    assert allen_relation((10.1, 19.9), (10, 20), tol=0.01) == "during"


def test_constraints_follow_the_text_not_the_garbled_formulas() -> None:
    assert temporal_constraint((0, 10), (10, 20)) == "prior"
    assert temporal_constraint((0, 10.2), (10, 20)) == "prior"  # within tolerance
    assert temporal_constraint((5, 25), (10, 20)) == "meantime"
    assert temporal_constraint((12, 18), (10, 20)) is None  # inside, does not span
    assert temporal_constraint((5, 15), (10, 20)) is None


def test_primitive_names_unique_when_roles_share_motion_and_object() -> None:
    keys = [("main", "move", "leg1"), ("assistant", "move", "leg1"), ("assistant", "hold", "top"),
            ("joint", "handover", "leg1")]
    names = primitive_names(keys)
    assert names[("main", "move", "leg1")] == "move_leg1"
    assert names[("assistant", "move", "leg1")] == "move_leg1_by_assistant"
    assert names[("assistant", "hold", "top")] == "hold_top"
    assert len(set(names.values())) == len(keys)
    assert primitive_names(reversed(keys)) == names


def test_example_occurrences_merge_handover_into_one_joint_action(example_pairs) -> None:
    truth = parse_file(str(example_pairs[0][1]))
    occs = extract_occurrences(truth)
    handovers = [o for o in occs if o.motion == "handover"]
    assert {o.object for o in handovers} == {"table_leg1", "table_leg2"}
    assert all(o.role == "joint" and len(o.agents) == 2 for o in handovers)
    assert all(o.motion != "idle" for o in occs)
    screws = [o for o in occs if o.motion == "screw"]
    assert all(o.target == "table_top" for o in screws)


def test_example_pairs_give_the_paper_constraints(example_pairs) -> None:
    for _, truth_path in example_pairs:
        occs = extract_occurrences(parse_file(str(truth_path)))
        names = primitive_names(o.key for o in occs)
        found = {(names[p.main.key], tuple(names[a.key] for a in p.assistive), p.constraint)
                 for p in find_pairs(occs)}
        for leg in ("table_leg1", "table_leg2"):
            fetch = (f"grasp_{leg}", f"move_{leg}_by_assistant", f"handover_{leg}")
            assert (f"screw_{leg}", ("hold_table_top",), "meantime") in found
            assert (f"screw_{leg}", fetch, "prior") in found
            assert (f"move_{leg}", fetch, "prior") in found
        # The hold for one leg is not a partner of the other leg's screw.
        assert sum(1 for f in found if f[1] == ("hold_table_top",)) == 2


def test_sequences_tell_repeated_primitives_apart_by_their_pair(example_pairs) -> None:
    demos = [parse_file(str(t)) for _, t in example_pairs]
    seqs, _ = sequences(demos)
    for seq in seqs:
        nodes = [s.node for s in seq]
        assert len(nodes) == len(set(nodes))
        assert "hold_table_top@screw_table_leg1" in nodes and "hold_table_top@screw_table_leg2" in nodes
        by_node = {s.node: s for s in seq}
        assert by_node["screw_table_leg1"].paired_with == "hold_table_top@screw_table_leg1"


def test_segments_validate_against_the_rule_table_motions(example_pairs) -> None:
    import json

    from ingest.formats import FormatError, parse_document

    doc = json.loads(example_pairs[0][1].read_text())
    moving = next(i for i, s in enumerate(doc["segments"]) if s["motion"] != "idle")
    doc["segments"][moving]["motion"] = "glue"
    with pytest.raises(FormatError, match=rf"segments\[{moving}\]\.motion: unknown motion 'glue'"):
        parse_document(doc)
    custom = parse_document(doc, motions=("idle", "glue", "grasp", "move", "handover", "screw", "hold"))
    assert custom.segments[moving].motion == "glue"


def _demo(touching: list[str] | None) -> list:
    """The main operator screws leg 1 into the top; the assistant holds a bracket the screw does not name."""
    from ingest.formats import parse_document

    screw = {"agent": "m", "hand": "m_r", "motion": "screw", "object": "table_leg1", "start": 1.0, "end": 4.0,
             "target": "table_top"}
    if touching is not None:
        screw["touching"] = touching
    doc = {"format": "segments/1", "demo_id": "d1", "task": "lack",
           "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}},
           "segments": [screw,
                        {"agent": "a", "hand": "a_r", "motion": "hold", "object": "bracket", "start": 0.0, "end": 5.0}]}
    return extract_occurrences(parse_document(doc))


def test_pairing_uses_the_contact_the_parser_measured() -> None:
    # Without a measured contact the hold on the bracket is no partner of the screw (its target is the top) ...
    assert find_pairs(_demo(None)) == []
    assert find_pairs(_demo(["table_top"])) == []
    # ... with the bracket measured in touch with the leg, it is, as a meantime pair.
    pairs = find_pairs(_demo(["table_top", "bracket"]))
    assert [(p.main.motion, [a.object for a in p.assistive], p.constraint) for p in pairs] == [
        ("screw", ["bracket"], "meantime")]


def test_segments_without_touching_stay_valid_and_keep_their_pairs(truth_files) -> None:
    # Documents written before `touching` existed parse and pair as before.
    for path in truth_files:
        demo = parse_file(str(path))
        assert all(s.touching is None for s in demo.segments)
        assert find_pairs(extract_occurrences(demo))


def _pair_keys(pairs) -> list:
    return sorted((p.main.key, p.main.start, tuple(a.key for a in p.assistive), p.constraint) for p in pairs)


@pytest.mark.parametrize("source", ["examples", "simulated"])
def test_parser_measures_the_touch_and_the_pairs_stay_the_same(source: str, example_pairs) -> None:
    from ingest.parser.segmentation import segment
    from ingest.parser.simulate import simulate

    if source == "examples":
        docs = [parse_file(str(t)) for t, _ in example_pairs]
    else:
        from ingest.formats import parse_document

        docs = [parse_document(simulate(seed, legs=legs, noise_mm=10.0)[0]) for seed, legs in ((31, 2), (32, 4))]
    for tracks in docs:
        seg = segment(tracks)
        screws = [s for s in seg.segments if s.motion == "screw"]
        assert screws and all("table_top" in (s.touching or []) for s in screws), tracks.demo_id
        occ = extract_occurrences(seg)
        measured = _pair_keys(find_pairs(occ))
        for o in occ:
            o.touching = []
        assert measured == _pair_keys(find_pairs(occ)), tracks.demo_id
