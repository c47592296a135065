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


def _flip(path: Path, at: float) -> None:
    with open(path, "r+b") as f:
        f.seek(int(path.stat().st_size * at))
        chunk = f.read(16)
        f.seek(int(path.stat().st_size * at))
        f.write(bytes(b ^ 0xFF for b in chunk))


def test_a_damaged_store_block_is_reported_at_start_not_at_the_next_upload(tmp_path: Path, caplog):
    data = tmp_path / "data"
    data.mkdir()
    for demo_id in ("first", None):  # the second start records the table files the first one wrote
        live = start_server(settings(store=None, data_dir=str(data)))
        try:
            if demo_id:
                assert _upload(live, _doc(demo_id)).status_code == 201
                assert _upload(live, _doc("second")).status_code == 201
            with live.client() as c:
                assert c.get("/health").json()["checks"] == []
        finally:
            live.stop()
    recorded = json.loads((data / "store.sums").read_text())["files"]
    name = max((n for n in recorded if (data / "store" / n).exists()), key=lambda n: (data / "store" / n).stat().st_size)
    _flip(data / "store" / name, 0.3)  # a data block: RocksDB opens the file without reading it
    live = start_server_degraded(data)
    try:
        with live.client() as c:
            r = c.get("/health")
        assert r.status_code == 503, r.text
        body = r.json()
        assert body["status"] == "degraded" and f"table file {name}" in body["reason"], body
        assert "restore" in body["reason"] and body["checks"], body
        assert any(f"table file {name}" in m and "restore" in m for m in caplog.messages), caplog.messages
    finally:
        live.stop()


def start_server_degraded(data: Path):
    """A server whose /health is 503 from the start (``start_server`` waits for a 200 by default)."""
    return start_server(settings(store=None, data_dir=str(data)), health=(200, 503))
