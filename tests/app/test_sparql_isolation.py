"""Researcher SPARQL cannot be turned against the server: runaway queries and updates are stopped
in their worker process (memory limit, deadline by killing) while the server stays small and the
planner endpoints answer; queries queue instead of failing at once; SERVICE and LOAD reach nothing.
Real servers over the embedded on-disk store, a loopback listener of the test's own."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from live_server import Live, settings, start_server
from sparql_runaway import RUNAWAY, UPDATE, count, settled, watch_runaway


def _server(tmp: Path, **kw: object) -> Live:
    live = start_server(settings(store=None, data_dir=str(tmp), **kw))
    data = "".join(f"<http://x/s{i}> <http://x/p> {i} .\n" for i in range(3000)).encode()
    with live.client() as c:
        assert c.put("/rdf-graphs", params={"graph": "http://x/g"}, content=data,
                     headers={**live.auth, "content-type": "text/turtle"}).status_code == 201
    return live


@pytest.fixture(scope="module")
def isolated(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    live = _server(tmp_path_factory.mktemp("data"), sparql_timeout=5.0, sparql_memory_mb=768, sparql_workers=1,
                   sparql_queue=8, sparql_per_client=9)  # above the 8 clients (each connection has its share)
    yield live
    live.stop()


def _pids(live: Live) -> list[int]:
    pool = live.app.state.runtime.sparql_pool
    return [w.proc.pid for w in pool._procs]


def test_runaway_order_by_is_stopped_in_its_process(isolated: Live):
    settled(isolated)
    with isolated.client() as c:
        assert count(c) == 3000  # the worker is up
    before = _pids(isolated)
    r, base, peak, answered = watch_runaway(isolated, RUNAWAY)
    assert r.status_code == 503 and r.headers["retry-after"], r.text
    assert "MiB" in r.json()["error"] or "longer than" in r.json()["error"]
    assert peak - base < 200, f"the server grew from {base:.0f} to {peak:.0f} MB"
    assert answered > 0
    # the process that ran it is gone (no core kept busy) and a fresh one answers
    for pid in before:
        deadline = time.monotonic() + 30
        while os.path.exists(f"/proc/{pid}") and open(f"/proc/{pid}/stat").read().split()[2] != "Z":
            assert time.monotonic() < deadline, "the runaway's worker process still runs"
            time.sleep(0.1)
    settled(isolated)  # its replacement up (seconds on a loaded machine: the count's own 5 s ran out at load 20)
    with isolated.client() as c:
        assert count(c) == 3000
        assert "taskkb_sparql_worker_deaths_total" in c.get("/metrics").text


def test_runaway_update_is_stopped_before_it_touches_the_store(isolated: Live):
    settled(isolated)
    with isolated.client() as c:
        r = c.post("/sparql/update", headers={**isolated.auth, **UPDATE},
                   content="INSERT { GRAPH <http://x/h> { ?a <http://x/q> ?f } } "
                           "WHERE { GRAPH ?g { ?a ?b ?c . ?d ?e ?f . ?x ?y ?z } }")
        assert r.status_code == 503, r.text
        assert count(c) == 3000
        r = c.post("/sparql/update", headers={**isolated.auth, **UPDATE},
                   content="INSERT DATA { GRAPH <http://x/h> { <http://x/a> <http://x/b> 1 } }")
        assert r.status_code == 204, r.text
        assert count(c) == 3001  # the next query sees the update
        r = c.post("/sparql/update", headers={**isolated.auth, **UPDATE}, content="DROP GRAPH <http://x/h>")
        assert r.status_code == 204 and count(c) == 3000


def test_a_worker_lost_before_its_query_is_replaced_and_the_query_answered(isolated: Live):
    """A process that ended before the query was handed to it (here killed while idle) is not the
    query's fault: the query runs again on a fresh process instead of a 503."""
    settled(isolated)
    pool = isolated.app.state.runtime.sparql_pool
    (pid,) = _pids(isolated)
    os.kill(pid, signal.SIGKILL)
    pool._procs[0].proc.join(30)
    lost, died = pool.lost, pool.died
    with isolated.client() as c:
        assert count(c) == 3000
    assert (pool.lost, pool.died) == (lost + 1, died)
    assert _pids(isolated) != [pid]


def test_a_small_query_leaves_the_worker_most_of_its_memory_limit(isolated: Live):
    """glibc's per-thread arenas (64 MiB of address space each, as many as thread contention made)
    counted against RLIMIT_AS: a fresh worker opening the store peaked at 620-680 of its 768 MiB, and
    on a loaded machine past it (the query after a runaway got a 503). One arena keeps it far below."""
    settled(isolated)
    with isolated.client() as c:
        assert count(c) == 3000
    (pid,) = _pids(isolated)
    with open(f"/proc/{pid}/status") as f:
        peak = next(int(line.split()[1]) for line in f if line.startswith("VmPeak")) / 1024
    assert peak < 768 * 0.6, f"a worker's address space peaked at {peak:.0f} MiB for a count"


@pytest.fixture()
def patient(tmp_path: Path) -> Iterator[Live]:
    # one worker, as `isolated`, but a deadline far above the 8 queries' turns: the deadline counts the
    # wait in the queue, and on a loaded machine 8 turns took more than `isolated`'s 5 s (one 503)
    live = _server(tmp_path, sparql_timeout=60.0, sparql_workers=1, sparql_queue=8, sparql_per_client=9)
    yield live
    live.stop()


