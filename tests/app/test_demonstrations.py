"""Uploads (JSON, multipart, .npz), jobs, listing, detail, timeline, trajectories and deletes, over a
real server; bad input is a 4xx naming the field and changes nothing."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from live_server import Live, settings, start_server
from rdflib import Graph

from ingest.formats import parse_file, to_npz
from ontology.vocab import PROV


@pytest.fixture(scope="module")
def tracks_server(example_pairs) -> Iterator[Live]:
    live = start_server(settings())
    yield live
    live.stop()


def _count_graphs(c) -> int:
    r = c.get("/sparql", params={"query": "SELECT (COUNT(DISTINCT ?g) AS ?n) { GRAPH ?g { ?s ?p ?o } }"})
    return int(r.json()["results"]["bindings"][0]["n"]["value"])


def test_upload_json_202_then_job_done(tracks_server: Live, example_pairs):
    tracks, _ = example_pairs[0]
    with tracks_server.client() as c:
        r = c.post("/demonstrations", content=tracks.read_bytes(),
                   headers={**tracks_server.auth, "content-type": "application/json"})
        assert r.status_code == 202, r.text
        body = r.json()
        assert body["demo_id"] == "lack-example-101-00" and r.headers["location"] == f"/jobs/{body['job']}"
        for _ in range(600):
            job = c.get(f"/jobs/{body['job']}").json()
            if job["state"] in ("done", "failed"):
                break
            import time

            time.sleep(0.05)
        assert job["state"] == "done", job
        detail = c.get("/demonstrations/lack-example-101-00").json()
        assert detail["format"] == "tracks/1" and detail["segments"] and detail["occurrences"]
        assert c.get("/jobs/nope").status_code == 404


def test_upload_npz_multipart_with_wait(tracks_server: Live, example_pairs):
    tracks, _ = example_pairs[1]
    npz = to_npz(parse_file(str(tracks)))
    with tracks_server.client() as c:
        r = c.post("/demonstrations", params={"wait": "true"}, headers=tracks_server.auth,
                   files={"file": ("demo.npz", npz, "application/octet-stream")})
        assert r.status_code == 201, r.text
        assert r.json()["state"] == "done" and r.json()["demo_id"] == "lack-example-101-01"
        page = c.get("/demonstrations", params={"limit": 1}).json()
        assert page["total"] == 2 and len(page["items"]) == 1
        assert c.get("/demonstrations", params={"offset": 1, "limit": 5}).json()["items"][0]["demo_id"] == "lack-example-101-01"


def test_trajectories_json_and_npy(tracks_server: Live, example_pairs):
    test_upload_npz_multipart_with_wait(tracks_server, example_pairs)  # idempotent: same content, same job
    with tracks_server.client() as c:
        prims = c.get("/primitives", params={"motion": "hold", "object": "table_top"}).json()
        assert prims and prims[0]["trajectory"] and prims[0]["trajectory_id"]
        tid = prims[0]["trajectory_id"]
        j = c.get(f"/trajectories/{tid}").json()
        raw = c.get(f"/trajectories/{tid}", headers={"accept": "application/octet-stream"})
        arr = np.load(io.BytesIO(raw.content), allow_pickle=False)
        assert list(arr.shape) == j["shape"]
        assert np.allclose(np.asarray(j["data"], dtype=float), arr, equal_nan=True)
        assert np.allclose(arr[0], np.asarray(prims[0]["trajectory"]), atol=1e-5)
        assert c.get("/trajectories/no/such/thing").status_code == 404


def _finished(c, job_id: str) -> dict:
    """The job once done or failed (polled)."""
    import time

    for _ in range(1200):
        job = c.get(f"/jobs/{job_id}").json()
        if job["state"] in ("done", "failed"):
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} did not finish: {job}")


def test_bad_uploads_name_the_field_and_change_nothing(tracks_server: Live, example_pairs):
    doc = json.loads(example_pairs[0][1].read_text())
    doc["demo_id"] = "broken"
    doc["segments"][2]["motion"] = "teleport"
    with tracks_server.client() as c:
        before = _count_graphs(c)
        r = c.post("/demonstrations", json=doc, headers=tracks_server.auth, params={"wait": "true"})
        assert r.status_code == 422
        err = r.json()
        assert err["where"] == "segments[2].motion" and "teleport" in err["reason"]
        # without wait: accepted (the header is fine), and the job fails with the same error body
        r = c.post("/demonstrations", json=doc, headers=tracks_server.auth)
        assert r.status_code == 202, r.text
        job = _finished(c, r.json()["job"])
        assert job["state"] == "failed" and job["error"] == err["error"], job
        assert job["problem"] == {"status": 422, "where": err["where"], "reason": err["reason"]}
        assert "/" not in job["error"].replace("segments/1", "")  # no server paths
        assert c.post("/demonstrations", content=b"{not json", headers={**tracks_server.auth,
                      "content-type": "application/json"}).status_code == 422
        assert c.post("/demonstrations", content=b"x", headers={**tracks_server.auth,
                      "content-type": "text/html"}).status_code == 415
        assert c.post("/demonstrations", headers=tracks_server.auth,
                      files={"other": ("x.json", b"{}", "application/json")}).status_code == 422
        assert _count_graphs(c) == before
        assert c.get("/demonstrations/broken").status_code == 404


def test_conflict_then_replace(tracks_server: Live, example_pairs):
    doc = json.loads(example_pairs[0][1].read_text())
    doc["demo_id"] = "conflicting"
    with tracks_server.client() as c:
        assert c.post("/demonstrations", params={"wait": "true"}, json=doc, headers=tracks_server.auth).status_code == 201
        doc["segments"][-1]["end"] += 0.5
        r = c.post("/demonstrations", params={"wait": "true"}, json=doc, headers=tracks_server.auth)
        assert r.status_code == 409 and r.json()["where"] == "demo_id"
        r = c.post("/demonstrations", params={"wait": "true", "replace": "true"}, json=doc, headers=tracks_server.auth)
        assert r.status_code == 201
        svg = c.get("/demonstrations/conflicting/timeline.svg")
        assert svg.status_code == 200
        assert svg.headers["content-type"].startswith("image/svg+xml") and "<svg" in svg.text


def test_delete_needs_the_token_and_recomputes(tracks_server: Live, example_pairs):
    doc = json.loads(example_pairs[0][1].read_text())
    doc["demo_id"] = "to-delete"
    with tracks_server.client() as c:
        assert c.post("/demonstrations", params={"wait": "true"}, json=doc, headers=tracks_server.auth).status_code == 201
        n = c.get("/tasks").json()[0]["demonstrations"]
        assert c.delete("/demonstrations/to-delete").status_code == 401
        assert c.get("/demonstrations/to-delete").status_code == 200
        r = c.delete("/demonstrations/to-delete", headers=tracks_server.auth)
        assert r.status_code == 200 and r.json() == {"deleted": "to-delete"}
        assert c.get("/demonstrations/to-delete").status_code == 404
        assert c.get("/tasks").json()[0]["demonstrations"] == n - 1
        assert c.delete("/demonstrations/to-delete", headers=tracks_server.auth).status_code == 404


def _scaled(doc: dict, length: float = 1.0, time: float = 1.0) -> dict:
    """The document with every position times ``length`` and every time times ``time``."""
    out = json.loads(json.dumps(doc))
    out["time"] = [t * time for t in out["time"]]
    for h in out["hands"].values():
        h["positions"] = [None if f is None else [None if k is None else [None if c is None else c * length for c in k]
                                                  for k in f] for f in h["positions"]]
    for o in out["objects"].values():
        o["positions"] = (np.asarray(o["positions"]) * length).tolist()
    return out


def test_wrong_units_and_implausible_recordings_are_422_with_a_hint(tracks_server: Live, example_pairs):
    doc = json.loads(example_pairs[1][0].read_text())
    doc["demo_id"] = "units-check"
    cases = {  # name -> (document, where, words the hint must contain)
        "millimetre positions": (_scaled(doc, length=1000.0), "hands.", "length_unit"),
        "millisecond times": (_scaled(doc, time=1000.0), "time", "time_unit"),
        "two main agents": ({**doc, "agents": {a: {"role": "main"} for a in doc["agents"]}}, "agents", "role"),
        "an unknown field": ({**doc, "frame_rate": 30}, "frame_rate", "unknown field"),
    }
    with tracks_server.client() as c:
        before = _count_graphs(c)
        for name, (bad, where, hint) in cases.items():
            r = c.post("/demonstrations?wait=true", json=bad, headers=tracks_server.auth)
            assert r.status_code == 422, (name, r.status_code, r.text)
            err = r.json()
            assert err["where"].startswith(where) and hint in err["reason"], (name, err)
        assert _count_graphs(c) == before
        assert c.get("/demonstrations/units-check").status_code == 404
        # Declared, the same units are converted at the door: the stored trajectory is in metres.
        good = {k: v for k, v in _scaled(doc, length=1000.0, time=1000.0).items() if k != "units"}
        r = c.post("/demonstrations?wait=true", json={**good, "length_unit": "mm", "time_unit": "ms"},
                   headers=tracks_server.auth)
        assert r.status_code in (200, 201), r.text
        assert c.get("/demonstrations/units-check").status_code == 200
        assert c.delete("/demonstrations/units-check", headers=tracks_server.auth).status_code in (200, 204)


def test_an_unknown_segments_field_is_422_and_nothing_is_stored(tracks_server: Live, example_pairs):
    doc = json.loads(example_pairs[0][1].read_text())
    doc["demo_id"] = "strict-segments"
    with tracks_server.client() as c:
        before = _count_graphs(c)
        r = c.post("/demonstrations?wait=true", json={**doc, "colour": "red"}, headers=tracks_server.auth)
        assert r.status_code == 422, r.text
        err = r.json()
        assert err["where"] == "colour" and "unknown field" in err["reason"] and "leg_order" in err["reason"], err
        assert _count_graphs(c) == before
        assert c.get("/demonstrations/strict-segments").status_code == 404
        # the declared leg_order of a truth file is accepted
        assert "leg_order" in doc
        r = c.post("/demonstrations?wait=true", json=doc, headers=tracks_server.auth)
        assert r.status_code == 201, r.text
        assert c.delete("/demonstrations/strict-segments", headers=tracks_server.auth).status_code in (200, 204)


def _ingested(c, demo_id: str) -> datetime | None:
    """The demonstration's ``ingested`` as the list and the detail answer it (the same value)."""
    listed = [d for d in c.get("/demonstrations", params={"limit": 1000}).json()["items"] if d["demo_id"] == demo_id]
    detail = c.get(f"/demonstrations/{demo_id}").json()
    assert len(listed) == 1 and listed[0]["ingested"] == detail["ingested"], (listed, detail.get("ingested"))
    return None if detail["ingested"] is None else datetime.fromisoformat(detail["ingested"])


