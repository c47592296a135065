"""A read-only data directory loses nothing: writes answer 507 with Retry-After, accepted jobs stay
queued (never `failed`), `/health` says `degraded` and why.

As root (CI), the data directory is a small ext4 file system on a loop device that the kernel turns
read-only under the live server (``trigger_fs_error`` with ``errors=remount-ro``: what a failing disk
does). Linux refuses a read-only remount while a process holds files open for writing (EBUSY), and
an ext4 forced read-only stays so until it is unmounted, so that disk comes back with a restart: the
server is stopped, the file system mounted again, and the restarted server finishes every job.
Recovery *without* a restart, once writes succeed again, is shown with EROFS raised at the store
and job-table layer (the second test; also the only one without root)."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import time
from pathlib import Path

import pytest
from live_server import Live, settings, start_server
from testdata import EXAMPLES

from ingest.job_spool import PayloadSpool
from ontology.backends.oxigraph import OxigraphStore

ROOT_USER = os.geteuid() == 0


def _doc(demo_id: str) -> bytes:
    doc = json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())
    doc["demo_id"] = demo_id
    return json.dumps(doc).encode()


def _wait_for(check, what: str, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while not check():
        assert time.monotonic() < deadline, what
        time.sleep(0.2)


def _post(c, live: Live, demo_id: str, wait: bool = False):
    return c.post("/demonstrations", params={"wait": "true"} if wait else {}, content=_doc(demo_id),
                  headers={**live.auth, "content-type": "application/json"})


def _writes_refused(c, live: Live) -> None:
    """Every write answers 507 with Retry-After and says read-only; nothing changes."""
    before = c.get("/demonstrations").json()
    r = _post(c, live, "while-read-only")
    assert r.status_code == 507 and r.headers["retry-after"], r.text
    assert "read-only" in r.json()["error"], r.text
    r = c.delete("/demonstrations/before", headers=live.auth)
    assert r.status_code == 507 and r.headers["retry-after"], r.text
    assert c.get("/demonstrations").json() == before


class _Ext4:
    """An ext4 image on a loop device, mounted at ``root``."""

    def __init__(self, tmp: Path):
        self.image = tmp / "disk.img"
        self.root = tmp / "disk"
        self.root.mkdir()
        with open(self.image, "wb") as f:
            f.truncate(128 * 2**20)
        subprocess.run(["mkfs.ext4", "-q", "-F", "-O", "^has_journal", str(self.image)], check=True)
        self.mount()

    def mount(self) -> None:
        subprocess.run(["mount", "-o", "loop,errors=remount-ro", str(self.image), str(self.root)], check=True)

    def force_read_only(self) -> None:
        dev = subprocess.run(["findmnt", "-n", "-o", "SOURCE", str(self.root)], check=True, capture_output=True,
                             text=True).stdout.strip()
        with open(f"/sys/fs/ext4/{os.path.basename(dev)}/trigger_fs_error", "w") as f:
            f.write("taskkb test: the data directory goes read-only\n")
        with pytest.raises(OSError) as err:
            (self.root / "probe").write_bytes(b"x")
        assert err.value.errno == errno.EROFS

    def remount(self) -> None:
        r = subprocess.run(["umount", str(self.root)], check=False, capture_output=True, text=True)
        assert r.returncode == 0, f"the stopped server still holds files on the disk: {r.stderr}"
        subprocess.run(["e2fsck", "-p", "-f", str(self.image)], check=False, capture_output=True)
        self.mount()

    def umount(self) -> None:
        if subprocess.run(["umount", str(self.root)], check=False, capture_output=True).returncode:
            subprocess.run(["umount", "-l", str(self.root)], check=False, capture_output=True)


@pytest.mark.skipif(not ROOT_USER and not os.environ.get("CI"), reason="a loop-mounted file system needs root (CI runs as root)")
def test_a_data_directory_the_kernel_makes_read_only_loses_nothing(tmp_path: Path):
    disk = _Ext4(tmp_path)
    try:
        data = disk.root / "data"
        data.mkdir()
        live = start_server(settings(store=None, data_dir=str(data)))
        try:
            with live.client() as c:
                assert _post(c, live, "before", wait=True).status_code == 201
                live.app.state.runtime.workers.stop()  # uploads are accepted and wait in the queue
                queued = [_post(c, live, f"queued-{i}") for i in range(2)]
                assert all(r.status_code == 202 for r in queued), [r.text for r in queued]
                jobs = [r.json()["job"] for r in queued]
                disk.force_read_only()
                health = c.get("/health")
                assert health.status_code == 503 and health.json()["status"] == "degraded", health.text
                assert "read-only" in health.json()["reason"], health.text
                _writes_refused(c, live)
                live.app.state.runtime.workers.start()  # the writer comes to the queued jobs on a read-only disk
                _wait_for(lambda: live.app.state.runtime.workers.degraded is not None, "the writer never hit the disk")
                for _ in range(10):
                    for job in jobs:
                        assert c.get(f"/jobs/{job}").json()["state"] in ("queued", "running")
                    time.sleep(0.2)
                assert "read-only" in c.get("/health").json()["reason"]
        finally:
            live.stop()
        disk.remount()
        live = start_server(settings(store=None, data_dir=str(data)))
        try:
            with live.client() as c:
                for job in jobs:
                    _wait_for(lambda job=job: c.get(f"/jobs/{job}").json()["state"] == "done", f"job {job} never finished")
                assert c.get("/health").json()["jobs"].get("failed", 0) == 0
                assert _post(c, live, "after", wait=True).status_code == 201
        finally:
            live.stop()
    finally:
        disk.umount()


def test_read_only_then_writable_again_recovers_without_restart(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    data = tmp_path / "data"
    data.mkdir()
    live = start_server(settings(store=None, data_dir=str(data)))
    try:
        with live.client() as c:
            assert _post(c, live, "before", wait=True).status_code == 201
            live.app.state.runtime.workers.stop()  # an upload accepted now waits in the queue
            r = _post(c, live, "queued")
            assert r.status_code == 202, r.text
            job = r.json()["job"]

            def read_only(*_a: object, **_k: object) -> None:
                raise OSError(errno.EROFS, "Read-only file system")

            monkeypatch.setattr(OxigraphStore, "update", read_only)
            monkeypatch.setattr(PayloadSpool, "put", read_only)
            monkeypatch.setattr("ontology.settings.DataDir.write_probe",
                                lambda _self, size=0: "the data directory is read-only")
            _writes_refused(c, live)
            live.app.state.runtime.workers.start()
            _wait_for(lambda: live.app.state.runtime.workers.degraded is not None, "the writer never hit the disk")
            assert c.get(f"/jobs/{job}").json()["state"] in ("queued", "running")
            health = c.get("/health")
            assert health.status_code == 503 and "read-only" in health.json()["reason"], health.text
            monkeypatch.undo()  # writable again: no restart
            _wait_for(lambda: c.get(f"/jobs/{job}").json()["state"] == "done", "the queued job never finished")
            assert _post(c, live, "after", wait=True).status_code == 201
            _wait_for(lambda: c.get("/health").status_code == 200, "/health stayed degraded")
            assert c.get("/health").json()["jobs"].get("failed", 0) == 0
    finally:
        live.stop()
