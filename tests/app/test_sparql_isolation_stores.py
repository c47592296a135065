"""/sparql is isolated on every store, not only the embedded on-disk one: on the memory store
(``--memory``) and on a remote store (a real ``oxigraph serve``), a runaway query runs in a killable,
memory-limited worker process, so the server stays small, answers 503 at the deadline, the planner
endpoints answer meanwhile, and the next queries are answered (queued, not refused) instead of
waiting behind threads stuck in the runaway. Real servers, loopback only."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from live_server import Live, settings, start_server
from oxiserver import OxigraphServer
from sparql_runaway import RUNAWAY, UPDATE, count, settled, watch_runaway

# on the remote: an ORDER BY over an aggregate of 800^3 rows (minutes of the server's CPU, little
# memory, so the test machine is spared): the remote server's own timeout (40 s) stops it there
RUNAWAY_REMOTE = ("SELECT ?c (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?a ?b ?c . ?d ?e ?f . ?x ?y ?z } } "
                  "GROUP BY ?c ORDER BY ?c")


def _load(live: Live, n: int) -> None:
    data = "".join(f"<http://x/s{i}> <http://x/p> {i} .\n" for i in range(n)).encode()
    with live.client() as c:
        r = c.put("/rdf-graphs", params={"graph": "http://x/g"}, content=data,
                  headers={**live.auth, "content-type": "text/turtle"})
        assert r.status_code in (201, 204), r.text


@pytest.fixture(scope="module")
def memory() -> Iterator[Live]:
    live = start_server(settings(store="memory", sparql_timeout=5.0, sparql_memory_mb=768, sparql_workers=1,
                                 sparql_queue=8, sparql_per_client=9))
    _load(live, 3000)
    yield live
    live.stop()


@pytest.fixture(scope="module")
def remote_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[OxigraphServer]:
    server = OxigraphServer(tmp_path_factory.mktemp("oxigraph-runaway"), timeout_s=40)
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="module")
def remote(remote_server: OxigraphServer) -> Iterator[Live]:
    live = start_server(settings(store=f"oxigraph+{remote_server.url}", sparql_timeout=8.0, sparql_memory_mb=768,
                                 sparql_workers=2, sparql_queue=16, sparql_per_client=17))
    _load(live, 800)
    yield live
    live.stop()


@pytest.mark.parametrize("which", ["memory", "remote"])
def test_runaway_order_by_is_stopped_in_a_worker_process(which: str, request: pytest.FixtureRequest):
    live: Live = request.getfixturevalue(which)
    pool = live.app.state.runtime.sparql_pool
    assert pool is not None, f"/sparql on the {which} store runs in the server's threads"
    settled(live)
    with live.client() as c:
        assert count(c) == (3000 if which == "memory" else 800)
    died, timeouts = pool.died, pool.timeouts
    r, base, peak, answered = watch_runaway(live, RUNAWAY if which == "memory" else RUNAWAY_REMOTE)
    assert r.status_code == 503 and r.headers["retry-after"], r.text
    assert "MiB" in r.json()["error"] or "longer than" in r.json()["error"], r.text
    assert (pool.died, pool.timeouts) != (died, timeouts)  # its process was killed, or died at its memory limit
    assert peak - base < 200, f"the server grew from {base:.0f} to {peak:.0f} MB"
    assert answered > 0
    settled(live)
    with live.client() as c:
        assert count(c) == (3000 if which == "memory" else 800)


def test_memory_store_queries_see_every_write_and_runaway_updates_touch_nothing(memory: Live):
    settled(memory)
    with memory.client() as c:
        r = c.post("/sparql/update", headers={**memory.auth, **UPDATE},
                   content="INSERT { GRAPH <http://x/h> { ?a <http://x/q> ?f } } "
                           "WHERE { GRAPH ?g { ?a ?b ?c . ?d ?e ?f . ?x ?y ?z } }")
        assert r.status_code == 503, r.text
        settled(memory)  # its worker replaced
        assert count(c) == 3000
        for n in (3001, 3002):  # each query after a write reads a fresh snapshot
            r = c.post("/sparql/update", headers={**memory.auth, **UPDATE},
                       content=f"INSERT DATA {{ GRAPH <http://x/h> {{ <http://x/a> <http://x/b> {n} }} }}")
            assert r.status_code == 204, r.text
            assert count(c) == n
        r = c.post("/sparql/update", headers={**memory.auth, **UPDATE}, content="CREATE GRAPH <http://x/empty>")
        assert r.status_code == 204, r.text
        r = c.get("/sparql", params={"query": "ASK { GRAPH <http://x/empty> { } }"})
        assert r.status_code == 200 and r.json()["boolean"] is True, r.text  # an empty graph is in the snapshot too
        r = c.post("/sparql/update", headers={**memory.auth, **UPDATE},
                   content="DROP GRAPH <http://x/h> ; DROP GRAPH <http://x/empty>")
        assert r.status_code == 204 and count(c) == 3000


def test_remote_store_is_back_after_runaways_and_queues_small_queries(remote: Live):
    """Two runaways hold both workers; the remote server computes them for up to its own 40 s. The
    threads of before stayed blocked reading the remote's answer, so the next query waited behind
    them and answered 503; now the workers are killed at the 8 s deadline (the connection closed)
    and the next queries are answered. Meanwhile 8 clients' small queries queue for one worker."""
    settled(remote)
    results: dict[int, httpx.Response] = {}

    def runaway(k: int) -> None:
        with remote.client() as c:
            results[k] = c.get("/sparql", params={"query": RUNAWAY_REMOTE})

    threads = [threading.Thread(target=runaway, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert [results[k].status_code for k in range(2)] == [503, 503], [results[k].text for k in results]
    with remote.client() as c:  # within its own deadline: no thread is left waiting for the remote
        r = c.get("/sparql", params={"query": "ASK { GRAPH ?g { ?s ?p 42 } }"})
    assert r.status_code == 200 and r.json()["boolean"] is True, r.text

    statuses: list[int] = []
    lock = threading.Lock()
    slow = threading.Thread(target=runaway, args=(2,))
    slow.start()
    pool = remote.app.state.runtime.sparql_pool
    deadline = time.monotonic() + 30
    while not pool._admitted and time.monotonic() < deadline:  # the runaway holds a worker
        time.sleep(0.02)

    def ask() -> None:
        with remote.client() as c:
            got = c.get("/sparql", params={"query": "ASK { GRAPH ?g { ?s ?p 7 } }"}).status_code
            with lock:
                statuses.append(got)

    askers = [threading.Thread(target=ask) for _ in range(8)]
    for t in askers:
        t.start()
    for t in askers:
        t.join(120)
    slow.join(120)
    assert statuses == [200] * 8
    assert results[2].status_code == 503


def test_remote_store_update_goes_through_a_worker(remote: Live):
    settled(remote)
    pool = remote.app.state.runtime.sparql_pool
    with remote.client() as c:
        r = c.post("/sparql/update", headers={**remote.auth, **UPDATE},
                   content="INSERT DATA { GRAPH <http://x/h> { <http://x/a> <http://x/b> 1 } }")
        assert r.status_code == 204, r.text
        assert count(c) == 801
        r = c.post("/sparql/update", headers={**remote.auth, **UPDATE}, content="DROP GRAPH <http://x/h>")
        assert r.status_code == 204 and count(c) == 800
    paths = {w.path for w in pool._procs}
    assert "shared" in paths and paths <= {"shared", None}, paths  # the workers hold the server's handle, no checkpoint
    assert not os.path.exists(remote.app.state.runtime.data.sparql_checkpoints) or \
        not os.listdir(remote.app.state.runtime.data.sparql_checkpoints)


def test_the_pool_refuses_a_store_it_cannot_read_from_another_process(tmp_path: Path):
    from app.services.sparql_pool import QueryPool
    from ontology.store import open_store

    store = open_store(str(tmp_path / "store"))
    store.close()
    ro = open_store(str(tmp_path / "store"), read_only=True)
    with pytest.raises(ValueError, match="neither through checkpoints"):
        QueryPool(ro, str(tmp_path / "cp"), workers=1, queue=1, per_client=1, timeout=1, update_timeout=1,
                  max_rows=1, memory_mb=512)
