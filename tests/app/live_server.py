"""A real uvicorn server on a free port, in a thread, over a fresh store (helpers of the app tests)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import httpx
import uvicorn
from fastapi import FastAPI
from oxiserver import free_port

from app.main import create_app
from ontology.settings import Settings

__all__ = ["TOKEN", "Live", "free_port", "settings", "start_server"]

TOKEN = "test-token-0123456789"


@dataclass
class Live:
    url: str
    app: FastAPI
    server: uvicorn.Server
    thread: threading.Thread

    @property
    def auth(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {TOKEN}"}

    def client(self, **kw: object) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=60.0, **kw)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(30)


def start_server(settings: Settings, health: tuple[int, ...] = (200,)) -> Live:
    """Start ``create_app(settings)`` under uvicorn and wait until /health answers one of ``health``
    (``(200, 503)`` for a server meant to start degraded)."""
    app = create_app(settings)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", access_log=False))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if server.started:
            try:
                if httpx.get(f"{url}/health", timeout=5).status_code in health:
                    return Live(url, app, server, thread)
            except httpx.HTTPError:
                pass
        time.sleep(0.05)
    server.should_exit = True
    raise RuntimeError("the server did not start")


def settings(**kw: object) -> Settings:
    base: dict[str, object] = {"store": "memory", "token": TOKEN, "worker_processes": 0, "log_requests": False}
    base.update(kw)
    return Settings(**base)
