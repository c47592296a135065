"""Crash atomicity: SIGKILL during a big multi-graph write leaves the old state or the new, never half.

Embedded: a writer subprocess replacing three graphs in a loop is killed; the store is reopened.
Remote: the ``oxigraph serve`` process is killed while it applies such an update, then restarted on
the same directory. (The in-memory backend has nothing to reopen.)
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
from oxiserver import OxigraphServer
from testdata import ROOT

from ontology.backends.oxigraph import OxigraphStore
from ontology.backends.remote import RemoteStore
from ontology.store import Store, StoreError

N = 20_000  # triples per graph
GRAPHS = [f"https://taskkb.org/data/demo/crash{i}" for i in range(3)]

BUILD = textwrap.dedent(f"""
    from rdflib import Graph, Literal, URIRef
    def version(tag):
        out = {{}}
        for gi, g in enumerate({GRAPHS!r}):
            data = Graph()
            for k in range({N}):
                data.add((URIRef(f"{{g}}#o{{k}}"), URIRef("https://taskkb.org/ont/taskkb#name"), Literal(tag)))
            out[g] = data
        return out
""")


def check_old_or_new(store: Store) -> str:
    """Every graph complete and all carrying the same version tag; returns the tag."""
    tags = set()
    for g in GRAPHS:
        res = store.query("SELECT ?tag (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?tag } } GROUP BY ?tag",
                          {"g": __import__("rdflib").URIRef(g)})
        counts = {str(r["tag"]): int(r["n"]) for r in res.rows}
        assert len(counts) == 1 and list(counts.values()) == [N], (g, counts)
        tags |= set(counts)
    assert len(tags) == 1, tags
    return tags.pop()


@pytest.mark.slow
def test_embedded_writer_killed_mid_write(tmp_path: Path) -> None:
    path = tmp_path / "store"
    code = BUILD + textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from ontology.backends.oxigraph import OxigraphStore
        versions = [version("A"), version("B")]
        s = OxigraphStore({str(path)!r})
        s.put_graphs(versions[0])
        print("ready", flush=True)
        i = 1
        while True:
            s.put_graphs(versions[i % 2])
            i += 1
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    assert p.stdout is not None and p.stdout.readline().strip() == b"ready"
    time.sleep(2.5)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    store = OxigraphStore(str(path))
    assert check_old_or_new(store) in ("A", "B")
    store.close()


@pytest.mark.slow
def test_remote_server_killed_mid_update(tmp_path: Path) -> None:
    ns: dict[str, object] = {}
    exec(BUILD, ns)  # noqa: S102 - the same data builder as the subprocess test
    versions = [ns["version"]("A"), ns["version"]("B")]  # type: ignore[operator]
    server = OxigraphServer(tmp_path / "served")
    server.start()
    try:
        store = RemoteStore.from_url(server.url)
        store.put_graphs(versions[0])
        errors: list[Exception] = []

        def writer() -> None:
            i = 1
            while True:
                try:
                    store.put_graphs(versions[i % 2])
                except StoreError as exc:
                    errors.append(exc)
                    return
                i += 1

        t = threading.Thread(target=writer, daemon=True)
        t.start()
        time.sleep(2.5)
        server.kill()
        t.join(timeout=60)
        assert errors, "the writer should have seen the server die"
        restarted = OxigraphServer(server.location)
        restarted.start()
        try:
            assert check_old_or_new(RemoteStore.from_url(restarted.url)) in ("A", "B")
        finally:
            restarted.stop()
    finally:
        server.stop()
