"""`taskkb worker` and `taskkb serve` on a wrong store or queue: exit code 2 and a message naming
what is wrong (no worker that silently writes nowhere)."""

from __future__ import annotations

import subprocess
import sys

from testdata import ROOT


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)


def test_worker_with_a_wrong_graph_store_url_exits_2(tmp_path, oxigraph_server) -> None:
    out = _run("worker", "--data", str(tmp_path), "--store", f"oxigraph+{oxigraph_server.url}/nothing")
    assert out.returncode == 2, out.stderr
    assert "store probe" in out.stderr and "/nothing" in out.stderr


def test_worker_with_an_unknown_queue_exits_2(tmp_path) -> None:
    out = _run("worker", "--data", str(tmp_path), "--store", "memory", "--queue", "redis://127.0.0.1:1")
    assert out.returncode == 2 and "unknown job queue" in out.stderr, out.stderr


def test_serve_with_an_unknown_profile_exits_2(tmp_path) -> None:
    out = _run("serve", "--data", str(tmp_path), "--store", "graphdb+http://127.0.0.1:1", "--no-token")
    assert out.returncode == 2 and "unknown store profile" in out.stderr, out.stderr
