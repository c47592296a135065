"""The canned-answer cache is bounded by size as well as count: PNG and SVG answers cannot grow it
without limit, and one huge answer does not push out everything else."""

from __future__ import annotations

from app.cache import ResponseCache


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
