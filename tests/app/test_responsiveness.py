"""What keeps planner lookups answering while the ingest writer thread of the same process computes:
the web process's switch interval (how long a thread may hold the interpreter while another waits)."""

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
