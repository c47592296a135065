"""The canned-answer cache is bounded by size as well as count: PNG and SVG answers cannot grow it
without limit, and one huge answer does not push out everything else."""

from __future__ import annotations

import json

from fastapi import Request

from app.cache import ResponseCache

_RESOLVED: list[str] = []


async def _counting_store(request: Request) -> object:
    """The route's own store, each resolution counted (a dependency override)."""
    if request.url.path == "/primitives":
        _RESOLVED.append(request.url.path)
    return request.app.state.runtime.store


def test_the_cache_is_bounded_by_bytes():
    cache = ResponseCache(max_entries=100, max_bytes=1000)
    stamp = cache.stamp()
    for k in range(4):
        cache.put(k, stamp, (b"x" * 240, "image/png"))
    assert all(cache.get(k, stamp) is not None for k in range(4))
    cache.put(4, stamp, b"y" * 240)  # 1200 bytes: cleared, then kept
    assert cache.get(4, stamp) is not None and cache.get(0, stamp) is None
    cache.put(5, stamp, b"z" * 300)  # over a quarter of the budget: not kept, the others stay
    assert cache.get(5, stamp) is None and cache.get(4, stamp) is not None
    cache.put(4, stamp, b"y" * 240)  # replacing an entry counts it once
    assert cache._bytes == 240


def test_the_cache_is_bounded_by_count():
    cache = ResponseCache(max_entries=2)
    stamp = cache.stamp()
    for k in range(3):
        cache.put(k, stamp, b"a")
    assert len(cache._entries) <= 2


def test_an_idle_server_keeps_its_cached_answers(tmp_path) -> None:
    """The ingest writer polls its (empty) queue all the time: that must not change the stamp cached
    answers are kept under (the queue's version), or nothing would ever be answered from the cache."""
    import time

    from live_server import settings, start_server

    live = start_server(settings(data_dir=str(tmp_path)))
    try:
        cache = live.app.state.runtime.cache
        stamp = cache.stamp()
        time.sleep(0.5)  # several polls of the writer
        assert cache.stamp() == stamp
        with live.client() as c:
            assert c.delete("/demonstrations/nope", headers=live.auth).status_code == 404
            assert c.get("/tasks").status_code == 200
        time.sleep(0.3)
        before = cache.stamp()
        live.app.state.runtime.jobs.bump_version()  # a write anywhere changes it
        assert cache.stamp() != before
    finally:
        live.stop()


def test_a_cached_answer_is_sent_before_routing(examples_dir) -> None:
    """The second GET of a lookup URL is answered from the kept bytes without routing (no dependency
    is resolved), with the route's status, content type and body, CORS and request id still applied
    and the request counted under the route's template; after a write the route answers again."""
    from live_server import settings, start_server

    from app.deps import get_store

    live = start_server(settings(cors_origins=["http://planner.example"]))
    resolved = _RESOLVED
    resolved.clear()

    try:
        body = next(iter(sorted(examples_dir.glob("*.truth.json")))).read_bytes()
        with live.client() as c:
            r = c.post("/demonstrations", params={"wait": "true"}, content=body,
                       headers={**live.auth, "content-type": "application/json"})
            assert r.status_code == 201, r.text
            live.app.dependency_overrides[get_store] = _counting_store
            url = "/primitives?motion=hold&object=table_top"
            first = c.get(url, headers={"Origin": "http://planner.example"})
            assert first.status_code == 200 and first.json(), first.text
            assert resolved == ["/primitives"]
            second = c.get(url, headers={"Origin": "http://planner.example", "X-Request-ID": "planner-1"})
            assert resolved == ["/primitives"], "the cached answer went through routing"
            assert second.content == first.content
            for name in ("content-type", "content-length", "access-control-allow-origin"):
                assert second.headers[name] == first.headers[name], name
            assert second.headers["x-request-id"] == "planner-1"
            assert c.get("/primitives?motion=hold&object=table_top&task=nope").json() == []  # another URL: routed
            assert resolved == ["/primitives"] * 2
            metrics = c.get("/metrics").text
            assert 'taskkb_http_requests_total{method="GET",route="/primitives",status="200"} 3' in metrics
            assert c.delete("/demonstrations/" + json.loads(body)["demo_id"], headers=live.auth).status_code in (200, 204)
            assert c.get(url).json() == []  # the write made the kept answer stale: routed, recomputed
            assert resolved == ["/primitives"] * 3
            assert c.head(url).status_code in (200, 405)  # not a GET: never from the kept bytes
    finally:
        live.app.dependency_overrides.clear()
        live.stop()


def test_concurrent_askers_of_one_url_share_one_computation() -> None:
    """After a write every reader misses at once: one computation answers them all."""
    import asyncio
    import threading

    from starlette.requests import Request as StarletteRequest

    from app.cache import cached_json

    cache = ResponseCache()
    started, release = threading.Event(), threading.Event()
    calls: list[int] = []

    def compute() -> list[dict]:
        calls.append(1)
        started.set()
        release.wait(30)
        return [{"name": "hold_table_top"}]

    def request() -> StarletteRequest:
        return StarletteRequest({"type": "http", "method": "GET", "path": "/primitives",
                                 "query_string": b"motion=hold&object=table_top", "headers": []})

    async def main() -> list[bytes]:
        askers = [asyncio.create_task(cached_json(cache, request(), compute)) for _ in range(4)]
        await asyncio.to_thread(started.wait, 30)  # the first computes; the others wait for it
        for _ in range(10):
            await asyncio.sleep(0)
        release.set()
        return [r.body for r in await asyncio.gather(*askers)]

    bodies = asyncio.run(main())
    assert calls == [1]
    assert bodies == [b'[{"name":"hold_table_top"}]'] * 4