def test_small_queries_queue_instead_of_busy(patient: Live):
    """8 clients at once on one worker: every query waits its turn and is answered (not 503 busy)."""
    isolated = patient
    settled(isolated)
    statuses: list[int] = []
    lock = threading.Lock()

    def ask() -> None:
        with isolated.client() as c:
            r = c.get("/sparql", params={"query": "ASK { GRAPH ?g { ?s ?p 42 } }"})
            with lock:
                statuses.append(r.status_code)

    threads = [threading.Thread(target=ask) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert statuses == [200] * 8


@pytest.fixture()
def listener() -> Iterator[socket.socket]:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    s.setblocking(False)
    yield s
    s.close()


def _connections(s: socket.socket) -> int:
    n = 0
    while True:
        try:
            conn, _ = s.accept()
        except BlockingIOError:
            return n
        conn.close()
        n += 1


def test_service_and_load_reach_nothing(isolated: Live, listener: socket.socket):
    port = listener.getsockname()[1]
    target = f"http://127.0.0.1:{port}/"
    settled(isolated)
    with isolated.client() as c:
        for q in (f"ASK {{ SERVICE <{target}> {{ ?s ?p ?o }} }}", f"ASK {{ SERVICE SILENT <{target}> {{ ?s ?p ?o }} }}",
                  "SELECT * { BIND(<" + target + "> AS ?u) SERVICE ?u { ?s ?p ?o } }",
                  "ASK { SERVICE <\\u0068ttp://127.0.0.1:" + str(port) + "/> { ?s ?p ?o } }"):
            r = c.get("/sparql", params={"query": q})
            assert r.status_code == 400 and "not allowed" in r.json()["error"], (q, r.text)
        r = c.post("/sparql/update", headers={**isolated.auth, **UPDATE}, content=f"LOAD <{target}data.ttl>")
        assert r.status_code == 400 and "LOAD" in r.json()["error"], r.text
        r = c.post("/sparql/update", headers={**isolated.auth, **UPDATE},
                   content=f"LOAD SILENT <{target}data.ttl> INTO GRAPH <http://x/l>")
        assert r.status_code == 400, r.text
    time.sleep(0.5)  # a connection the server had made would be in the backlog by now
    assert _connections(listener) == 0


def test_an_allowed_service_does_connect(tmp_path: Path, listener: socket.socket):
    """The allow-list opens exactly what it names (and shows the listener above would see a connection)."""
    port = listener.getsockname()[1]
    live = _server(tmp_path, sparql_timeout=3.0, sparql_remote_allow=[f"http://127.0.0.1:{port}/"])
    try:
        with live.client() as c:
            r = c.get("/sparql", params={"query": f"ASK {{ SERVICE <http://127.0.0.1:{port}/sparql> {{ ?s ?p ?o }} }}"})
            assert r.status_code == 503, r.text  # the listener never answers
            r = c.get("/sparql", params={"query": f"ASK {{ SERVICE <http://127.0.0.1:{port + 1}/> {{ ?s ?p ?o }} }}"})
            assert r.status_code == 400
    finally:
        live.stop()
    assert _connections(listener) >= 1


def test_fair_share_per_client_address(tmp_path: Path):
    """Admission: one address holds at most ``per_client`` slots, the others still get theirs, and
    past the capacity everyone is told to retry."""
    from app.protocol.guards import Busy
    from app.services.sparql_pool import QueryPool
    from ontology.store import open_store

    store = open_store(str(tmp_path / "store"))
    pool = QueryPool(store, str(tmp_path / "cp"), workers=1, queue=3, per_client=2, timeout=1, update_timeout=1,
                     max_rows=10, memory_mb=512)
    try:
        pool._admit("10.0.0.1")
        pool._admit("10.0.0.1")
        with pytest.raises(Busy, match="this client"):
            pool._admit("10.0.0.1")
        pool._admit("10.0.0.2")
        pool._admit("10.0.0.3")
        with pytest.raises(Busy, match="retry later"):
            pool._admit("10.0.0.4")
        pool._leave("10.0.0.1")
        pool._admit("10.0.0.4")
        assert pool.rejected == 2
    finally:
        pool.stop()
        store.close()


def test_loopback_clients_have_a_share_per_connection(tmp_path: Path):
    """Every local process used to be one client (one loopback address): with a share of one query,
    a second connection was refused while the first one's query ran. Now each connection has its
    share: the second is queued and answered."""
    # the runaway dies at its worker's 768 MiB in a second or two, long before the 20 s deadline; the second
    # query waits for the replacement (a 3 s deadline ran out first at load 15-20)
    live = _server(tmp_path, sparql_timeout=20.0, sparql_memory_mb=768, sparql_workers=1, sparql_queue=1,
                   sparql_per_client=1)
    try:
        settled(live)
        result: dict[str, httpx.Response] = {}

        def runaway() -> None:
            with live.client() as c:
                result["r"] = c.get("/sparql", params={"query": RUNAWAY})

        t = threading.Thread(target=runaway)
        t.start()
        pool = live.app.state.runtime.sparql_pool
        deadline = time.monotonic() + 30
        while not any(pool._admitted.values()) and time.monotonic() < deadline:  # the runaway holds its share
            time.sleep(0.02)
        assert any(pool._admitted.values())
        with live.client() as other:  # another connection from the same address
            r = other.get("/sparql", params={"query": "ASK { ?s ?p ?o }"})
        t.join()
        assert r.status_code == 200 and r.json()["boolean"] is True, r.text
        assert result["r"].status_code == 503  # the runaway is still stopped
    finally:
        live.stop()
