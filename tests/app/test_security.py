"""Auth on every write (401 without or with a wrong token, nothing changed), constant-time compare,
request body limit, CORS, request ids, health and metrics."""

from __future__ import annotations

import hmac
from collections.abc import Iterator

import httpx
import pytest
from live_server import Live, settings, start_server

from app.auth import token_matches

WRITES = [
    ("POST", "/sparql/update", {"content-type": "application/sparql-update"}, b"DROP ALL"),
    ("POST", "/sparql", {"content-type": "application/x-www-form-urlencoded"}, b"update=DROP%20ALL"),
    ("POST", "/sparql", {"content-type": "application/sparql-update"}, b"DROP ALL"),
    ("PUT", "/rdf-graphs?graph=http://example.org/g", {"content-type": "text/turtle"}, b"<http://x/s> <http://x/p> 1 ."),
    ("POST", "/rdf-graphs/demo/x", {"content-type": "text/turtle"}, b"<http://x/s> <http://x/p> 1 ."),
    ("DELETE", "/rdf-graphs?graph=http://example.org/keep", {}, b""),
    ("POST", "/demonstrations", {"content-type": "application/json"}, b"{}"),
    ("DELETE", "/demonstrations/anything", {}, b""),
]


@pytest.fixture(scope="module")
def small_server() -> Iterator[Live]:
    live = start_server(settings(max_body_bytes=4096, cors_origins=["https://planner.example"]))
    with live.client() as c:
        c.put("/rdf-graphs", params={"graph": "http://example.org/keep"}, content=b"<http://x/s> <http://x/p> 1 .",
              headers={**live.auth, "content-type": "text/turtle"})
    yield live
    live.stop()


def _dump(c: httpx.Client) -> str:
    return c.get("/sparql", params={"query": "SELECT * { GRAPH ?g { ?s ?p ?o } } ORDER BY ?g ?s ?p ?o"},
                 headers={"accept": "text/csv"}).text


@pytest.mark.parametrize("method,path,headers,body", WRITES, ids=[f"{m} {p}" for m, p, _, _ in WRITES])
@pytest.mark.parametrize("auth", [None, "Bearer wrong-token", "Basic dGVzdDp0ZXN0", "Bearer"])
def test_writes_need_the_token(small_server: Live, method, path, headers, body, auth):
    with small_server.client() as c:
        before = _dump(c)
        h = dict(headers)
        if auth is not None:
            h["Authorization"] = auth
        r = c.request(method, path, content=body, headers=h)
        assert r.status_code == 401, r.text
        assert r.headers["www-authenticate"].startswith("Bearer")
        assert "token" in r.json()["error"]
        assert _dump(c) == before


def test_reads_are_open(small_server: Live):
    with small_server.client() as c:
        assert c.get("/rdf-graphs", params={"graph": "http://example.org/keep"}).status_code == 200
        assert c.get("/sparql", params={"query": "ASK {}"}).status_code == 200


def test_tokens_are_compared_in_constant_time(monkeypatch):
    calls = []
    real = hmac.compare_digest

    def spy(a, b):
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(hmac, "compare_digest", spy)
    assert token_matches("s3cret", "Bearer s3cret")
    assert not token_matches("s3cret", "Bearer s3creT")
    assert not token_matches("s3cret", "bearer")
    assert not token_matches("s3cret", None)
    assert calls == [(b"s3cret", b"s3cret"), (b"s3creT", b"s3cret"), (b"", b"s3cret")]


def test_body_limit_413_with_and_without_content_length(small_server: Live):
    big = b"query=" + b"A" * 10_000
    with small_server.client() as c:
        r = c.post("/sparql", content=big, headers={"content-type": "application/x-www-form-urlencoded"})
        assert r.status_code == 413 and "4096" in r.json()["error"]

        def chunks():
            for _ in range(10):
                yield b"A" * 1000

        r = c.post("/demonstrations", content=chunks(), headers={**small_server.auth, "content-type": "application/json"})
        assert r.status_code == 413
        assert c.get("/demonstrations").json()["total"] == 0


