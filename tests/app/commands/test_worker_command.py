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


def test_worker_checks_its_embedded_store_as_serve_does(tmp_path) -> None:
    import os
    import signal

    from ontology.backends.oxigraph import OxigraphStore

    store_dir = tmp_path / "store"
    store = OxigraphStore(str(store_dir))
    rows = " ".join(f"<http://ex.org/s{i}> <http://ex.org/p> \"{'v' * 30} {i}\" ." for i in range(6000))
    store.update(f"INSERT DATA {{ GRAPH <http://ex.org/g> {{ {rows} }} }}")
    store.close()
    OxigraphStore(str(store_dir), check=True).close()  # recorded, as a server's start records them
    name = max((n for n in os.listdir(store_dir) if n.endswith(".sst")), key=lambda n: (store_dir / n).stat().st_size)
    with open(store_dir / name, "r+b") as f:  # a data block flipped
        f.seek((store_dir / name).stat().st_size * 3 // 10)
        chunk = f.read(16)
        f.seek(-16, 1)
        f.write(bytes(b ^ 0xFF for b in chunk))
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--data", str(tmp_path), "--processes", "0"],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line)
            if "taskkb worker: ready" in line:
                break
    finally:
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=60)[1]
    err = "".join(lines) + rest
    assert "taskkb worker: ready" in err, err
    assert f"start-up check: the store is damaged: table file {name} does not read back" in err, err
