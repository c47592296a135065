"""Planner lookups under 8 clients against ``/health`` (issue 15's last row: >= 0.5x, p99 <= 10 ms), for
one or more checkouts side by side in one run, once per load generator this machine has.

    .venv/bin/python bench/bench_lookup_clients.py [--demos 20] [--seconds 3] [--clients 8] [--code DIR ...]

``taskkb serve`` in a subprocess per checkout (``--code``, by PYTHONPATH; default this one) on a fresh
on-disk data directory, loaded with ``--demos`` segments/1 demonstrations (``bench_api._demos``), request
logs off. The servers run at once; each measure is taken on each server in turn, round after round
(``--rounds``), so the checkouts see the same machine load. Load generators (``bench_api.CLIENTS``):
``threads`` (8 threads of this process: their one GIL inflates the tail on 2 cores), ``processes`` (one
client process per connection) and ``wrk`` (C, when installed: ``apt-get install wrk``); each line
names its generator. Every generator keeps ``--clients`` keep-alive connections, each sending its next
request when the last is answered.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_api import CLIENTS, _demos, _request, clients_available  # noqa: E402
from bench_sparql_isolation import LOOKUP, ROOT, TOKEN, _free_port, _start  # noqa: E402


def _loaded(tmp: str, code: Path, demos: int) -> tuple[object, int]:
    port = _free_port()
    proc = _start(os.path.join(tmp, "data"), port, code, 0)
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    auth = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}
    for body in _demos(demos):
        status, out = _request(conn, "POST", "/demonstrations", body, auth)
        assert status == 202, out
    while json.loads(_request(conn, "GET", "/health")[1])["queue_depth"]:
        time.sleep(0.2)
    _request(conn, "GET", LOOKUP)  # the answer computed once: what the clients ask is the cached one
    conn.close()
    return proc, port


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--demos", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--code", type=Path, action="append")
    args = ap.parse_args()
    codes = args.code or [ROOT]
    with tempfile.TemporaryDirectory(prefix="bench-lookup-clients-") as tmp:
        servers = {}
        try:
            for k, code in enumerate(codes):
                os.makedirs(os.path.join(tmp, str(k)))
                servers[code] = _loaded(os.path.join(tmp, str(k)), code, args.demos)
            print(f"{args.clients} clients, {args.seconds:g} s each, {args.demos} demonstrations, on-disk store; "
                  f"load generators: {', '.join(clients_available())}")
            for rnd in range(args.rounds):
                for client in clients_available():
                    for code, (_, port) in servers.items():
                        load = CLIENTS[client]
                        health = load(port, args.seconds, args.clients, "/health")
                        lookup = load(port, args.seconds, args.clients, LOOKUP)
                        print(f"round {rnd + 1} {client:9} {code}: /primitives {lookup['rps']:.0f} req/s, p50 "
                              f"{lookup['p50_ms']:.1f} ms, p99 {lookup['p99_ms']:.1f} ms; /health {health['rps']:.0f} "
                              f"req/s: {lookup['rps'] / health['rps']:.2f}x (target >= 0.5x, p99 <= 10 ms); errors "
                              f"{lookup['errors'] + health['errors']}", flush=True)
        finally:
            for proc, _ in servers.values():
                proc.terminate()  # type: ignore[attr-defined]
                proc.wait(30)  # type: ignore[attr-defined]


if __name__ == "__main__":
    main()