def test_cors_preflight_for_a_configured_origin(small_server: Live):
    with small_server.client() as c:
        r = c.options("/primitives", headers={"Origin": "https://planner.example", "Access-Control-Request-Method": "GET"})
        assert r.headers.get("access-control-allow-origin") == "https://planner.example"
        r = c.get("/health", headers={"Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in r.headers


def test_request_ids_health_and_metrics(small_server: Live):
    with small_server.client() as c:
        r = c.get("/health", headers={"X-Request-ID": "abc123"})
        assert r.headers["x-request-id"] == "abc123"
        h = r.json()
        assert h["status"] == "ok" and h["store"] == "reachable" and h["queue_depth"] == 0
        missing = c.get("/actions/nope/assistive")
        assert missing.json()["request_id"] == missing.headers["x-request-id"]
        text = c.get("/metrics").text
        assert 'taskkb_http_requests_total{method="GET",route="/health",status="200"}' in text
        assert 'taskkb_http_requests_total{method="GET",route="/actions/{name}/assistive",status="404"}' in text
        assert "taskkb_http_request_duration_seconds_bucket" in text and "taskkb_ingest_queue_depth 0" in text


def test_json_logs_carry_the_request_id(capfd):
    import json
    import logging

    from app.observability import JsonFormatter

    rec = logging.LogRecord("taskkb.http", logging.INFO, __file__, 1, "request", None, None)
    rec.fields = {"request_id": "r1", "status": 200}
    line = json.loads(JsonFormatter().format(rec))
    assert line["request_id"] == "r1" and line["status"] == 200 and line["msg"] == "request"


@pytest.fixture(scope="module")
def open_server() -> Iterator[Live]:
    """A --no-token server: writes only from this machine's own origin."""
    live = start_server(settings(token=None))
    yield live
    live.stop()


@pytest.mark.parametrize("headers", [
    {"origin": "https://evil.example"},  # a cross-origin form POST from a web page
    {"origin": "http://127.0.0.1:1"},  # another local origin
    {"host": "rebound.evil.example"},  # DNS rebinding: the page's name now points at 127.0.0.1
    {"sec-fetch-site": "cross-site"},
], ids=["cross-origin", "other-local-origin", "dns-rebinding", "sec-fetch-cross-site"])
def test_open_writes_refuse_other_origins_and_hosts(open_server: Live, headers: dict[str, str]):
    with open_server.client() as c:
        before = _dump(c)
        r = c.post("/sparql/update", content="INSERT DATA { GRAPH <http://x/csrf> { <http://x/s> <http://x/p> 1 } }",
                   headers={"content-type": "application/sparql-update", **headers})
        assert r.status_code == 403, r.text
        r = c.post("/sparql", content=b"update=DROP%20ALL",
                   headers={"content-type": "application/x-www-form-urlencoded", **headers})
        assert r.status_code == 403 and r.json()["status"] == 403 and "token" in r.json()["error"], r.text
        r = c.delete("/demonstrations/anything", headers=headers)
        assert r.status_code == 403, r.text
        assert _dump(c) == before


def test_open_writes_from_the_own_origin_pass(open_server: Live):
    with open_server.client() as c:
        r = c.post("/sparql", content=b"update=CLEAR%20SILENT%20GRAPH%20%3Chttp%3A%2F%2Fx%2Fg%3E",
                   headers={"content-type": "application/x-www-form-urlencoded",
                            "origin": open_server.url, "sec-fetch-site": "same-origin"})
        assert r.status_code == 204, r.text
        assert c.delete("/demonstrations/anything").status_code == 404  # a local tool (no Origin): allowed through


def test_empty_tokens_are_refused():
    from pydantic import ValidationError

    from ontology.settings import Settings

    for bad in ("", "   ", " padded "):
        with pytest.raises(ValidationError, match="non-empty"):
            Settings(token=bad)
    assert not token_matches("", "Bearer ")


def test_every_error_has_one_shape(small_server: Live):
    """FastAPI's own 404 / 405 / 422 answer in the documented error shape, as ours do."""
    with small_server.client() as c:
        for r in (c.get("/no/such/route"), c.delete("/health"), c.get("/demonstrations", params={"limit": "x"}),
                  c.post("/jobs/1"), c.get("/tasks/nope/graph", params={"format": "gif"})):
            body = r.json()
            assert set(body) >= {"error", "status"} and "detail" not in body and body["status"] == r.status_code, r.text
        assert "allow" in {k.lower() for k in c.delete("/health").headers}
