"""The store backends under test: memory, oxigraph on disk (reopened), and a real ``oxigraph serve``
process as the remote SPARQL endpoint (started and stopped here)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from ontology.backends.oxigraph import OxigraphStore
from ontology.backends.remote import RemoteStore
from ontology.store import Store

OXIGRAPH = shutil.which("oxigraph") or str(Path(sys.executable).with_name("oxigraph"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class OxigraphServer:
    """``oxigraph serve --location DIR --bind 127.0.0.1:PORT`` as a child process."""

    def __init__(self, location: Path):
        self.location = location
        self.port = free_port()
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> None:
        self.proc = subprocess.Popen(
            [OXIGRAPH, "serve", "--location", str(self.location), "--bind", f"127.0.0.1:{self.port}"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"oxigraph serve exited: {self.proc.stderr.read().decode() if self.proc.stderr else ''}")
            try:
                with urllib.request.urlopen(f"{self.url}/query?query=ASK%7B%7D", timeout=1):
                    return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("oxigraph serve did not come up")

    def kill(self) -> None:
        if self.proc and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait()

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture(scope="session")
def oxigraph_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[OxigraphServer]:
    server = OxigraphServer(tmp_path_factory.mktemp("oxigraph-serve"))
    server.start()
    yield server
    server.stop()


@dataclass
class Backend:
    name: str
    store: Store
    reopen: Callable[[], Store]  # a fresh handle on the same data (disk: close and reopen)


@pytest.fixture(params=["memory", "oxigraph", "remote"])
def backend(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Backend]:
    kind = request.param
    if kind == "memory":
        s: Store = OxigraphStore(None)
        b = Backend(kind, s, lambda: s)
    elif kind == "oxigraph":
        path = str(tmp_path / "store")
        holder: dict[str, Store] = {"s": OxigraphStore(path)}

        def reopen() -> Store:
            holder["s"].close()
            holder["s"] = OxigraphStore(path)
            b.store = holder["s"]
            return holder["s"]

        b = Backend(kind, holder["s"], reopen)
    else:
        server: OxigraphServer = request.getfixturevalue("oxigraph_server")
        s = RemoteStore.from_url(server.url, env={})
        s.update("DROP ALL")
        b = Backend(kind, s, lambda: RemoteStore.from_url(server.url, env={}))
    yield b
    b.store.close()


@pytest.fixture
def store(backend: Backend) -> Store:
    return backend.store
