"""A task's parser settings over HTTP (GET open, PUT with the token), used by the task's next uploads
and recorded in their graphs (PROV-O), over a real server."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator

import pytest
from live_server import Live, settings, start_server
from testdata import KTH_SAMPLE

from ingest.parser.importers.kth import load_kth

_PROV = """PREFIX prov: <http://www.w3.org/ns/prov#> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
SELECT ?value WHERE { GRAPH ?g { ?d prov:wasGeneratedBy/prov:used ?e . ?e rdfs:label "parser settings" ;
prov:value ?value } }"""


@pytest.fixture(scope="module")
def server() -> Iterator[Live]:
    live = start_server(settings())
    yield live
    live.stop()


def test_put_settings_then_an_upload_is_parsed_with_them(server: Live) -> None:
    doc = json.loads(load_kth(KTH_SAMPLE).model_dump_json(exclude_none=True))
    with server.client() as c:
        r = c.get("/tasks/handover/parser")
        assert r.status_code == 200 and r.json()["custom"] is False
        assert r.json()["settings"]["inhand_distance"] == 0.05 and r.json()["rules"]["name"] == "lack"
        body = {"settings": {"min_duration": 0.25, "calibrate_contact": False}}
        assert c.put("/tasks/handover/parser", json=body).status_code == 401
        for bad, where in (({"settings": {"speed": 1}}, "settings"), ({"settings": {"min_duration": -1}}, "settings.min_duration"),
                           ({"settings": {}, "rules": {"name": "x", "roles": {}, "variables": ["speedy"],
                                                       "rules": [{"motion": "idle"}]}}, "rules")):
            r = c.put("/tasks/handover/parser", json=bad, headers=server.auth)
            assert r.status_code == 422 and r.json()["where"] == where, (bad, r.text)
        assert c.get("/tasks/handover/parser").json()["custom"] is False  # nothing stored
        r = c.put("/tasks/handover/parser", json=body, headers=server.auth)
        assert r.status_code == 200, r.text
        got = r.json()
        assert got["custom"] is True and got["settings"]["min_duration"] == 0.25
        assert got["settings"]["inhand_distance"] == 0.05  # not given: the default
        r = c.post("/demonstrations?wait=true", json=doc, headers=server.auth)
        assert r.status_code in (200, 201), r.text
        rows = c.get("/sparql", params={"query": _PROV}).json()["results"]["bindings"]
        recorded = [json.loads(b["value"]["value"]) for b in rows]
        assert recorded and all(s["min_duration"] == 0.25 and s["calibrate_contact"] is False for s in recorded)
        assert c.get("/tasks/other_task/parser").json()["custom"] is False  # per task


def _poll(c, job: str) -> dict:
    deadline = time.monotonic() + 120  # bounded: a stuck job fails the test, it does not hang it
    while time.monotonic() < deadline:
        got = c.get(f"/jobs/{job}").json()
        if got["state"] in ("done", "failed"):
            return got
        time.sleep(0.05)
    raise AssertionError(f"job {job} not finished: {got}")


def test_reparse_parses_the_kept_recordings_with_the_new_settings(tmp_path) -> None:
    live = start_server(settings(data_dir=str(tmp_path)))
    try:
        tracks = json.loads(load_kth(KTH_SAMPLE).model_dump_json(exclude_none=True))
        tracks["task"] = "reparse_task"
        did = tracks["demo_id"]
        with live.client() as c:
            assert c.post("/tasks/reparse_task/reparse", headers=live.auth).status_code == 404  # no demonstration
            r = c.post("/demonstrations?wait=true", json=tracks, headers=live.auth)
            assert r.status_code == 201, r.text
            kept = list((tmp_path / "recordings").iterdir())
            assert [p.name for p in kept] == [f"{r.json()['content_hash']}.json"]
            before = c.get(f"/demonstrations/{did}").json()["segments"]
            # a segments/1 demonstration of the same task: nothing to parse again
            seg = {"format": "segments/1", "demo_id": "typed", "task": "reparse_task", "agents": tracks["agents"],
                   "segments": [{k: s[k] for k in ("agent", "hand", "motion", "object", "start", "end") if k in s}
                                for s in before]}
            assert c.post("/demonstrations?wait=true", json=seg, headers=live.auth).status_code == 201
            body = {"settings": {"min_duration": 1.0}}
            assert c.put("/tasks/reparse_task/parser", json=body, headers=live.auth).status_code == 200
            assert c.post("/tasks/reparse_task/reparse").status_code == 401
            r = c.post("/tasks/reparse_task/reparse", headers=live.auth)
            assert r.status_code == 202, r.text
            out = r.json()
            assert [j["demo_id"] for j in out["jobs"]] == [did]
            assert [(n["demo_id"], n["reason"].split(":")[0]) for n in out["not_reparsable"]] == [
                ("typed", "uploaded as segments/1")]
            job = _poll(c, out["jobs"][0]["job"])
            assert job["state"] == "done" and job["reparse"] is True, job
            after = c.get(f"/demonstrations/{did}").json()["segments"]
            assert after != before
            assert min(s["end"] - s["start"] for s in after) >= 0.999 > min(s["end"] - s["start"] for s in before)
            rows = c.get("/sparql", params={"query": _PROV}).json()["results"]["bindings"]
            recorded = [json.loads(b["value"]["value"]) for b in rows]
            assert [s["min_duration"] for s in recorded] == [1.0]  # the new settings, and only they
            # a recording no longer kept (ingested before this existed) is reported, not parsed
            for p in kept:
                p.unlink()
            out = c.post("/tasks/reparse_task/reparse", headers=live.auth).json()
            assert out["jobs"] == [] and {n["demo_id"] for n in out["not_reparsable"]} == {did, "typed"}
            # the recording goes with its demonstration
            tracks["demo_id"] = "second"
            assert c.post("/demonstrations?wait=true", json=tracks, headers=live.auth).status_code == 201
            assert len(list((tmp_path / "recordings").iterdir())) == 1
            assert c.delete("/demonstrations/second", headers=live.auth).status_code == 200
            assert list((tmp_path / "recordings").iterdir()) == []
    finally:
        live.stop()
