"""Scale-out: 2 API processes (``taskkb serve --no-ingest``), 2 worker processes (``taskkb worker``),
one Oxigraph server (``oxigraph+http://``) and one PostgreSQL queue, all real processes. The task's
parser settings are put through one API; uploads go to either API; one worker is ``kill -9``-ed while
it holds jobs; every accepted demonstration is then stored exactly once, parsed with the task's
settings (read from the store by the workers), both APIs answer what a single-process embedded server
answers, and a re-parse through the other API finds every recording the workers kept."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import psycopg
import pytest
from answers import TASK, answers, same, upload_all
from live_server import TOKEN, free_port, settings, start_server

from ingest.parser.simulate import simulate

# The checkout's own code (python -m from the repository root), not whatever the venv's console script points at.
ROOT = Path(__file__).resolve().parents[2]
TASKKB = [sys.executable, "-m", "app.cli"]
N_DEMOS = 10
PARSER = {"settings": {"contact_max": 0.13}}  # the task's own parser settings (PUT /tasks/{task}/parser)


@dataclass
class Proc:
    """A taskkb process; ``url`` for an API process."""

    popen: subprocess.Popen[bytes]
    url: str = ""
    owner: str = ""
    log: list[str] = field(default_factory=list)

    @property
    def auth(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {TOKEN}"}

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=60.0)

    def stop(self) -> None:
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(30)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("TASKKB_")}
    env.update({"TASKKB_LOG_REQUESTS": "false", "TASKKB_QUEUE_LEASE": "3", **extra})
    return env


def _api(store: str, queue: str, data: Path) -> Proc:
    port = free_port()
    p = subprocess.Popen([*TASKKB, "serve", "--no-ingest", "--port", str(port), "--store", store, "--queue", queue,
                          "--data", str(data), "--token", TOKEN], env=_env(), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, cwd=ROOT)
    proc = Proc(p, url=f"http://127.0.0.1:{port}")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert p.poll() is None, p.stderr.read().decode() if p.stderr else ""
        try:
            if httpx.get(f"{proc.url}/health", timeout=2).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.2)
    raise RuntimeError("API process did not come up")


def _worker(store: str, queue: str, data: Path) -> Proc:
    p = subprocess.Popen([*TASKKB, "worker", "--store", store, "--queue", queue, "--data", str(data),
                          "--processes", "1"], env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         cwd=ROOT)
    assert p.stderr is not None
    line = p.stderr.readline().decode()
    while "ready" not in line:
        assert line, "worker exited before it was ready"
        line = p.stderr.readline().decode()
    return Proc(p, owner=line.split("claims as ")[1].rstrip(")\n"))


@pytest.fixture(scope="module")
def uploads() -> list[bytes]:
    """tracks/1 recordings (the parser runs in the workers), each a demonstration of its own."""
    return [json.dumps(simulate(seed, legs=2, demo_id=f"cluster-{seed:02d}")[0]).encode() for seed in range(N_DEMOS)]


@pytest.mark.slow
def test_cluster_exactly_once_after_a_worker_is_killed(tmp_path: Path, oxigraph_server, postgres_server,
                                                        uploads: list[bytes]) -> None:
    from ontology.backends.profiles import open_remote

    store = f"oxigraph+{oxigraph_server.url}"
    open_remote(store).update("DROP ALL")
    dsn = postgres_server.dsn
    with psycopg.connect(dsn, autocommit=True) as db:
        db.execute("DROP TABLE IF EXISTS taskkb_jobs, taskkb_payloads, taskkb_demos, taskkb_version")
    data = tmp_path / "shared"  # the trajectory arrays every process reads and writes
    procs: list[Proc] = []
    try:
        apis = [_api(store, dsn, data), _api(store, dsn, data)]
        procs += apis
        workers = [_worker(store, dsn, data), _worker(store, dsn, data)]
        procs += workers
        # the task's parser settings, put through one API process, are the workers' (kept in the store)
        with apis[1].client() as c:
            assert c.put(f"/tasks/{TASK}/parser", json=PARSER, headers=apis[1].auth).status_code == 200
        t0 = time.monotonic()
        accepted = []
        for k, body in enumerate(uploads):
            with apis[k % 2].client() as c:
                r = c.post("/demonstrations", content=body, headers={**apis[k % 2].auth, "content-type": "application/json"})
            assert r.status_code == 202, r.text
            accepted.append(r.json()["job"])
        # kill -9 the first worker while it holds jobs (claimed, parsing or writing)
        victim = workers[0]
        with psycopg.connect(dsn, autocommit=True) as db:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                held = db.execute("SELECT COUNT(*) FROM taskkb_jobs WHERE owner=%s AND state='running'",
                                  (victim.owner,)).fetchone()
                if held and held[0] > 0:
                    break
                time.sleep(0.05)
            else:
                pytest.fail("the first worker never held a job")
            os.kill(victim.popen.pid, signal.SIGKILL)
            victim.popen.wait()
            deadline = time.monotonic() + 600
            while time.monotonic() < deadline:
                pending = db.execute("SELECT COUNT(*) FROM taskkb_jobs WHERE state IN ('queued','running')").fetchone()
                if pending and pending[0] == 0:
                    break
                time.sleep(0.2)
            rows = db.execute("SELECT job, state, completions, attempts, error FROM taskkb_jobs").fetchall()
        elapsed = time.monotonic() - t0
        print(f"\ncluster: {len(uploads)} tracks/1 demonstrations in {elapsed:.1f} s with one worker killed "
              f"({len(uploads) / elapsed:.2f} demos/s)")
        by_job = {r[0]: r for r in rows}
        assert sorted(by_job) == sorted(accepted)
        for job in accepted:
            _, state, completions, _, error = by_job[job]
            assert (state, completions) == ("done", 1), (job, state, completions, error)
        assert any(r[3] >= 2 for r in rows), "no job was taken again after the kill"
        # every accepted demonstration stored exactly once
        counted = open_remote(store).query(
            "PREFIX tkb: <https://taskkb.org/ont/taskkb#> SELECT ?id (COUNT(DISTINCT ?g) AS ?n) WHERE { "
            "GRAPH ?g { ?d a tkb:Demonstration ; tkb:name ?id } } GROUP BY ?id").rows
        assert sorted((str(r["id"]), int(r["n"])) for r in counted) == [(f"cluster-{s:02d}", 1) for s in range(N_DEMOS)]
        # ... and every demonstration was parsed with them, by whichever worker took it
        settings_used = open_remote(store).query(
            "PREFIX prov: <http://www.w3.org/ns/prov#> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> "
            "SELECT ?value WHERE { GRAPH ?g { ?d prov:wasGeneratedBy/prov:used ?e . "
            "?e rdfs:label \"parser settings\" ; prov:value ?value } }").rows
        assert len(settings_used) == N_DEMOS
        assert all(json.loads(str(r["value"]))["contact_max"] == PARSER["settings"]["contact_max"] for r in settings_used)
        # both APIs answer what one embedded process answers (given the same settings)
        single = start_server(settings())
        try:
            with single.client() as c:
                assert c.put(f"/tasks/{TASK}/parser", json=PARSER, headers=single.auth).status_code == 200
            upload_all(single, uploads)
            want = answers(single)
        finally:
            single.stop()
        for api in apis:
            got = answers(api)  # type: ignore[arg-type]
            assert sorted(got) == sorted(want)
            for url, value in want.items():
                same(value, got[url], f"{api.url}{url}")
        # a re-parse through the other API process finds every recording the workers kept
        with apis[0].client() as c:
            r = c.post(f"/tasks/{TASK}/reparse", headers=apis[0].auth)
            assert r.status_code == 202, r.text
            out = r.json()
            assert out["not_reparsable"] == [] and len(out["jobs"]) == N_DEMOS, out
            deadline = time.monotonic() + 600
            for j in out["jobs"]:
                while (state := c.get(f"/jobs/{j['job']}").json())["state"] in ("queued", "running"):
                    assert time.monotonic() < deadline, state
                    time.sleep(0.2)
                assert state["state"] == "done" and state["reparse"] is True, state
    finally:
        for p in procs:
            p.stop()
