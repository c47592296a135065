"""Bad input that used to cost the server (500s, seconds of CPU, gigabytes) is a 4xx naming what is
wrong, and nothing is written: deep nesting, names that are path steps, oversized recordings,
compressed input that inflates. A real server; the store, the job table and the graph list are
compared before and after."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator

import numpy as np
import pytest
from live_server import Live, settings, start_server
from testdata import EXAMPLES

from ingest.formats import parse_file, to_npz
from ingest.input_limits import MAX_DECOMPRESSED, MAX_FRAMES


@pytest.fixture(scope="module")
def server() -> Iterator[Live]:
    live = start_server(settings())
    yield live
    live.stop()


def _state(live: Live) -> tuple[str, str, str]:
    """The graphs, the jobs not failed, the demonstrations. An upload the web process cannot refuse
    from its header is refused by the worker: a failed job, nothing else."""
    with live.client() as c:
        graphs = c.get("/sparql", params={"query": "SELECT ?g (COUNT(*) AS ?n) { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g ORDER BY ?g"},
                       headers={"accept": "text/csv"}).text
        jobs = {k: v for k, v in c.get("/health").json()["jobs"].items() if k != "failed"}
        return graphs, json.dumps(jobs, sort_keys=True), c.get("/demonstrations").text


def _segments() -> dict:
    return json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())


def _upload(live: Live, body: bytes, name: str = "x.json", ctype: str = "application/json"):
    with live.client() as c:
        return c.post("/demonstrations", params={"wait": "true"}, headers=live.auth,
                      files={"file": (name, body, ctype)})


def _deep_extra() -> bytes:
    doc = _segments()
    doc["demo_id"] = "deep-extra"
    text = json.dumps(doc)
    return (text[:-1] + ', "extra": ' + "[" * 900 + "]" * 900 + "}").encode()


def _zero_npz(frames: int) -> bytes:
    doc = parse_file(str(next(EXAMPLES.glob("*.tracks.json"))))
    z = np.load(io.BytesIO(to_npz(doc)))
    arrays = {k: z[k] for k in z.files}
    arrays["time"] = np.arange(frames, dtype=float) / 120
    for k in arrays:
        if k.startswith(("hands/", "objects/")) and arrays[k].ndim >= 3:
            arrays[k] = np.zeros((frames, *arrays[k].shape[1:]))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def _inflating_npz() -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, header=np.array('{"format": "tracks/1"}'), time=np.zeros(MAX_DECOMPRESSED // 8 + 1))
    return buf.getvalue()


CASES = {
    "nesting 100000 deep": (b"[" * 100_000, "nested"),
    "extra field nested 900 deep": (_deep_extra(), "nested"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_deep_nesting_is_422(server: Live, name: str):
    body, says = CASES[name]
    before = _state(server)
    r = _upload(server, body)
    assert r.status_code == 422 and says in r.json()["error"], r.text
    assert _state(server) == before


@pytest.mark.parametrize("field,value", [("demo_id", ".."), ("demo_id", "."), ("demo_id", "-"),
                                         ("demo_id", ":" * 90), ("demo_id", "a" * 81), ("task", ".."),
                                         ("task", "a/b")])
def test_names_follow_the_one_id_rule(server: Live, field: str, value: str):
    doc = _segments()
    doc[field] = value
    before = _state(server)
    r = _upload(server, json.dumps(doc).encode())
    assert r.status_code == 422 and r.json()["where"] == field, r.text
    assert _state(server) == before


@pytest.mark.parametrize("path", ["-", "demo/%2E%2E", "%2E", "demo/a..b"])
def test_graph_store_paths_follow_the_rule(server: Live, path: str):
    before = _state(server)
    with server.client() as c:
        r = c.put(f"/rdf-graphs/{path}", content=b"<http://x/s> <http://x/p> 1 .",
                  headers={**server.auth, "content-type": "text/turtle"})
    assert r.status_code == 400 and "not a valid name" in r.json()["error"], r.text
    assert _state(server) == before


def test_oversized_and_inflating_npz_are_422(server: Live):
    before = _state(server)
    small = _zero_npz(MAX_FRAMES + 1)
    assert len(small) < 2 * 2**20  # compressed zeros: a small body
    r = _upload(server, small, "zeros.npz", "application/octet-stream")
    assert r.status_code == 422 and r.json()["where"] == "time" and "frames" in r.json()["error"], r.text
    r = _upload(server, _inflating_npz(), "bomb.npz", "application/octet-stream")
    assert r.status_code == 422 and "inflates" in r.json()["error"], r.text
    assert _state(server) == before


def test_a_good_upload_still_passes(server: Live):
    doc = _segments()
    doc["demo_id"] = "kth:p1.take-2"  # ':' and single dots are fine
    r = _upload(server, json.dumps(doc).encode())
    assert r.status_code == 201, r.text
