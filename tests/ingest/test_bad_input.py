"""Bad uploads: a FormatError naming the field and the reason, and nothing recorded (job table, store).

What the web process can tell from the header (empty, too large, not JSON, a bad format tag or id) is
refused at submit; the rest is found by the one full validation in the worker, and the job fails
with the same field and reason (``problem``) while the store stays empty."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from ingest.formats import FormatError
from ingest.jobs import JobQueue
from ingest.worker import WorkerPool


def _refusal(q: JobQueue, ingestor, payload: bytes, **kw) -> tuple[str, str]:
    """(where, reason) of the upload's refusal: at submit (nothing queued), or by the worker (the job
    failed with a 422 problem; nothing else in the table)."""
    try:
        job = q.submit(payload, filename="upload.json", **kw)
    except FormatError as exc:
        assert sum(q.counts().values()) == 0
        return exc.where, exc.reason
    pool = WorkerPool(q, ingestor, processes=0).start()
    try:
        got = pool.wait(job.job, timeout=60)
    finally:
        pool.stop()
    assert got.state == "failed" and got.problem is not None and got.problem.status == 422, got
    assert q.counts() == {"queued": 0, "running": 0, "done": 0, "failed": 1}
    return got.problem.where or "", got.problem.reason or ""


def _tracks_doc() -> dict:
    n = 4
    return {
        "format": "tracks/1", "demo_id": "t1", "task": "ikea_lack", "fps": 30.0, "units": "m",
        "agents": {"h1": {"role": "main"}, "h2": {"role": "assistant"}},
        "time": [i / 30 for i in range(n)],
        "hands": {"h1.right": {"agent": "h1", "side": "right", "keypoints": ["wrist", "index_tip"],
                               "positions": [[[0.1, 0.2, 0.3], [0.1, 0.2, 0.35]]] * n}},
        "objects": {"table_top": {"type": "table_top", "role": "base", "shape": "rectangle", "static": True,
                                  "positions": [[0, 0, 0.4], [0.55, 0, 0.4], [0.55, 0.55, 0.4], [0, 0.55, 0.4]]}},
    }


def _seg(doc: dict, **over) -> dict:
    d = copy.deepcopy(doc)
    d["segments"][2].update(over)
    return d


def _hands(doc: dict) -> dict:
    return {x["hand"]: {"agent": x["agent"], "side": x["hand"].split(".")[-1]} for x in doc["segments"]}


def _objects(doc: dict) -> dict:
    from ingest.formats import infer_object

    return {x["object"]: infer_object(x["object"]).model_dump() for x in doc["segments"] if x["object"]}


CASES = [
    # (name, mutate(segments_doc, tracks_doc) -> bytes, where-substring, reason-substring)
    ("malformed json", lambda s, t: b'{"format": "segments/1", ', "", "malformed JSON"),
    ("wrong format tag", lambda s, t: json.dumps({**s, "format": "segments/2"}).encode(), "format", "unknown format tag"),
    ("times not increasing", lambda s, t: json.dumps({**t, "time": [0.0, 0.1, 0.1, 0.2]}).encode(), "time[2]",
     "strictly increasing"),
    ("segment end <= start", lambda s, t: json.dumps(_seg(s, end=s["segments"][2]["start"])).encode(),
     "segments[2].end", "must be after start"),
    ("hand frames disagree with time", lambda s, t: json.dumps(
        {**t, "hands": {"h1.right": {**t["hands"]["h1.right"], "positions": t["hands"]["h1.right"]["positions"][:3]}}}
    ).encode(), "hands.h1.right.positions", "frames but time has 4"),
    ("hand points disagree with keypoints", lambda s, t: json.dumps(
        {**t, "hands": {"h1.right": {**t["hands"]["h1.right"], "keypoints": ["wrist"]}}}).encode(),
     "hands.h1.right.positions[0]", "keypoints are named"),
    ("unknown agent in a segment", lambda s, t: json.dumps(_seg(s, agent="h9")).encode(), "segments[2].agent",
     "unknown agent"),
    ("unknown agent of a hand", lambda s, t: json.dumps(
        {**t, "hands": {"h1.right": {**t["hands"]["h1.right"], "agent": "h9"}}}).encode(), "hands.h1.right.agent",
     "unknown agent"),
    ("unknown hand", lambda s, t: json.dumps({**_seg(s, hand="h1.third"), "hands": _hands(s)}).encode(),
     "segments[2].hand", "unknown hand"),
    ("unknown object", lambda s, t: json.dumps({**_seg(s, object="table_leg9"), "objects": _objects(s)}).encode(),
     "segments[2].object", "unknown object"),
    ("a hand of another agent", lambda s, t: json.dumps(
        {**_seg(s, agent=next(a for a in s["agents"] if a != s["segments"][2]["agent"])), "hands": _hands(s)}).encode(),
     "segments[2].hand", "belongs to"),
    ("idle with an object", lambda s, t: json.dumps(_seg(s, motion="idle", object="table_top")).encode(),
     "segments[2].object", "idle has no object"),
    ("a motion without an object", lambda s, t: json.dumps(_seg(s, motion="hold", object=None)).encode(),
     "segments[2].object", "every other motion needs one"),
    ("unknown target", lambda s, t: json.dumps({**_seg(s, target="table_top9"), "objects": _objects(s)}).encode(),
     "segments[2].target", "unknown object"),
    ("NaN time", lambda s, t: json.dumps({**t, "time": [0.0, float("nan"), 0.2, 0.3]}).encode(), "",
     "not a number JSON allows"),
    ("infinite segment start", lambda s, t: json.dumps(_seg(s, start=float("inf"))).encode(), "",
     "not a number JSON allows"),
    ("null in object positions", lambda s, t: json.dumps(
        {**t, "objects": {"table_top": {**t["objects"]["table_top"],
                                        "positions": [[0, 0, None], [0.55, 0, 0.4], [0.55, 0.55, 0.4], [0, 0.55, 0.4]]}}}
    ).encode(), "objects.table_top.positions", "finite"),
    ("unknown motion", lambda s, t: json.dumps(_seg(s, motion="juggle")).encode(), "segments[2].motion",
     "unknown motion"),
    ("a hand never tracked", lambda s, t: json.dumps(
        {**t, "hands": {"h1.right": {**t["hands"]["h1.right"], "positions": [None] * 4}}}).encode(),
     "hands.h1.right.positions", "never tracked"),
    ("two assistants", lambda s, t: json.dumps(
        {**t, "agents": {"h1": {"role": "assistant"}, "h2": {"role": "assistant"}}}).encode(), "agents",
     "role assistant"),
    ("times in milliseconds", lambda s, t: json.dumps({**t, "time": [i * 1000 / 30 for i in range(4)]}).encode(),
     "time", 'set time_unit to "ms"'),
    ("an object kilometres away", lambda s, t: json.dumps(
        {**t, "objects": {"table_top": {**t["objects"]["table_top"],
                                        "positions": [[0, 0, 400], [550, 0, 400], [550, 550, 400], [0, 550, 400]]}}}
    ).encode(), "objects.table_top.positions", "length_unit"),
    ("units and length_unit disagree", lambda s, t: json.dumps({**t, "length_unit": "mm"}).encode(), "units",
     "disagree"),
    ("an unknown top-level field", lambda s, t: json.dumps({**t, "colour": "red"}).encode(), "colour",
     "unknown field"),
    ("an unknown top-level field in segments/1", lambda s, t: json.dumps({**s, "colour": "red"}).encode(), "colour",
     "a segments/1 document has only"),
    ("a misspelt segments/1 field", lambda s, t: json.dumps({**s, "leg_ordr": s["leg_order"]}).encode(), "leg_ordr",
     "unknown field"),
    ("leg_order lists a part twice", lambda s, t: json.dumps({**s, "leg_order": ["table_leg1", "table_leg1"]}).encode(),
     "leg_order[1]", "listed twice"),
    ("leg_order names an unknown object", lambda s, t: json.dumps(
        {**s, "objects": _objects(s), "leg_order": ["table_leg9"]}).encode(), "leg_order[0]", "unknown object"),
    ("empty demonstration", lambda s, t: b"", "", "empty demonstration"),
    ("no segments", lambda s, t: json.dumps({**s, "segments": []}).encode(), "segments", ""),
]


@pytest.mark.parametrize("name,make,where,reason", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_rejected_and_nothing_recorded(tmp_path: Path, ingestor, store, segments_doc, name, make,
                                                    where, reason):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    payload = make(segments_doc, _tracks_doc())
    got_where, got_reason = _refusal(q, ingestor, payload)
    assert where in got_where, (got_where, got_reason)
    assert reason in got_reason, (got_where, got_reason)
    assert store.graphs() == []


def test_truth_files_keep_their_declared_leg_order(segments_doc) -> None:
    """The truth files (tests/data/examples, ingest/bundled) stay valid under the strict segments/1,
    and their leg_order is read as declared."""
    from ingest.formats import Segments, parse_document

    root = Path(__file__).resolve().parents[2]
    files = sorted((root / "tests" / "data" / "examples").glob("*.truth.json"))
    files += sorted((root / "ingest" / "bundled").glob("*.truth.json"))
    assert len(files) >= 4
    for path in files:
        raw = json.loads(path.read_text())
        doc = parse_document(raw)
        assert isinstance(doc, Segments) and doc.leg_order == raw["leg_order"], path.name
    assert parse_document(segments_doc).leg_order == segments_doc["leg_order"]


def test_good_tracks_doc_is_accepted(tmp_path: Path):
    # the fixture document of CASES is itself valid: each case fails for its own reason only
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    assert q.submit(json.dumps(_tracks_doc()).encode()).state == "queued"


def test_size_limit(tmp_path: Path, segments_doc):
    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    data = json.dumps(segments_doc).encode()
    with pytest.raises(FormatError) as err:
        q.submit(data, max_bytes=len(data) - 1)
    assert "limit" in err.value.reason
    assert q.depth() == 0
    assert q.submit(data, max_bytes=len(data)).state == "queued"


def test_npz_tracks_and_npz_must_be_tracks(tmp_path: Path, example_pairs):
    from ingest.formats import parse_file, to_npz

    q = JobQueue(str(tmp_path / "jobs.sqlite"))
    doc = parse_file(str(example_pairs[0][0]))
    job = q.submit(to_npz(doc), filename="demo.npz")
    assert job.demo_id == doc.demo_id and job.state == "queued"
    with pytest.raises(FormatError):
        q.submit(b"PK\x03\x04 not really a zip", filename="x.npz")
    assert q.depth() == 1


def test_bad_input_writes_nothing_to_the_store(ingestor, store, segments_doc):
    from ingest.formats import parse_bytes

    with pytest.raises(FormatError):
        ingestor.ingest(parse_bytes(json.dumps(_seg(segments_doc, motion="juggle")).encode()))
    assert store.graphs() == []
