"""`taskkb serve` as a user runs it: a real process, a generated token that survives a restart."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import httpx
from live_server import free_port
from testdata import ROOT


def _serve(data: Path, port: int) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data", str(data)],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    token = ""
    for line in proc.stderr:
        found = re.search(r"Bearer (\S+?)`", line)
        token = found.group(1) if found else token
        if "serving on" in line:
            break
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/health", timeout=2).status_code == 200:
                return proc, token
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise AssertionError("the server did not come up")


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(60)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_generated_token_is_kept_across_restarts(tmp_path: Path) -> None:
    data = tmp_path / "data"
    port = free_port()
    proc, first = _serve(data, port)
    try:
        assert first and (data / "token").read_text().strip() == first
        assert (data / "token").stat().st_mode & 0o077 == 0  # readable by the owner only
        url = f"http://127.0.0.1:{port}/demonstrations/nope"
        assert httpx.delete(url).status_code == 401
        assert httpx.delete(url, headers={"Authorization": f"Bearer {first}"}).status_code == 404
    finally:
        _stop(proc)
    proc, second = _serve(data, port)
    try:
        assert second == first
        url = f"http://127.0.0.1:{port}/demonstrations/nope"
        assert httpx.delete(url, headers={"Authorization": f"Bearer {second}"}).status_code == 404
    finally:
        _stop(proc)
