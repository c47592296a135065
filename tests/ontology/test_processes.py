"""Helper processes end with their parent: SIGKILL a real ``taskkb serve`` (it cannot stop them
itself) and its SPARQL worker and parser processes are gone within seconds, not left with ppid 1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
from testdata import EXAMPLES, ROOT

TOKEN = "test-token-processes"


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _children(pid: int) -> dict[int, str]:
    """pid -> command line of every process whose parent is ``pid``."""
    out = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            if ppid == pid:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    out[int(entry)] = f.read().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has ended
    except OSError:
        return False


def test_children_end_when_the_server_is_sigkilled(tmp_path: Path) -> None:
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data",
                             str(tmp_path / "data"), "--token", TOKEN, "--parsers", "1"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "TASKKB_LOG_REQUESTS": "false"})
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{url}/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert proc.poll() is None and time.monotonic() < deadline, "the server did not come up"
            time.sleep(0.2)
        doc = json.loads(next(iter(sorted(EXAMPLES.glob("*.truth.json")))).read_text())
        r = httpx.post(f"{url}/demonstrations?wait=true", json=doc, timeout=120,
                       headers={"Authorization": f"Bearer {TOKEN}"})
        assert r.status_code == 201, r.text  # parsed in a parser process
        r = httpx.get(f"{url}/sparql", params={"query": "ASK { ?s ?p ?o }"}, timeout=120)
        assert r.status_code == 200, r.text  # answered by a SPARQL worker process
        children = _children(proc.pid)
        assert sum("spawn_main" in c for c in children.values()) >= 3, children  # 2 SPARQL workers + 1 parser
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
        deadline = time.monotonic() + 5
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert {c: children[c] for c in children if _alive(c)} == {}
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for c in _children(1):  # never leave an orphan of this test behind, even when it failed
            if c in locals().get("children", {}):
                os.kill(c, signal.SIGKILL)
