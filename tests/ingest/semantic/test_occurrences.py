"""Occurrences: same-key segments within join_gap are one occurrence (interval union), whichever
hand, in any segment order; ids follow (start, end, role, motion, object)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.formats import parse_document
from ingest.semantic.occurrences import extract_occurrences

HANDS = {"m.left": "m", "m.right": "m", "a.left": "a", "a.right": "a"}
ACTIONS = [("grasp", "table_leg1"), ("hold", "table_top"), ("screw", "table_leg1"), ("handover", "table_leg2")]


def _union(intervals: list[tuple[float, float]], gap: float) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1] + gap:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(sorted(HANDS)), st.sampled_from(ACTIONS),
                          st.integers(0, 12), st.integers(1, 4)), min_size=1, max_size=25),
       st.sampled_from([0.0, 0.1, 1.0]))
def test_occurrences_are_the_union_of_same_key_intervals(rows: list, gap: float) -> None:
    segs = [{"agent": HANDS[h], "hand": h, "motion": m, "object": o, "start": s / 4, "end": (s + d) / 4}
            for h, (m, o), s, d in rows]
    demo = parse_document({"format": "segments/1", "demo_id": "d", "task": "t",
                           "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}}, "segments": segs})
    occ = extract_occurrences(demo, gap)
    key = {id(s): ("joint" if s["motion"] == "handover" else "main" if s["agent"] == "m" else "assistant",
                   s["motion"], s["object"]) for s in segs}
    want: dict[tuple, list[tuple[float, float]]] = {}
    for s in segs:
        want.setdefault(key[id(s)], []).append((s["start"], s["end"]))
    got: dict[tuple, list[tuple[float, float]]] = {}
    for o in occ:
        got.setdefault(o.key, []).append((o.start, o.end))
    assert {k: sorted(v) for k, v in got.items()} == {k: _union(v, gap) for k, v in want.items()}
    order = [(o.start, o.end, o.role, o.motion, o.object) for o in occ]
    assert order == sorted(order) and [o.id for o in occ] == [f"o{i}" for i in range(len(occ))]
    for o in occ:  # the hands of a run: those of the segments inside it
        inside = {s["hand"] for s in segs if key[id(s)] == o.key and o.start <= s["start"] and s["end"] <= o.end}
        assert o.hands == sorted(inside)