def test_ingested_is_when_it_was_written_and_a_replace_sets_it_anew(tracks_server: Live, example_pairs):
    doc = json.loads(example_pairs[0][1].read_text())
    doc["demo_id"] = "when-ingested"
    with tracks_server.client() as c:
        before = datetime.now(UTC)
        assert c.post("/demonstrations", params={"wait": "true"}, json=doc, headers=tracks_server.auth).status_code == 201
        after = datetime.now(UTC)
        first = _ingested(c, "when-ingested")
        assert first is not None and first.utcoffset() == timedelta(0) and before <= first <= after
        # the same content again writes nothing: the time stays
        assert c.post("/demonstrations", params={"wait": "true"}, json=doc, headers=tracks_server.auth).status_code == 201
        assert _ingested(c, "when-ingested") == first
        doc["segments"][-1]["end"] += 0.5
        before = datetime.now(UTC)
        r = c.post("/demonstrations", params={"wait": "true", "replace": "true"}, json=doc, headers=tracks_server.auth)
        assert r.status_code == 201, r.text
        after = datetime.now(UTC)
        second = _ingested(c, "when-ingested")
        assert second is not None and first < before <= second <= after
        # a graph written without it (as before it was recorded, here through the Graph Store): null
        ttl = c.get("/rdf-graphs/demo/when-ingested", headers={"accept": "text/turtle"}).text
        g = Graph().parse(data=ttl, format="turtle")
        assert len(list(g.triples((None, PROV.generatedAtTime, None)))) == 1
        g.remove((None, PROV.generatedAtTime, None))
        r = c.put("/rdf-graphs/demo/when-ingested", content=g.serialize(format="turtle"),
                  headers={**tracks_server.auth, "content-type": "text/turtle"})
        assert r.status_code == 204, r.text
        assert _ingested(c, "when-ingested") is None
        assert c.delete("/demonstrations/when-ingested", headers=tracks_server.auth).status_code == 200
