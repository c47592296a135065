"""`taskkb serve` as a user runs it: a real process, a generated token that survives a restart and is
printed only when generated, durable by default (./data), no empty token, no silent memory store."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import httpx
from live_server import free_port
from oxiserver import children, stop_process
from testdata import ROOT


def _serve(data: Path | None, port: int, cwd: Path = ROOT) -> tuple[subprocess.Popen, str]:
    where = ["--data", str(data)] if data is not None else []
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), *where],
                            cwd=cwd, stderr=subprocess.PIPE, text=True)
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
        stop_process(proc, 60)
    proc, second = _serve(data, port)
    try:
        assert second == "", "the kept token was printed again"
        url = f"http://127.0.0.1:{port}/demonstrations/nope"
        assert httpx.delete(url, headers={"Authorization": f"Bearer {first}"}).status_code == 404
    finally:
        stop_process(proc, 60)


def test_serve_without_data_keeps_everything_in_dot_data(tmp_path: Path) -> None:
    port = free_port()
    proc, token = _serve(None, port, cwd=tmp_path)
    try:
        r = httpx.put(f"http://127.0.0.1:{port}/rdf-graphs", params={"graph": "http://x/g"},
                      content=b"<http://x/s> <http://x/p> 1 .",
                      headers={"Authorization": f"Bearer {token}", "content-type": "text/turtle"})
        assert r.status_code == 201, r.text
    finally:
        stop_process(proc, 60)
    assert (tmp_path / "data" / "store").is_dir() and (tmp_path / "data" / "jobs.sqlite").is_file()
    proc, _ = _serve(None, port, cwd=tmp_path)
    try:
        r = httpx.get(f"http://127.0.0.1:{port}/sparql", params={"query": "ASK { GRAPH <http://x/g> { ?s ?p 1 } }"})
        assert r.json()["boolean"] is True  # it survived the restart
    finally:
        stop_process(proc, 60)


def test_a_memory_server_leaves_no_directory_behind(tmp_path: Path) -> None:
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--memory"],
                            cwd=tmp_path, stderr=subprocess.DEVNULL, env={**os.environ, "TMPDIR": str(scratch)})
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"http://127.0.0.1:{port}/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                assert time.monotonic() < deadline, "the server did not come up"
                time.sleep(0.2)
        assert len(list(scratch.iterdir())) == 1  # its job directory
    finally:
        stop_process(proc, 60)
    assert list(scratch.iterdir()) == []
    assert not (tmp_path / "data").exists()


def test_bad_starts_exit_2_and_say_why(tmp_path: Path) -> None:
    for flags, says in ((["--token", ""], "token must be non-empty"), (["--store", "memory"], "--memory")):
        r = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--port", str(free_port()), *flags],
                           cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and says in r.stderr, (flags, r.stderr)


def test_a_damaged_store_manifest_stops_the_start_and_says_what_to_do(tmp_path: Path) -> None:
    from ontology.backends.oxigraph import OxigraphStore

    (tmp_path / "data").mkdir()
    store = OxigraphStore(str(tmp_path / "data" / "store"))
    store.update("INSERT DATA { GRAPH <http://ex.org/g> { <http://ex.org/s> <http://ex.org/p> 'o' } }")
    store.close()
    manifest = next((tmp_path / "data" / "store").glob("MANIFEST-*"))
    raw = bytearray(manifest.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    manifest.write_bytes(bytes(raw))
    r = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--port", str(free_port()), "--data",
                        str(tmp_path / "data")], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "the store's files are damaged" in r.stderr and "restore" in r.stderr and "MANIFEST" in r.stderr, r.stderr


def _assert_closed_cleanly(db: Path, done: int) -> None:
    """What a clean stop of a process on the job database at ``db`` leaves: the log checkpointed into
    the file (empty although another connection, the test's, is still open: only an explicit
    checkpoint empties it then), the process's claim lock given up and nothing left running."""
    import sqlite3

    from ingest.job_owners import owners_dir

    wal = Path(f"{db}-wal")
    assert not wal.exists() or wal.stat().st_size == 0, "the write-ahead log was not checkpointed at shutdown"
    assert not os.path.isdir(owners_dir(str(db))) or os.listdir(owners_dir(str(db))) == [], \
        "the queue was not closed (its owner lock file is left)"
    con = sqlite3.connect(f"file:{db}?immutable=1", uri=True)  # the file alone, no log
    try:
        assert con.execute("SELECT COUNT(*) FROM jobs WHERE state='done'").fetchone()[0] == done
        assert con.execute("SELECT COUNT(*) FROM jobs WHERE state='running'").fetchone()[0] == 0
        assert con.execute("PRAGMA quick_check").fetchone()[0] == "ok"
    finally:
        con.close()


def _watching(db: Path):  # noqa: ANN202 - a sqlite3.Connection
    """An idle connection to the job database, as another process sharing the queue holds one: the
    stopping process's close is then not the last one, so SQLite does not checkpoint on its own."""
    import sqlite3

    con = sqlite3.connect(db, isolation_level=None)
    con.execute("SELECT COUNT(*) FROM jobs").fetchall()  # no transaction left open
    return con


