"""Ingest throughput of the scale-out set-up with 1 worker process and with 2, side by side in one run.

Real processes on loopback (the cluster test's set-up, ``tests/app/test_cluster.py``): an Oxigraph
server (``oxigraph+http://``), a PostgreSQL queue (``TASKKB_QUEUE``), one ``taskkb serve --no-ingest``
and N ``taskkb worker --processes 1``. ``--demos`` simulated tracks/1 recordings (the parser runs in
the workers) are uploaded over HTTP, then the time until the queue is empty is measured; the store
and the queue are emptied between the two runs. Prints demonstrations per second and the ratio.

    .venv/bin/python bench/bench_cluster.py [--demos 16] [--rounds 3] [--split]

The ratio is bounded by the machine's free cores (two workers need two) and by the store writes,
which the workers take one at a time (the queue's write lock): ``--split`` prints both costs per
demonstration. While a write costs more than a parse, one worker (its parser process beside its
writer) is already write-bound, and a second worker adds parsing, not writing.
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "app"))

import psycopg  # noqa: E402
from oxiserver import OxigraphServer  # noqa: E402
from pgserver import PostgresServer  # noqa: E402
from test_cluster import _api, _worker  # noqa: E402  (the cluster test's process helpers)

from ingest.parser.simulate import simulate  # noqa: E402
from ontology.backends.profiles import open_remote  # noqa: E402


def run(workers: int, payloads: list[bytes], store: str, dsn: str, data: Path) -> float:
    """Demonstrations per second with ``workers`` worker processes (fresh store and queue)."""
    open_remote(store).update("DROP ALL")
    with psycopg.connect(dsn, autocommit=True) as db:
        db.execute("DROP TABLE IF EXISTS taskkb_jobs, taskkb_payloads, taskkb_demos, taskkb_version")
    api = _api(store, dsn, data)
    procs = [api] + [_worker(store, dsn, data) for _ in range(workers)]
    try:
        t0 = time.perf_counter()
        with api.client() as c:
            for body in payloads:
                r = c.post("/demonstrations", content=body, headers={**api.auth, "content-type": "application/json"})
                assert r.status_code == 202, r.text
        taker: dict[str, str] = {}  # job -> the worker seen holding it (completion clears the owner)
        with psycopg.connect(dsn, autocommit=True) as db:
            while True:
                taker.update(db.execute("SELECT job, owner FROM taskkb_jobs WHERE state='running'").fetchall())
                row = db.execute("SELECT COUNT(*) FILTER (WHERE state IN ('queued','running')),"
                                 " COUNT(*) FILTER (WHERE state='failed') FROM taskkb_jobs").fetchone()
                assert row is not None and row[1] == 0, "a job failed"
                if row[0] == 0:
                    break
                time.sleep(0.02)
        rate = len(payloads) / (time.perf_counter() - t0)
        shares = sorted(collections.Counter(taker.values()).values())
        print(f"{workers} worker process(es): jobs per worker {shares} (claims seen while running)", flush=True)
        return rate
    finally:
        for p in procs:
            p.stop()


def split(payloads: list[bytes], store: str, data: Path) -> None:
    """Where one demonstration's time goes, in this process on the same data: the parse (what the
    workers run in parallel) and the store write by batch size (what they take one at a time)."""
    from ingest.pipeline import Ingestor
    from ingest.prepare import prepare_bytes
    from ontology.arrays import ArrayStore

    open_remote(store).update("DROP ALL")
    t = time.perf_counter()
    preps = [prepare_bytes(p) for p in payloads]
    print(f"parse: {(time.perf_counter() - t) / len(preps):.3f} s per tracks/1 demonstration", flush=True)
    ing = Ingestor(open_remote(store), ArrayStore(data / "arrays"))
    for b in (1, 2, 4, 8):
        if len(preps) < b:
            break
        chunk, preps = preps[:b], preps[b:]
        t = time.perf_counter()
        ing.ingest_batch([(p, False) for p in chunk])
        dt = time.perf_counter() - t
        print(f"store write, batch of {b}: {dt:.3f} s ({dt / b:.3f} s per demonstration)", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--demos", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=1, help="1 then 2 workers, this many times (the machine's load varies)")
    ap.add_argument("--split", action="store_true", help="first: parse and store-write seconds per demonstration, "
                    "in this process (the write is what the workers take one at a time)")
    args = ap.parse_args()
    payloads = [json.dumps(simulate(seed, legs=2, demo_id=f"bc-{seed:03d}")[0]).encode() for seed in range(args.demos)]
    with tempfile.TemporaryDirectory(prefix="taskkb-bench-cluster-") as tmp:
        oxi = OxigraphServer(Path(tmp) / "oxigraph")
        oxi.start()
        pg = PostgresServer()
        pg.start()
        try:
            store = f"oxigraph+{oxi.url}"
            if args.split:
                split(payloads, store, Path(tmp) / "split")
            ratios = []
            for r in range(args.rounds):  # 1 then 2 workers, side by side, round after round
                rates = {k: run(k, payloads, store, pg.dsn, Path(tmp) / f"data-{r}-{k}") for k in (1, 2)}
                for k, rate in rates.items():
                    print(f"round {r + 1}: {k} worker process(es): {rate:.2f} tracks/1 demonstrations/s "
                          f"({args.demos} uploads)", flush=True)
                ratios.append(rates[2] / rates[1])
                print(f"round {r + 1}: 2 workers / 1 worker: {ratios[-1]:.2f}x", flush=True)
        finally:
            pg.stop()
            oxi.stop()
    print(f"2 workers / 1 worker over {len(ratios)} rounds: " + ", ".join(f"{x:.2f}x" for x in ratios)
          + f" (median {statistics.median(ratios):.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
