"""The temporal model's counts and durations (column operations over all demonstrations) equal
:func:`holds` and the durations taken one demonstration at a time."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ingest.taskgraph.temporal import holds, pair_votes, temporal_model

NODES = ["a", "b", "c", "d"]
INTERVAL = st.tuples(st.floats(0, 10), st.floats(-0.5, 5)).map(lambda t: (t[0], t[0] + t[1]))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.dictionaries(st.sampled_from([*NODES, "other"]), INTERVAL), max_size=6),
       st.lists(st.lists(st.tuples(st.sampled_from(NODES), st.lists(st.sampled_from(NODES), min_size=1, max_size=2),
                                   st.sampled_from(["prior", "meantime", None])), max_size=3), max_size=6),
       st.lists(st.booleans(), min_size=16, max_size=16))
def test_counts_and_durations_equal_one_demonstration_at_a_time(demos, pairs, bits) -> None:
    order = np.triu(np.array(bits, dtype=bool).reshape(4, 4), 1)
    t = temporal_model(NODES, order, {"b": "assistant"}, demos, pairs)
    for c in t["constraints"]:
        both = [(d[c["source"]], d[c["target"]]) for d in demos if c["source"] in d and c["target"] in d]
        assert c["observed"] == len(both)
        assert c["held"] == sum(holds(c["kind"], x, y) for x, y in both)
    for node in t["nodes"]:
        ds = [d[node["id"]][1] - d[node["id"]][0] for d in demos if node["id"] in d]
        assert node["count"] == len(ds)
        assert node["duration"] == (None if not ds else {"mean": round(float(np.mean(ds)), 4),
                                                         "min": round(min(ds), 4), "max": round(max(ds), 4)})
    assert temporal_model(NODES, order, {"b": "assistant"}, demos, votes=pair_votes(pairs)) == t
