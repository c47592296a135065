"""What the SPARQL isolation tests share: the runaway query, a count of the test graphs, and watching
a runaway while planner lookups are asked (helpers of tests/app/test_sparql_isolation*.py)."""

from __future__ import annotations

import threading
import time

import httpx
from live_server import Live

__all__ = ["RUNAWAY", "UPDATE", "count", "rss_mb", "settled", "watch_runaway"]

# sorts 9 million rows (or more: the server's own graphs) before the first (gigabytes); the worker's limit stops it
RUNAWAY = "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f } ORDER BY ?c ?f"
UPDATE = {"content-type": "application/sparql-update"}


def rss_mb() -> float:
    """This process's resident set (MB): the in-thread server's memory."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


def count(c: httpx.Client) -> int:
    """Triples in the test's graphs (``http://x/...``), asked over /sparql."""
    r = c.get("/sparql", params={"query": "SELECT (COUNT(*) AS ?n) { GRAPH ?g { ?s ?p ?o } FILTER(STRSTARTS(STR(?g), 'http://x/')) }"})
    assert r.status_code == 200, r.text
    return int(r.json()["results"]["bindings"][0]["n"]["value"])


def settled(live: Live) -> None:
    """Wait until a worker killed by an earlier test has been replaced (its start takes seconds)."""
    deadline = time.monotonic() + 120
    with live.client() as c:
        while c.get("/sparql", params={"query": "ASK {}"}).status_code != 200:
            assert time.monotonic() < deadline, "no SPARQL worker came back"
            time.sleep(0.2)


def watch_runaway(live: Live, query: str) -> tuple[httpx.Response, float, float, int]:
    """Send ``query`` and, while it runs, sample this process's RSS and ask a planner lookup; the
    answer, the RSS before and at its peak (MB), and how many lookups were answered."""
    settled(live)
    base = rss_mb()
    peak = [base]
    result: dict[str, httpx.Response] = {}

    def runaway() -> None:
        with live.client() as c:
            result["r"] = c.get("/sparql", params={"query": query})

    t = threading.Thread(target=runaway)
    t.start()
    answered = 0
    with live.client() as c:
        while t.is_alive():
            peak.append(rss_mb())
            answered += c.get("/primitives", params={"motion": "hold", "object": "table_top"}).status_code == 200
    t.join()
    return result["r"], base, max(peak), answered
