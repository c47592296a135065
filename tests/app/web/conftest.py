"""Fixtures of the browser tests: a real server with the bundled LACK demonstrations, headless
Chromium (Debian's ``chromium``, driven by Playwright), and a context that lets requests reach our
server only. Screenshots and load times go to ``out/console/`` (gitignored)."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from live_server import Live, settings, start_server
from testdata import ROOT

CHROMIUM = os.environ.get("TASKKB_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
ARTEFACTS = ROOT / "out" / "console"
VIEWPORT = {"width": 1280, "height": 800}
# The browser's time zone: not UTC, and with a half-hour offset, so a page that shows the API's UTC
# times as they come (or converts by whole hours) is caught. Kolkata keeps no daylight saving time.
TIMEZONE, TIMEZONE_OFFSET_MIN = "Asia/Kolkata", 330


def _missing(why: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"{why} (CI installs it: .ci/run)")
    pytest.skip(f"{why}: `apt-get install -y chromium` and `make install` run these tests")


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    if not (os.path.exists(CHROMIUM) or shutil.which(CHROMIUM)):
        _missing(f"no Chromium at {CHROMIUM}")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("Playwright for Python is not installed")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="session")
def console_server() -> Iterator[Live]:
    """A real server that loaded the bundled LACK demonstrations (tracks: with trajectories)."""
    live = start_server(settings(load_bundled=True, worker_processes=1))
    yield live
    live.stop()


@pytest.fixture(scope="session")
def timezone_offset_min() -> int:
    """Minutes the browser's time zone (``TIMEZONE``) is ahead of UTC."""
    return TIMEZONE_OFFSET_MIN


class Outside:
    """The requests a page tried to send anywhere but our server (each one blocked)."""

    def __init__(self) -> None:
        self.urls: list[str] = []


@pytest.fixture
def context(browser, console_server: Live) -> Iterator[tuple[object, Outside]]:
    """A fresh browser context whose network reaches our server only: anything else is aborted and
    recorded (the pages must work offline)."""
    ctx = browser.new_context(viewport=VIEWPORT, accept_downloads=True, timezone_id=TIMEZONE)
    outside = Outside()
    ours = console_server.url

    def gate(route) -> None:  # noqa: ANN001 - playwright Route
        url = route.request.url
        if url.startswith(ours + "/") or url == ours or url.startswith(("data:", "blob:" + ours)):
            route.continue_()
        else:
            outside.urls.append(url)
            route.abort()

    ctx.route("**/*", gate)
    yield ctx, outside
    ctx.close()


class Timings:
    def __init__(self) -> None:
        self.ms: dict[str, float] = {}


@pytest.fixture(scope="session")
def timings() -> Iterator[Timings]:
    """Time to each page's content (ms since navigation start), written to out/console/timings.json."""
    t = Timings()
    yield t
    if t.ms:
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        (ARTEFACTS / "timings.json").write_text(json.dumps(t.ms, indent=1, sort_keys=True) + "\n")
        print("\ntime to content (ms): " + ", ".join(f"{k} {v:.0f}" for k, v in sorted(t.ms.items())))


def shot(page, name: str) -> Path:  # noqa: ANN001 - playwright Page
    """A full-page screenshot in out/console/."""
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTEFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


@pytest.fixture
def artefact():  # noqa: ANN201 - the shot function
    """``shot(page, name)``: save a screenshot of the page to out/console/."""
    return shot