def test_an_upload_with_wait_is_seen_at_once_without_a_second_write(tmp_path, examples_dir) -> None:
    """A lookup right after ``POST /demonstrations?wait=true`` answered sees the new demonstration
    (read your writes), yet the route records no write of its own in the job database: the writer's
    finish of the job is what moves every cache's stamp, one count per upload (before, the route
    bumped the version too, an fsync'd transaction on the event loop while lookups waited)."""
    import sqlite3

    from live_server import settings, start_server

    live = start_server(settings(data_dir=str(tmp_path)))
    db = str(tmp_path / "jobs.sqlite")

    def bumps() -> int:
        with sqlite3.connect(db) as con:
            if not con.execute("SELECT 1 FROM sqlite_master WHERE name='version'").fetchone():
                return 0
            row = con.execute("SELECT n FROM version WHERE id = 1").fetchone()
            return int(row[0]) if row else 0

    try:
        with live.client() as c:
            assert c.get("/tasks").json() == []  # cached, empty
            assert c.get("/primitives?motion=hold&object=table_top").json() == []
            before = bumps()
            for k, path in enumerate(sorted(examples_dir.glob("*.truth.json"))[:2], 1):
                r = c.post("/demonstrations", params={"wait": "true"}, content=path.read_bytes(),
                           headers={**live.auth, "content-type": "application/json"})
                assert r.status_code == 201, r.text
                assert [t["demonstrations"] for t in c.get("/tasks").json()] == [k]
                assert c.get("/primitives?motion=hold&object=table_top").json() != []
            assert bumps() == before + 2  # the two finishes, nothing from the route
    finally:
        live.stop()


def test_warmed_answers_are_kept_only_when_the_callers_write_was_the_only_one() -> None:
    """``recompute_asked`` recomputes the answers asked again since computed (most asked first, up
    to the limit); ``adopt`` keeps them as current only if the write counter moved by exactly one
    (the caller's publication) and no route of this process wrote meanwhile."""
    counter = [0]
    cache = ResponseCache(version=lambda: counter[0])
    computed: list[str] = []

    def compute(name: str):
        return lambda: computed.append(name) or f"{name}@{counter[0]}".encode()

    stamp = cache.stamp()
    for name in ("a", "b", "c"):
        cache.put(name, stamp, compute(name)(), compute(name))
    for _ in range(3):
        cache.get("b", stamp)
    cache.get("a", stamp)  # c: never asked again
    computed.clear()
    warmed = cache.recompute_asked(limit=1)
    assert computed == ["b"]  # the most asked one only
    counter[0] += 1  # the writer's publication
    assert cache.adopt(warmed) == 1
    assert cache.get("b", cache.stamp()) == b"b@0" and cache.get("a", cache.stamp()) is None

    for moved in (2, 0):  # another process wrote too / nothing was published
        warmed = cache.recompute_asked()
        assert {k for k, _, _ in warmed.answers} == {"a", "b"}  # a: asked since computed, never re-kept
        counter[0] += moved
        assert cache.adopt(warmed) == 0
    warmed = cache.recompute_asked()
    cache.invalidate()  # a write through this server's routes
    counter[0] += 1
    assert cache.adopt(warmed) == 0


def test_a_lookup_asked_again_is_current_after_an_upload_without_waiting_for_it(tmp_path, examples_dir) -> None:
    """A planner polling a lookup while demonstrations arrive: the writer recomputes that lookup
    before it marks each upload done, so the next ask right after ``?wait=true`` is answered from
    the kept bytes (no routing) and already counts the new demonstration; with
    ``cache_warm_answers=0`` the ask is routed and recomputed instead."""
    from live_server import settings, start_server

    from app.deps import get_store

    truths = sorted(examples_dir.glob("*.truth.json"))[:2]
    url = "/primitives?motion=hold&object=table_top"
    for warm, routed_after in ((8, 0), (0, 1)):
        live = start_server(settings(data_dir=str(tmp_path / f"warm{warm}"), cache_warm_answers=warm))
        resolved = _RESOLVED
        try:
            with live.client() as c:
                headers = {**live.auth, "content-type": "application/json"}

                def upload(path, c=c, headers=headers) -> None:
                    r = c.post("/demonstrations", params={"wait": "true"}, content=path.read_bytes(), headers=headers)
                    assert r.status_code == 201, r.text

                upload(truths[0])
                live.app.dependency_overrides[get_store] = _counting_store
                resolved.clear()
                before = c.get(url).content
                assert c.get(url).content == before and resolved == ["/primitives"]  # asked again: cached
                upload(truths[1])
                after = c.get(url)
                assert after.status_code == 200
                assert len(resolved) == 1 + routed_after, resolved
                live.app.state.runtime.cache.invalidate()  # forget it: the route computes it afresh
                fresh = c.get(url).content
                assert after.content == fresh != before  # current: the second demonstration counted
        finally:
            live.app.dependency_overrides.clear()
            live.stop()
