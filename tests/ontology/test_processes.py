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
import pytest
from oxiserver import children, free_port
from testdata import EXAMPLES, ROOT

TOKEN = "test-token-processes"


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
        spawned = children(proc.pid)
        assert sum("spawn_main" in c for c in spawned.values()) >= 3, spawned  # 2 SPARQL workers + 1 parser
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
        deadline = time.monotonic() + 5
        while any(_alive(c) for c in spawned) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert {c: spawned[c] for c in spawned if _alive(c)} == {}
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for c in children(1):  # never leave an orphan of this test behind, even when it failed
            if c in locals().get("spawned", {}):
                os.kill(c, signal.SIGKILL)


def _descendants(pid: int) -> dict[int, str]:
    """Every process below ``pid`` (children, their children, ...): pid -> command line."""
    out: dict[int, str] = {}
    todo = [pid]
    while todo:
        found = children(todo.pop())
        out.update(found)
        todo.extend(found)
    return out


def _gone_within(procs: dict[int, str], seconds: float) -> dict[int, str]:
    """Poll until every process of ``procs`` has ended (or ``seconds`` passed); those still alive."""
    deadline = time.monotonic() + seconds
    while any(_alive(c) for c in procs) and time.monotonic() < deadline:
        time.sleep(0.1)
    return {c: procs[c] for c in procs if _alive(c)}


def _kill_leftovers(procs: dict[int, str]) -> None:
    for c in procs:  # never leave an orphan of this test behind, even when it failed
        if _alive(c):
            try:
                os.kill(c, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_a_workers_parser_processes_end_when_it_is_sigkilled(tmp_path: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--data", str(tmp_path / "data"),
                             "--processes", "2"], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    below: dict[int, str] = {}
    try:
        assert proc.stderr is not None
        for line in proc.stderr:
            if "ready" in line:
                break
        else:
            raise AssertionError("the worker exited before it was ready")
        deadline = time.monotonic() + 120  # the parser pool starts its first process at start-up
        while True:
            below = _descendants(proc.pid)
            if any("spawn_main" in c for c in below.values()):
                break
            assert time.monotonic() < deadline, below
            time.sleep(0.1)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
        assert _gone_within(below, 10) == {}
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        _kill_leftovers(below)


@pytest.mark.slow
def test_api_processes_of_serve_workers_end_when_serve_is_sigkilled(tmp_path: Path, oxigraph_server) -> None:
    from ingest.job_owners import owners_dir, queue_in_use

    port = free_port()
    url = f"http://127.0.0.1:{port}"
    data = tmp_path / "data"
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--workers", "2", "--parsers", "1",
                             "--port", str(port), "--store", f"oxigraph+{oxigraph_server.url}", "--data", str(data),
                             "--token", TOKEN], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**{k: v for k, v in os.environ.items() if not k.startswith("TASKKB_")},
                                 "TASKKB_LOG_REQUESTS": "false"})
    below: dict[int, str] = {}
    try:
        deadline = time.monotonic() + 180
        seen: set[int] = set()
        while len(seen) < 2:  # both API processes answer
            try:
                r = httpx.get(f"{url}/health", timeout=5)
                if r.status_code == 200:
                    seen.add(r.json()["process"])
            except httpx.HTTPError:
                pass
            assert proc.poll() is None and time.monotonic() < deadline, "the API processes did not come up"
            time.sleep(0.1)
        doc = json.loads(next(iter(sorted(EXAMPLES.glob("*.truth.json")))).read_text())
        doc["demo_id"] = "orphans-0"
        r = httpx.post(f"{url}/demonstrations?wait=true", json=doc, timeout=120,
                       headers={"Authorization": f"Bearer {TOKEN}"})
        assert r.status_code == 201, r.text
        below = _descendants(proc.pid)
        assert seen <= set(below), (seen, below)  # the API processes are serve's children
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
        assert _gone_within(below, 60) == {}  # API processes (a clean shutdown each), parser and SPARQL processes
        assert not queue_in_use(str(data / "jobs.sqlite"))  # each closed its job queue on the way out
        assert os.listdir(owners_dir(str(data / "jobs.sqlite"))) == []
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        _kill_leftovers(below)


def _mmapped_while_reusing_a_freed_mib() -> int:
    """In a pool process: bytes malloc mmaps for a 1 MiB block held after an earlier 1 MiB block was
    freed (glibc's dynamic threshold then serves it from the heap)."""
    import ctypes

    from ontology.processes import _libc, _MallInfo2

    libc = _libc()
    assert libc is not None
    libc.mallinfo2.restype = _MallInfo2
    libc.malloc.restype = ctypes.c_void_p
    libc.free.argtypes = [ctypes.c_void_p]
    libc.free(libc.malloc(2**20))
    before = int(libc.mallinfo2().hblkhd)
    held = libc.malloc(2**20)
    mapped = int(libc.mallinfo2().hblkhd) - before
    libc.free(held)
    return mapped


def _free_heap_after_trim() -> tuple[int, int, bool]:
    """In a pool process: free heap bytes after freeing ~64 MiB of small blocks, and after a trim."""
    import ctypes

    from ontology.processes import _libc, _MallInfo2, trim_freed_memory

    libc = _libc()
    assert libc is not None
    libc.mallinfo2.restype = _MallInfo2
    libc.malloc.restype = ctypes.c_void_p
    libc.free.argtypes = [ctypes.c_void_p]
    blocks = [libc.malloc(4096) for _ in range(16384)]
    keep = libc.malloc(64)  # above them: the heap's top cannot shrink by itself
    for b in blocks:
        libc.free(b)
    before = int(libc.mallinfo2().fordblks)
    trimmed = trim_freed_memory()
    after = int(libc.mallinfo2().fordblks)
    libc.free(keep)
    return before, after, trimmed


def test_parser_processes_keep_mallocs_dynamic_thresholds_and_trim_after_a_job() -> None:
    """A parse makes numpy temporaries of a few MiB by the hundred: in a parser process a freed MiB
    is reused from the heap (no fresh mmap per temporary), unlike the other helper processes, whose
    thresholds are fixed at 128 KiB so every freed block goes back at once; a parser process gives
    what its job freed back by ``trim_freed_memory`` instead."""
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from ontology.processes import helper_process_start, writer_helper_start

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=ctx, initializer=writer_helper_start, initargs=(os.getpid(),)) as pool:
        assert pool.submit(_mmapped_while_reusing_a_freed_mib).result(60) == 0
        before, after, trimmed = pool.submit(_free_heap_after_trim).result(60)
        assert before > 32 * 2**20 and trimmed and after < before
    with ProcessPoolExecutor(1, mp_context=ctx, initializer=helper_process_start, initargs=(os.getpid(),)) as pool:
        assert pool.submit(_mmapped_while_reusing_a_freed_mib).result(60) >= 2**20
