"""segments/1 into columns (``ingest.segment_columns``, the fast path of ``parse_bytes``): the same
document, the same segments and the same error messages as pydantic's validation of the whole text."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from ingest.formats import FormatError, SegmentList, Segments, _first_error, parse_bytes
from ingest.segment_columns import SegmentColumns, decode_rows

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"


def _object_path(data: bytes) -> Segments | str:
    """What the whole text's pydantic validation gives: the document, or the error message."""
    try:
        return Segments.model_validate_json(data)
    except FormatError as exc:
        return str(exc)
    except ValidationError as exc:
        return str(_first_error(exc))


def _fast_path(data: bytes) -> Segments | str:
    try:
        return parse_bytes(data)
    except FormatError as exc:
        return str(exc)


def _same_columns(a: SegmentColumns, b: SegmentColumns) -> None:
    assert a.strings == b.strings
    for name in ("agent", "hand", "motion", "object", "target", "start", "end"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.touching == b.touching


def _check_same(data: bytes) -> Segments | str:
    fast, slow = _fast_path(data), _object_path(data)
    if isinstance(slow, str):
        assert fast == slow
        return fast
    assert isinstance(fast, Segments)
    _same_columns(fast.columns, SegmentColumns.from_segments(slow.segments))
    assert fast.object_catalogue() == slow.object_catalogue()
    assert fast.model_dump_json() == slow.model_dump_json()
    assert fast == slow  # the segments made from the JSON on first use: the same objects
    return fast


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.truth.json")), ids=lambda p: p.name)
def test_examples_columns_equal_objects(path: Path) -> None:
    data = path.read_bytes()
    doc = parse_bytes(data)
    assert doc.segments._items is None  # nothing made per segment on the fast path
    _check_same(data)


def _doc(truth: dict, **over) -> bytes:
    d = copy.deepcopy(truth)
    d.update(over)
    return json.dumps(d).encode()


# Each changes one thing of the example so that the fast path must give way to the whole text's
# validation (or stay valid): the message must be the same.
MUTATIONS = {
    "id with a final newline": lambda s: s.update(agent=s["agent"] + "\n"),
    "hand id too long": lambda s: s.update(hand="h" * 81),
    "negative start": lambda s: s.update(start=-0.5),
    "start as a string number": lambda s: s.update(start=str(s["start"])),
    "end as a bool": lambda s: s.update(end=True),
    "end before start": lambda s: s.update(end=s["start"]),
    "unknown field": lambda s: s.update(colour="red"),
    "missing hand": lambda s: s.pop("hand"),
    "idle with an object": lambda s: s.update(motion="idle", object="table_top"),
    "move without object": lambda s: s.update(motion="move", object=None),
    "unknown motion": lambda s: s.update(motion="dance"),
    "unknown agent": lambda s: s.update(agent="nobody"),
    "touching a bad id": lambda s: s.update(touching=["table top"]),
    "touching ok": lambda s: s.update(touching=["table_top", "platform"]),
    "object number": lambda s: s.update(object=7),
    "target given": lambda s: s.update(target="table_top"),
    "integer times": lambda s: s.update(start=int(s["start"]), end=int(s["start"]) + 3),
}


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_mutated_segment_same_outcome(truth_doc: dict, name: str) -> None:
    d = copy.deepcopy(truth_doc)
    MUTATIONS[name](d["segments"][3])
    _check_same(json.dumps(d).encode())


def test_document_level_faults_same_outcome(truth_doc: dict) -> None:
    hands = {s["hand"]: {"agent": s["agent"], "side": "left"} for s in truth_doc["segments"]}
    objects = {o: {"type": "table_leg", "role": "part"} for s in truth_doc["segments"]
               for o in (s.get("object"), s.get("target")) if o}
    wrong_owner = dict(hands)
    first = truth_doc["segments"][0]["hand"]
    wrong_owner[first] = {"agent": "someone", "side": "left"}
    for data in (_doc(truth_doc, segments=[]), _doc(truth_doc, demo_id="bad id"), _doc(truth_doc, extra=1),
                 _doc(truth_doc, hands=hands), _doc(truth_doc, hands=wrong_owner), _doc(truth_doc, objects=objects),
                 _doc(truth_doc, objects={}), _doc(truth_doc, agents={}), _doc(truth_doc, leg_order=["x", "x"]),
                 _doc(truth_doc, segments="none"), _doc(truth_doc, segments=[1, 2])):
        _check_same(data)
    raw = _doc(truth_doc).replace(b'"start": 0.0', b'"start": 1e400', 1)
    assert b'1e400' in raw
    _check_same(raw)


def test_segment_list_reads_as_a_list(truth_doc: dict) -> None:
    data = _doc(truth_doc)
    fast, slow = parse_bytes(data), Segments.model_validate_json(data)
    back = pickle.loads(pickle.dumps(fast))  # across processes as its JSON
    assert back.segments._items is None and back == slow
    assert len(fast.segments) == len(slow.segments) and fast.segments[2] == slow.segments[2]
    assert fast.segments + [] == slow.segments and [] + fast.segments == slow.segments
    assert fast.segments[1:3] == slow.segments[1:3] and fast.segments == list(slow.segments)
    again = Segments.model_validate(fast.model_dump())  # the object path: columns made from the objects
    _same_columns(again.columns, fast.columns)


ids = st.sampled_from(["m", "a", "m_r", "a.l", "table_leg1", "table_top", "part-2", "x:y"])


@st.composite
def _documents(draw) -> bytes:
    rows = []
    for _ in range(draw(st.integers(1, 12))):
        motion = draw(st.sampled_from(["idle", "move", "screw", "hold", "handover", "grasp"]))
        start = draw(st.floats(0, 50, allow_nan=False))
        row = {"agent": draw(st.sampled_from(["m", "a"])), "hand": draw(ids), "motion": motion,
               "object": None if motion == "idle" else draw(ids), "start": start,
               "end": start + draw(st.floats(0.01, 5))}
        if draw(st.booleans()):
            row["target"] = draw(st.none() | ids)
        if draw(st.booleans()):
            row["touching"] = draw(st.lists(ids, max_size=3))
        rows.append(row)
    return json.dumps({"format": "segments/1", "demo_id": "d", "task": "t",
                       "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}}, "segments": rows}).encode()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_documents())
def test_random_documents_same_outcome(data: bytes) -> None:
    _check_same(data)


def test_decode_rows_refuses_what_it_cannot_vouch_for() -> None:
    ok = b'{"agent": "m", "hand": "m_r", "motion": "move", "object": "leg1", "start": 0, "end": 1}'
    assert decode_rows(b"[" + ok + b"]") is not None
    assert decode_rows(b"[]") is None
    assert decode_rows(b"[" + ok.replace(b'"m_r"', b'"m r"') + b"]") is None
    assert decode_rows(b"[" + ok.replace(b"0", b'"0"', 1) + b"]") is None
    assert SegmentList(raw=b"[" + ok + b"]").columns.strings == (None, "m", "m_r", "move", "leg1")
