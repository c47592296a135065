"""A task's parser settings over HTTP (GET open, PUT with the token), used by the task's next uploads
and recorded in their graphs (PROV-O), over a real server."""

from __future__ import annotations

import json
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