def test_sigterm_leaves_a_checkpointed_self_contained_job_database(tmp_path: Path) -> None:
    import json
    import signal

    from testdata import EXAMPLES

    data = tmp_path / "data"
    port = free_port()
    proc, token = _serve(data, port)
    watcher = None
    try:
        doc = json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())
        for i in range(3):
            doc["demo_id"] = f"sigterm-{i}"
            r = httpx.post(f"http://127.0.0.1:{port}/demonstrations", params={"wait": "true"}, timeout=60,
                           content=json.dumps(doc), headers={"Authorization": f"Bearer {token}",
                                                            "content-type": "application/json"})
            assert r.status_code == 201, r.text
        assert (data / "jobs.sqlite-wal").stat().st_size > 0  # the jobs are in the log, not yet in the file
        watcher = _watching(data / "jobs.sqlite")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) in (0, -signal.SIGTERM)  # uvicorn re-raises the signal once it has shut down
        _assert_closed_cleanly(data / "jobs.sqlite", done=3)
    finally:
        if watcher is not None:
            watcher.close()
        if proc.poll() is None:
            proc.kill()


def test_sigterm_of_a_worker_leaves_a_checkpointed_job_database(tmp_path: Path) -> None:
    import json
    import signal

    from testdata import EXAMPLES

    from ingest.jobs import JobQueue

    data = tmp_path / "data"
    q = JobQueue(str(data / "jobs.sqlite"))  # the API's side of the queue, open throughout
    doc = json.loads(next(EXAMPLES.glob("*.truth.json")).read_text())
    jobs = []
    for i in range(3):
        doc["demo_id"] = f"worker-sigterm-{i}"
        jobs.append(q.submit(json.dumps(doc).encode()).job)
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--data", str(data), "--processes", "0"],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while any(q.get(j).state != "done" for j in jobs):  # type: ignore[union-attr]
            assert proc.poll() is None and time.monotonic() < deadline, [q.get(j) for j in jobs]
            time.sleep(0.1)
        assert (data / "jobs.sqlite-wal").stat().st_size > 0
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 0
        _assert_closed_cleanly(data / "jobs.sqlite", done=3)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        q.close()


def _mapped(pid: int, package: str) -> bool:
    """Whether the process has loaded a compiled module of ``package`` (its ``/proc/PID/maps``)."""
    return f"/site-packages/{package}/" in Path(f"/proc/{pid}/maps").read_text()


def test_serve_runs_the_http_parser_and_event_loop_it_is_given(tmp_path: Path, monkeypatch) -> None:
    """By default uvicorn's C parser (httptools) and libuv loop (uvloop), less of the web process's CPU
    per cached lookup; ``TASKKB_HTTP_PARSER=h11`` / ``TASKKB_EVENT_LOOP=asyncio`` the pure-Python
    ones; an unknown value stops the start with exit code 2, naming the setting."""
    for env, compiled in (({}, True), ({"TASKKB_HTTP_PARSER": "h11", "TASKKB_EVENT_LOOP": "asyncio"}, False)):
        for name, value in env.items():
            monkeypatch.setenv(name, value)
        port = free_port()
        proc, _ = _serve(tmp_path / f"data-{compiled}", port)
        try:
            assert httpx.get(f"http://127.0.0.1:{port}/tasks").status_code == 200
            assert _mapped(proc.pid, "httptools") is compiled and _mapped(proc.pid, "uvloop") is compiled, env
        finally:
            stop_process(proc, 60)
    r = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--port", str(free_port()), "--memory"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "TASKKB_HTTP_PARSER": "fast", "TASKKB_EVENT_LOOP": "asyncio"})
    assert r.returncode == 2 and "http_parser" in r.stderr.lower(), r.stderr


def _nice(stat: Path) -> int:
    return int(stat.read_text().rsplit(")", 1)[1].split()[16])  # field 19 of proc(5)'s stat


def _niceness(pid: int) -> dict[str, set[int]]:
    """The niceness of the server's threads and of its child processes, by their names in the OS
    (``main`` for the server's main thread)."""
    found: dict[str, set[int]] = {}

    def note(name: str, stat: Path) -> None:
        found.setdefault(name, set()).add(_nice(stat))

    for task in Path(f"/proc/{pid}/task").iterdir():
        note("main" if task.name == str(pid) else (task / "comm").read_text().strip(), task / "stat")
    for child in children(pid):
        try:
            note(Path(f"/proc/{child}/comm").read_text().strip(), Path(f"/proc/{child}/stat"))
        except OSError:
            pass  # a process that ended while we looked
    return found


def test_ingest_and_researcher_queries_give_way_to_requests(tmp_path: Path, monkeypatch) -> None:
    """The ingest writer thread (named ``taskkb-writer``), the parser process (``taskkb-parser``),
    the learner process (``taskkb-learner``), the embedded store's flush and compaction threads (``rocksdb:high``, ``rocksdb:low``) and the
    SPARQL worker processes (``taskkb-sparql``) run at niceness 10 by default, the event loop at the
    server's own (0): when a small machine's cores are contended the kernel runs the requests first.
    ``TASKKB_WRITER_NICE=0`` / ``TASKKB_SPARQL_NICE=0`` leave them at 0."""
    roles = ("taskkb-writer", "taskkb-parser", "taskkb-learner", "taskkb-sparql", "rocksdb:low", "rocksdb:high")
    for env, nice in (({}, 10), ({"TASKKB_WRITER_NICE": "0", "TASKKB_SPARQL_NICE": "0"}, 0)):
        for name, value in env.items():
            monkeypatch.setenv(name, value)
        port = free_port()
        proc, _ = _serve(tmp_path / f"data-{nice}", port)
        try:
            deadline = time.monotonic() + 60  # the child processes name and lower themselves once imported
            while not all(r in (found := _niceness(proc.pid)) for r in roles) and time.monotonic() < deadline:
                time.sleep(0.2)
            assert found["main"] == {0}, "run the tests at niceness 0"
            assert {r: found.get(r) for r in roles} == dict.fromkeys(roles, {nice}), found
        finally:
            stop_process(proc, 60)
