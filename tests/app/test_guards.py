"""The researcher-SPARQL guards: a slow query answers 503 (and does not block the planner endpoints),
a large result answers 413, a full worker pool answers 503 at once. Ordering, not timing, is asserted."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import httpx
import pytest
from live_server import Live, settings, start_server

# 400 triples -> a 64-million-row cartesian product: far past any timeout, streamed row by row
SLOW = "SELECT * { ?a ?p ?b . ?c ?q ?d . ?e ?r ?f }"


@pytest.fixture(scope="module")
def guarded() -> Iterator[Live]:
    # one worker and one waiting query: the third and fourth at once are busy
    live = start_server(settings(sparql_timeout=2.0, sparql_max_rows=10**9, sparql_workers=1, sparql_queue=1,
                                 sparql_per_client=2))
    data = "".join(f"<http://x/s{i}> <http://x/p> {i} .\n" for i in range(400)).encode()
    with live.client() as c:
        assert c.put("/rdf-graphs", params={"graph": "http://x/g"}, content=data,
                     headers={**live.auth, "content-type": "text/turtle"}).status_code == 201
    yield live
    live.stop()


def test_slow_query_503_while_planner_endpoints_answer(guarded: Live):
    result: dict[str, httpx.Response] = {}

    def slow() -> None:
        with guarded.client() as c:
            result["slow"] = c.get("/sparql", params={"query": SLOW})

    t = threading.Thread(target=slow)
    t.start()
    answered_while_slow_ran = False
    with guarded.client() as c:
        for i in range(5):
            assert c.get("/health").status_code == 200
            assert c.get("/primitives", params={"motion": "hold", "object": "table_top"}).status_code == 200
            if i == 0:  # the first round answered during the slow query (five rounds took > its 2 s at load 15)
                answered_while_slow_ran = t.is_alive()
    t.join(60)
    assert answered_while_slow_ran, "the planner endpoints answered only after the slow query"
    r = result["slow"]
    assert r.status_code == 503 and "longer than 2 s" in r.json()["error"]
    with guarded.client() as c:
        assert "taskkb_sparql_timeouts_total 1\n" in c.get("/metrics").text
        # the worker was freed (or, killed, replaced: seconds on a loaded machine): a quick query goes through again
        deadline = time.monotonic() + 60
        while (r := c.get("/sparql", params={"query": "ASK { ?s ?p 3 }"})).status_code == 503:
            assert time.monotonic() < deadline, "the worker was never freed"
            time.sleep(0.2)
        assert r.json()["boolean"] is True


def test_busy_workers_answer_503_at_once(guarded: Live):
    statuses: list[tuple[int, str]] = []
    lock = threading.Lock()

    def slow() -> None:
        with guarded.client() as c:
            r = c.get("/sparql", params={"query": SLOW})
            with lock:
                statuses.append((r.status_code, r.json()["error"]))

    threads = [threading.Thread(target=slow) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert all(s == 503 for s, _ in statuses) and len(statuses) == 4
    assert any("busy" in e for _, e in statuses), statuses


@pytest.mark.parametrize("backend", ["memory", "remote"])
def test_result_cap_413(backend: str, request: pytest.FixtureRequest):
    """The cap holds while the result streams, from the embedded store and from a remote one."""
    store = "memory" if backend == "memory" else request.getfixturevalue("oxigraph_server").url
    live = start_server(settings(store=store, sparql_max_rows=50))
    try:
        data = "".join(f"<http://x/s{i}> <http://x/p> {i} .\n" for i in range(100)).encode()
        with live.client() as c:
            c.post("/sparql/update", content="DROP ALL", headers={**live.auth, "content-type": "application/sparql-update"})
            c.put("/rdf-graphs", params={"graph": "http://x/g"}, content=data,
                  headers={**live.auth, "content-type": "text/turtle"})
            r = c.get("/sparql", params={"query": "SELECT * { ?s ?p ?o }"})
            assert r.status_code == 413 and "50" in r.json()["error"]
            r = c.get("/sparql", params={"query": "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }"})
            assert r.status_code == 413
            r = c.get("/sparql", params={"query": "SELECT * { ?s ?p ?o } LIMIT 50"})
            assert r.status_code == 200 and len(r.json()["results"]["bindings"]) == 50
    finally:
        live.stop()


def test_slow_query_on_a_remote_store_stops_at_the_deadline(oxigraph_server):
    """The remote store streams too: the guard stops reading the server's answer at the deadline
    (read whole, the 64-million-row answer would hold the worker for minutes) and frees the worker."""
    live = start_server(settings(store=oxigraph_server.url, sparql_timeout=2.0, sparql_max_rows=10**9,
                                 sparql_workers=1))
    try:
        data = "".join(f"<http://x/s{i}> <http://x/p> {i} .\n" for i in range(400)).encode()
        with live.client() as c:
            c.post("/sparql/update", content="DROP ALL", headers={**live.auth, "content-type": "application/sparql-update"})
            assert c.put("/rdf-graphs", params={"graph": "http://x/g"}, content=data,
                         headers={**live.auth, "content-type": "text/turtle"}).status_code == 201
            r = c.get("/sparql", params={"query": SLOW})
            assert r.status_code == 503 and "longer than 2 s" in r.json()["error"]
            deadline = time.monotonic() + 30
            while (r := c.get("/sparql", params={"query": "ASK { ?s ?p 3 }"})).status_code == 503:
                assert time.monotonic() < deadline, "the worker was never freed"
                time.sleep(0.2)
            assert r.json()["boolean"] is True
    finally:
        live.stop()
