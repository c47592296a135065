"""Occurrences from columns (``occurrences_of`` on ``Segments.columns``, the learning path's) equal
those of the per-segment object path (``extract_occurrences``, the one-upload path's): on the
bundled examples and on random demonstrations with flickers, two-handed actions, handovers, equal
starts, targets, an inferred or given base and ``touching``; columns from the fast parse and from
objects alike."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.formats import Segments, parse_bytes
from ingest.semantic.occurrences import Occurrence, extract_occurrences, occurrences_of

EXAMPLES = Path(__file__).resolve().parents[2] / "data" / "examples"


def reference(demo: Segments, join_gap: float = 0.1) -> list[Occurrence]:
    """The object path: one Occurrence per segment, merged, sorted, numbered."""
    return extract_occurrences(demo, join_gap)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.truth.json")), ids=lambda p: p.name)
@pytest.mark.parametrize("gap", [0.0, 0.1, 0.5])
def test_examples_columns_equal_objects(path: Path, gap: float) -> None:
    data = path.read_bytes()
    fast = parse_bytes(data)  # columns from the fast path
    slow = Segments.model_validate_json(data)  # columns made from the objects
    want = reference(slow, gap)
    assert extract_occurrences(fast, gap) == want  # the objects made from the fast path's text
    assert occurrences_of([fast], gap) == [want] and occurrences_of([slow], gap) == [want]


HANDS = {"m.left": "m", "m.right": "m", "a.left": "a", "a.right": "a"}
ACTIONS = [("grasp", "table_leg1"), ("hold", "table_top"), ("screw", "table_leg1"), ("screw", "table_leg2"),
           ("handover", "table_leg2"), ("move", "table_top"), ("idle", None), ("screw", "table_top")]
OBJECTS = ["table_top", "table_leg1", "table_leg2", "platform", "bracket_3", "table_top2"]


ROWS = st.lists(st.tuples(st.sampled_from(sorted(HANDS)), st.sampled_from(ACTIONS), st.integers(0, 12),
                          st.integers(1, 4), st.none() | st.sampled_from(OBJECTS),
                          st.none() | st.lists(st.sampled_from(OBJECTS), max_size=3)),
                min_size=1, max_size=30)


def _demo(rows: list, catalogue: bool, swap: bool = False) -> bytes:
    segs = []
    for h, (m, o), s, d, target, touching in rows:
        seg = {"agent": HANDS[h], "hand": h, "motion": m, "object": o, "start": s / 4, "end": (s + d) / 4}
        if target is not None and m != "idle":
            seg["target"] = target
        if touching is not None:
            seg["touching"] = touching
        segs.append(seg)
    roles = ("assistant", "main") if swap else ("main", "assistant")
    doc = {"format": "segments/1", "demo_id": "d", "task": "t",
           "agents": {"m": {"role": roles[0]}, "a": {"role": roles[1]}}, "segments": segs}
    if catalogue:  # given objects: the base need not be mentioned by any segment
        doc["objects"] = {o: {"type": o.rstrip("0123456789_"), "role": "base" if o == "platform" else "part"}
                          for o in OBJECTS}
    return json.dumps(doc).encode()


@settings(max_examples=200, deadline=None)
@given(ROWS, st.sampled_from([0.0, 0.1, 1.0]), st.booleans())
def test_random_columns_equal_objects(rows: list, gap: float, catalogue: bool) -> None:
    data = _demo(rows, catalogue)
    fast, slow = parse_bytes(data), Segments.model_validate_json(data)
    want = reference(slow, gap)
    assert extract_occurrences(fast, gap) == want  # the objects made from the fast path's text
    assert occurrences_of([fast], gap) == [want] and occurrences_of([slow], gap) == [want]


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(ROWS, st.booleans(), st.booleans()), min_size=1, max_size=5), st.sampled_from([0.0, 0.1]))
def test_many_demonstrations_at_once_equal_each_alone(demos: list, gap: float) -> None:
    """Roles, bases and catalogues differ between the demonstrations: each keeps its own."""
    docs = [parse_bytes(_demo(rows, catalogue, swap)) for rows, catalogue, swap in demos]
    assert occurrences_of(docs, gap) == [reference(Segments.model_validate_json(d.model_dump_json()), gap) for d in docs]
