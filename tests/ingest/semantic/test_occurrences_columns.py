"""Occurrences from columns (``extract_occurrences`` on ``Segments.columns``) equal those of the
per-segment object path it replaced (kept here, word for word, as the reference): on the bundled
examples and on random demonstrations with flickers, two-handed actions, handovers, equal starts,
targets, an inferred base and ``touching``."""

from __future__ import annotations

import json
from operator import attrgetter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.formats import Segments, parse_bytes
from ingest.semantic.occurrences import JOINT, Occurrence, extract_occurrences, occurrences_of

EXAMPLES = Path(__file__).resolve().parents[2] / "data" / "examples"


def _merge(items: list[Occurrence], join_gap: float) -> list[Occurrence]:
    groups: dict[tuple[str, str, str], list[Occurrence]] = {}
    for o in items:
        groups.setdefault((o.role, o.motion, o.object), []).append(o)
    out: list[Occurrence] = []
    for group in groups.values():
        if len(group) == 1:
            out.append(group[0])
            continue
        group.sort(key=attrgetter("start"))
        last = group[0]
        out.append(last)
        for o in group[1:]:
            if o.start > last.end + join_gap:
                last = o
                out.append(o)
                continue
            if o.end > last.end:
                last.end = o.end
            if o.agents != last.agents:
                last.agents = sorted(set(last.agents) | set(o.agents))
            if o.hands != last.hands:
                last.hands = sorted(set(last.hands) | set(o.hands))
            last.target = last.target or o.target
            if o.touching and o.touching != last.touching:
                last.touching = sorted(set(last.touching) | set(o.touching))
    return out


def reference(demo: Segments, join_gap: float = 0.1) -> list[Occurrence]:
    """The object path: one Occurrence per segment, merged, sorted, numbered."""
    catalogue = demo.object_catalogue()
    bases = [oid for oid, info in catalogue.items() if info.role == "base"]
    base = bases[0] if len(bases) == 1 else None
    roles = {agent: info.role for agent, info in demo.agents.items()}
    raw: list[Occurrence] = []
    for s in demo.segments:
        motion, obj = s.motion, s.object
        if motion == "idle" or obj is None:
            continue
        role = JOINT if motion == "handover" else roles[s.agent]
        target = s.target
        if target is None and motion == "screw" and base is not None and base != obj:
            target = base
        raw.append(Occurrence("", role, motion, obj, s.start, s.end, [s.agent], [s.hand], target,
                              sorted(set(s.touching) - {obj}) if s.touching else []))
    merged = _merge(raw, join_gap)
    merged.sort(key=attrgetter("start", "end", "role", "motion", "object"))
    for i, o in enumerate(merged):
        o.id = f"o{i}"
    return merged


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.truth.json")), ids=lambda p: p.name)
@pytest.mark.parametrize("gap", [0.0, 0.1, 0.5])
def test_examples_columns_equal_objects(path: Path, gap: float) -> None:
    data = path.read_bytes()
    fast = parse_bytes(data)  # columns from the fast path
    slow = Segments.model_validate_json(data)  # columns made from the objects
    want = reference(slow, gap)
    assert extract_occurrences(fast, gap) == want
    assert extract_occurrences(slow, gap) == want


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
    assert extract_occurrences(fast, gap) == want
    assert extract_occurrences(slow, gap) == want


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(ROWS, st.booleans(), st.booleans()), min_size=1, max_size=5), st.sampled_from([0.0, 0.1]))
def test_many_demonstrations_at_once_equal_each_alone(demos: list, gap: float) -> None:
    """Roles, bases and catalogues differ between the demonstrations: each keeps its own."""
    docs = [parse_bytes(_demo(rows, catalogue, swap)) for rows, catalogue, swap in demos]
    assert occurrences_of(docs, gap) == [reference(Segments.model_validate_json(d.model_dump_json()), gap) for d in docs]
