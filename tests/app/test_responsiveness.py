"""What keeps the web process answering under concurrent load: its switch interval (how long a thread
may hold the interpreter while another waits, e.g. the ingest writer thread while lookups wait), and
``/health``'s write probe, which concurrent calls must not trip over."""

from __future__ import annotations

import sys


def test_the_app_sets_the_web_process_switch_interval(tmp_path) -> None:
    """``create_app`` sets Python's switch interval from the settings (default 0.5 ms, not Python's
    5 ms): the event loop waits at most that long per handoff for a computing writer thread."""
    from live_server import settings

    from app.main import create_app

    before = sys.getswitchinterval()
    try:
        sys.setswitchinterval(0.005)
        for given, expected in (({}, 0.0005), ({"switch_interval_ms": 2}, 0.002)):
            app = create_app(settings(data_dir=str(tmp_path / str(expected)), **given))
            app.state.runtime.jobs.close()
            assert sys.getswitchinterval() == expected
    finally:
        sys.setswitchinterval(before)


def test_concurrent_write_probes_do_not_remove_each_others_file(tmp_path) -> None:
    """``/health`` probes the data directory on every call, from several worker threads at once:
    each probe writes a file of its own, so none reports the directory unwritable because another
    removed the shared probe file first (it did: 25 of 480 /health calls from 8 clients were 503)."""
    import threading

    from ontology.settings import DataDir

    data = DataDir(str(tmp_path))
    found: list[str | None] = []

    def probe() -> None:
        found.extend(data.write_probe(size=1) for _ in range(100))

    threads = [threading.Thread(target=probe) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert found == [None] * 800
    assert list(tmp_path.iterdir()) == []  # nothing left behind
