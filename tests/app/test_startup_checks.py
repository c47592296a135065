"""Start-up checks: what the job table believes stored is compared with the store, and a stale
dedup record (its store lost or restored from an older backup) is forgotten and reported, so a
re-upload is stored again instead of answered "done" with nothing written. Real servers, restarted
on the same data directory."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from live_server import settings, start_server
from testdata import EXAMPLES


def _doc(demo_id: str) -> bytes:
    doc = json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())
    doc["demo_id"] = demo_id
    return json.dumps(doc).encode()


def _upload(live, body: bytes):
    with live.client() as c:
        return c.post("/demonstrations", params={"wait": "true"}, content=body,
                      headers={**live.auth, "content-type": "application/json"})


def test_a_lost_store_does_not_leave_stale_dedup_records(tmp_path: Path):
    data = tmp_path / "data"
    data.mkdir()
    live = start_server(settings(store=None, data_dir=str(data)))
    try:
        assert _upload(live, _doc("kept-a")).status_code == 201
        assert _upload(live, _doc("lost-b")).status_code == 201
    finally:
        live.stop()
    shutil.rmtree(data / "store")  # the store is gone (a disk replaced, a restore from an old backup)
    live = start_server(settings(store=None, data_dir=str(data)))
    try:
        problems = live.app.state.runtime.workers.problems
        assert any("forgot 2 dedup record" in p for p in problems), problems
        r = _upload(live, _doc("lost-b"))
        assert r.status_code == 201, r.text
        with live.client() as c:
            assert c.get("/demonstrations/lost-b").status_code == 200  # stored again, not just "done"
    finally:
        live.stop()
