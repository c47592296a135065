"""`taskkb serve --workers N`: N API processes on one port sharing one remote store, one job queue (the
SQLite file of the shared --data) and one recordings directory. Real processes: uploads land on either
process, a task's parser settings PUT through one are used by every process's ingest (they live in the
store), both processes answer alike, and a re-parse through either finds every kept recording. With the
embedded or an in-memory store, more than one API process is refused (exit 2) with the way out."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from answers import TASK, answers, same
from live_server import TOKEN, free_port
from oxiserver import stop_process
from testdata import ROOT

from ingest.parser.simulate import simulate

AUTH = {"Authorization": f"Bearer {TOKEN}"}
N_DEMOS = 4


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)


def test_several_api_processes_on_the_embedded_store_are_refused(tmp_path: Path) -> None:
    out = _run("serve", "--workers", "2", "--data", str(tmp_path / "data"), "--port", str(free_port()))
    assert out.returncode == 2, out.stderr
    assert "embedded store (RocksDB) opens in one process only" in out.stderr
    assert "--store oxigraph+http://" in out.stderr and "--parsers 2" in out.stderr  # the ways out
    assert not (tmp_path / "data" / "store").exists()  # nothing opened
    out = _run("serve", "--workers", "2", "--memory", "--port", str(free_port()))
    assert out.returncode == 2 and "in memory is each process's own" in out.stderr, out.stderr


class _Pinned:
    """One keep-alive connection, so every request of :func:`answers` reaches the same API process."""

    def __init__(self, client: httpx.Client):
        self._c = client

    def client(self) -> contextlib.AbstractContextManager[httpx.Client]:
        return contextlib.nullcontext(self._c)  # closed by _by_process, not by answers()


def _by_process(url: str, want: int, ask) -> dict[int, object]:  # noqa: ANN001 - ask(client) -> answer
    """``ask`` answered by each of ``want`` processes (bounded: a fresh connection per try)."""
    got: dict[int, object] = {}
    for _ in range(200):
        c = httpx.Client(base_url=url, timeout=60.0)
        pid = c.get("/health").json()["process"]
        if pid not in got:
            got[pid] = ask(c)
        c.close()
        if len(got) == want:
            return got
    raise AssertionError(f"only processes {sorted(got)} answered")


@pytest.mark.slow
def test_two_api_processes_share_store_queue_settings_and_recordings(tmp_path: Path, oxigraph_server) -> None:
    from ontology.backends.profiles import open_remote

    store = f"oxigraph+{oxigraph_server.url}"
    open_remote(store).update("DROP ALL")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("TASKKB_")}
    env["TASKKB_LOG_REQUESTS"] = "false"
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--workers", "2", "--parsers", "0",
                             "--port", str(port), "--store", store, "--data", str(tmp_path / "data"),
                             "--token", TOKEN], cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while True:
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert time.monotonic() < deadline, "taskkb serve --workers 2 did not come up"
            try:
                if httpx.get(f"{url}/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.2)
        # settings PUT through one process are every process's (the store's settings graph)
        body = {"settings": {"contact_max": 0.13}}
        assert httpx.put(f"{url}/tasks/{TASK}/parser", json=body, headers=AUTH, timeout=60).status_code == 200
        seen = _by_process(url, 2, lambda c: c.get(f"/tasks/{TASK}/parser").json())
        for got in seen.values():
            assert got["custom"] is True and got["settings"]["contact_max"] == 0.13, got  # type: ignore[index]
        # each process caches its answer for an empty store: the writes of the other must replace it
        assert all(v == [] for v in _by_process(url, 2, lambda c: c.get("/tasks").json()).values())
        # uploads through the one port, each on a connection of its own (either process takes it)
        takers, jobs = set(), []
        for seed in range(N_DEMOS):
            tracks = simulate(seed, legs=2, demo_id=f"workers-{seed:02d}")[0]
            with httpx.Client(base_url=url, timeout=60.0) as c:
                takers.add(c.get("/health").json()["process"])
                r = c.post("/demonstrations", content=json.dumps(tracks).encode(),
                           headers={**AUTH, "content-type": "application/json"})
            assert r.status_code == 202, r.text
            jobs.append(r.json()["job"])
        deadline = time.monotonic() + 600
        for job in jobs:
            while (state := httpx.get(f"{url}/jobs/{job}", timeout=60).json())["state"] in ("queued", "running"):
                assert time.monotonic() < deadline, state
                time.sleep(0.2)
            assert state["state"] == "done", state
        # each demonstration stored once, each parsed with the task's settings from the store
        rows = open_remote(store).query(
            "PREFIX tkb: <https://taskkb.org/ont/taskkb#> PREFIX prov: <http://www.w3.org/ns/prov#> "
            "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> SELECT ?id ?g ?value WHERE { GRAPH ?g { "
            "?d a tkb:Demonstration ; tkb:name ?id ; prov:wasGeneratedBy/prov:used ?e . "
            "?e rdfs:label \"parser settings\" ; prov:value ?value } }").rows
        assert sorted(str(r["id"]) for r in rows) == [f"workers-{s:02d}" for s in range(N_DEMOS)]
        assert all(json.loads(str(r["value"]))["contact_max"] == 0.13 for r in rows)
        # both processes answer alike, item by item (their cached empty answers gone: the queue's
        # version changed with the other's writes)
        by_pid = _by_process(url, 2, lambda c: answers(_Pinned(c)))  # type: ignore[arg-type]
        first, second = by_pid.values()
        assert sorted(first) == sorted(second)  # type: ignore[arg-type]
        for key, value in first.items():  # type: ignore[attr-defined]
            same(value, second[key], key)  # type: ignore[index]
        # a re-parse through either process finds every recording, whichever process kept it
        r = httpx.post(f"{url}/tasks/{TASK}/reparse", headers=AUTH, timeout=60)
        assert r.status_code == 202, r.text
        out = r.json()
        assert out["not_reparsable"] == [] and sorted(j["demo_id"] for j in out["jobs"]) == [
            f"workers-{s:02d}" for s in range(N_DEMOS)]
        for j in out["jobs"]:
            while (state := httpx.get(f"{url}/jobs/{j['job']}", timeout=60).json())["state"] in ("queued", "running"):
                assert time.monotonic() < deadline, state
                time.sleep(0.2)
            assert state["state"] == "done" and state["reparse"] is True, state
        print(f"\nserve --workers 2: settings read by {sorted(seen)}, uploads taken by {sorted(takers)}, answers by {sorted(by_pid)}")
    finally:
        stop_process(proc, 60)
