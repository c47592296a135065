"""A full disk loses nothing: uploads answer 507 with Retry-After (or are accepted and stay queued),
no accepted job fails, /health says `degraded` and why, and once space returns the queue drains and
the store takes writes again, without a restart. A real server whose data directory is a small tmpfs
(CI runs as root); without root, the same with ENOSPC raised at the store layer."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from live_server import Live, settings, start_server
from testdata import EXAMPLES

from ontology.backends.oxigraph import OxigraphStore

ROOT_USER = os.geteuid() == 0


def _doc(demo_id: str) -> bytes:
    doc = json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())
    doc["demo_id"] = demo_id
    return json.dumps(doc).encode()


class _Disk:
    """The data directory's disk: a tmpfs filled and emptied for real, or a store that raises ENOSPC."""

    def __init__(self, root: Path, monkeypatch: pytest.MonkeyPatch):
        self.root = root
        self.mp = monkeypatch
        self.mounted = False
        if ROOT_USER:
            root.mkdir()
            subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(root)], check=True)
            self.mounted = True

    def fill(self) -> None:
        if not self.mounted:
            def full(*_a: object, **_k: object) -> None:
                raise OSError(errno.ENOSPC, "No space left on device")
            self.mp.setattr(OxigraphStore, "update", full)
            self.mp.setattr("ontology.settings.DataDir.write_probe", lambda _self, size=0: "the disk is full")
            return
        with open(self.root / "filler", "wb") as f:
            try:
                while True:
                    f.write(b"\0" * 2**20)
                    f.flush()
            except OSError:
                pass

    def free(self) -> None:
        if not self.mounted:
            self.mp.undo()
            return
        (self.root / "filler").unlink()

    def close(self) -> None:
        if self.mounted:
            subprocess.run(["umount", "-l", str(self.root)], check=False)


@pytest.fixture()
def full_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[Live, _Disk]]:
    disk = _Disk(tmp_path / "disk", monkeypatch)
    try:
        (disk.root / "data").mkdir(parents=True)
        live = start_server(settings(store=None, data_dir=str(disk.root / "data")))
        try:
            yield live, disk
        finally:
            live.stop()
    finally:
        disk.close()


def _wait_for(check, what: str, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while not check():
        assert time.monotonic() < deadline, what
        time.sleep(0.2)


def test_a_full_disk_loses_nothing_and_recovers_without_restart(full_disk: tuple[Live, _Disk]):
    live, disk = full_disk
    with live.client() as c:
        r = c.post("/demonstrations", params={"wait": "true"}, content=_doc("before-full"),
                   headers={**live.auth, "content-type": "application/json"})
        assert r.status_code == 201, r.text
        disk.fill()
        health = c.get("/health")
        assert health.status_code == 503 and health.json()["status"] == "degraded", health.text
        assert "full" in health.json()["reason"]
        r = c.post("/demonstrations", content=_doc("while-full"), headers={**live.auth, "content-type": "application/json"})
        assert r.status_code in (202, 507), r.text
        accepted = r.status_code == 202
        if accepted:  # the job table had room: the job waits, it never fails
            job = r.json()["job"]
            for _ in range(15):
                state = c.get(f"/jobs/{job}").json()["state"]
                assert state in ("queued", "running"), state
                time.sleep(0.2)
        else:
            assert r.headers["retry-after"] and "full" in r.json()["error"]
        r = c.delete("/demonstrations/before-full", headers=live.auth)
        assert r.status_code == 507 and r.headers["retry-after"], r.text
        assert c.get("/demonstrations/before-full").status_code == 200

        disk.free()
        if accepted:
            _wait_for(lambda: c.get(f"/jobs/{job}").json()["state"] == "done", "the queued job never finished")
        else:
            r = c.post("/demonstrations", params={"wait": "true"}, content=_doc("while-full"),
                       headers={**live.auth, "content-type": "application/json"})
            assert r.status_code == 201, r.text
        assert c.get("/demonstrations/while-full").status_code == 200
        _wait_for(lambda: c.get("/health").status_code == 200, "/health stayed degraded")
        assert c.delete("/demonstrations/before-full", headers=live.auth).status_code == 200
        assert c.get("/health").json()["jobs"].get("failed", 0) == 0


def test_jobs_accepted_before_the_disk_filled_stay_queued(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """The ingest writer meets the full disk: the job goes back to the queue (never `failed`, its
    payload kept) and is written once space returns."""
    disk = _Disk(tmp_path / "disk", monkeypatch)
    try:
        (disk.root / "data").mkdir(parents=True)
        live = start_server(settings(store=None, data_dir=str(disk.root / "data"), serve_ingest=False))
        try:
            with live.client() as c:
                r = c.post("/demonstrations", content=_doc("queued-then-full"),
                           headers={**live.auth, "content-type": "application/json"})
                assert r.status_code == 202, r.text
                job = r.json()["job"]
                disk.fill()
                live.app.state.runtime.workers.start()  # the writer comes to it on a full disk
                _wait_for(lambda: live.app.state.runtime.workers.degraded is not None, "the writer never hit the disk")
                for _ in range(10):
                    assert c.get(f"/jobs/{job}").json()["state"] in ("queued", "running")
                    time.sleep(0.2)
                assert "full" in c.get("/health").json()["reason"]
                disk.free()
                _wait_for(lambda: c.get(f"/jobs/{job}").json()["state"] == "done", "the job never finished")
                assert c.get("/demonstrations/queued-then-full").status_code == 200
                _wait_for(lambda: c.get("/health").status_code == 200, "/health stayed degraded")
        finally:
            live.stop()
    finally:
        disk.close()
