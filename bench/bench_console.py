"""Benchmark of the web console (not a test): time to each page's content in headless Chromium.

    .venv/bin/python bench/bench_console.py [--rounds 5]

A real ``taskkb serve --load-bundled`` (a subprocess on a free port, data in a temporary directory) with the bundled
LACK demonstrations; each page is opened ``--rounds`` times, each time in a fresh browser context
(no cache), at 1280x800. Time to content is the page's own mark (``window.taskkbReady.ms``: since
navigation start, once the view has drawn what its JSON endpoints answered); for /docs and /redoc,
the moment their first operation is drawn. Prints the median and the worst per page.
"""

from __future__ import annotations

import argparse
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
PAGES = [("demonstrations", "/#/", "body[data-ready=demos]"), ("demonstration", "/#/demo/lack-sim-01", "body[data-ready=demo]"),
         ("task", "/#/task/ikea_lack", "body[data-ready=task]"), ("skill library", "/#/skills/ikea_lack", "body[data-ready=skills]"),
         ("sparql", "/#/sparql", "body[data-ready=sparql]"), ("/docs", "/docs", ".swagger-ui .opblock"),
         ("/redoc", "/redoc", ".api-content h2")]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    port = _port()
    base = f"http://127.0.0.1:{port}"
    data = tempfile.mkdtemp(prefix="taskkb-bench-console-")
    server = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data", data, "--load-bundled",
                               "--no-token"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while True:  # up once the bundled demonstrations are in (the lifespan loads them first)
            try:
                if b'"demonstrations":4' in urllib.request.urlopen(f"{base}/tasks", timeout=5).read().replace(b" ", b""):
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise SystemExit("the server did not come up")
            time.sleep(0.5)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=args.chromium, args=ARGS)
            print(f"time to content, ms (median / worst of {args.rounds} cold loads, 1280x800, bundled data)")
            for name, path, selector in PAGES:
                ms = []
                for _ in range(args.rounds):
                    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
                    page = ctx.new_page()
                    page.goto(base + path)
                    page.wait_for_selector(selector, timeout=60_000)
                    ms.append(page.evaluate("window.taskkbReady ? window.taskkbReady.ms : performance.now()"))
                    ctx.close()
                print(f"  {name:15s} {statistics.median(ms):7.0f} / {max(ms):7.0f}")
            browser.close()
    finally:
        server.terminate()
        server.wait(30)
        shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    main()
