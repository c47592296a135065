"""What the start-up checks and the payload spool cost, side by side in one run.

    .venv/bin/python bench/bench_startup_checks.py [--jobs 200] [--quads 300000]

1. ``JobQueue.submit`` of the same simulated tracks/1 uploads with the payload spool (one more file,
   fsync'd, per upload) and with the spool's write switched off: median ms per submit each, and the ratio.
2. ``ingest.job_repair.open_checked`` on a job database holding ``--jobs`` queued jobs: as found (the
   checks and the reconcile), and after the database was deleted (every job re-queued from the spool).
3. ``ontology.backends.table_sums.check_and_record`` on an on-disk store of ``--quads`` quads: the
   first sight (recording), a later start after an unclean shutdown (every recorded table file read
   back: what every start cost before), and a later start after a clean shutdown (only new and
   changed files and the rotating sample, ``DEFAULT_SAMPLE_BYTES``), side by side, and
   ``OxigraphStore.verify``'s bounded read.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ingest.job_repair import open_checked  # noqa: E402
from ingest.job_spool import PayloadSpool  # noqa: E402
from ingest.jobs import JobQueue  # noqa: E402
from ingest.parser.simulate import simulate  # noqa: E402
from ontology.backends.oxigraph import VERIFY_SAMPLE, OxigraphStore  # noqa: E402
from ontology.backends.table_sums import DEFAULT_SAMPLE_BYTES, check_and_record, mark_clean  # noqa: E402


def _uploads(n: int) -> list[bytes]:
    tracks, _ = simulate(0, legs=2, demo_id="bench-0")
    out = []
    for i in range(n):
        tracks["demo_id"] = f"bench-{i}"
        out.append(json.dumps(tracks).encode())
    return out


def _submit_ms(queue: JobQueue, uploads: list[bytes]) -> float:
    times = []
    for body in uploads:
        t = time.perf_counter()
        queue.submit(body, filename="u.json")
        times.append(time.perf_counter() - t)
    return 1000 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=200)
    ap.add_argument("--quads", type=int, default=300_000)
    args = ap.parse_args()
    uploads = _uploads(args.jobs)
    print(f"uploads: {args.jobs} simulated tracks/1 JSON, {len(uploads[0]) / 1024:.0f} KiB each")

    with tempfile.TemporaryDirectory(dir=ROOT) as tmp:  # on the project's disk, not a tmpfs
        with_spool = JobQueue(os.path.join(tmp, "a", "jobs.sqlite"))
        without = JobQueue(os.path.join(tmp, "b", "jobs.sqlite"))
        put = PayloadSpool.put
        halves = [uploads[i::2] for i in range(2)]
        ms = {"spool": [], "no spool": []}
        for half in halves:  # interleaved so a load change hits both sides
            ms["spool"].append(_submit_ms(with_spool, half))
            PayloadSpool.put = lambda *_a, **_k: None  # type: ignore[method-assign]
            ms["no spool"].append(_submit_ms(without, half))
            PayloadSpool.put = put  # type: ignore[method-assign]
        a, b = statistics.mean(ms["spool"]), statistics.mean(ms["no spool"])
        print(f"submit: {a:.2f} ms with the spool, {b:.2f} ms without (x{a / b:.2f})")

        with_spool.close()
        db = os.path.join(tmp, "a", "jobs.sqlite")
        t = time.perf_counter()
        q = open_checked(db)
        print(f"open_checked, {args.jobs} queued, as found: {1000 * (time.perf_counter() - t):.1f} ms "
              f"({len(q.startup_findings)} finding(s))")
        q.close()
        for ext in ("", "-wal", "-shm"):
            if os.path.exists(db + ext):
                os.unlink(db + ext)
        t = time.perf_counter()
        q = open_checked(db)
        print(f"open_checked after the database was deleted: {1000 * (time.perf_counter() - t):.1f} ms, "
              f"{q.depth()} job(s) re-queued")
        q.close()

        store_dir = os.path.join(tmp, "store")
        os.makedirs(tmp, exist_ok=True)
        store = OxigraphStore(store_dir)
        step = 20_000
        for start in range(0, args.quads, step):
            rows = " ".join(f"<http://ex.org/s{i}> <http://ex.org/p{i % 11}> \"value {i} of the bench\" ."
                            for i in range(start, min(args.quads, start + step)))
            store.update(f"INSERT DATA {{ GRAPH <http://ex.org/g{start // step}> {{ {rows} }} }}")
        store.close()
        size = sum(os.path.getsize(os.path.join(store_dir, n)) for n in os.listdir(store_dir) if n.endswith(".sst"))
        runs = [("first sight (recorded)", False), ("a later start, unclean shutdown before (all read)", False),
                ("a later start, clean shutdown before (changed + sample)", True)]
        took = []
        for what, clean in runs:
            if clean:
                mark_clean(store_dir)
            t = time.perf_counter()
            found = check_and_record(store_dir)
            dt = time.perf_counter() - t
            took.append(dt)
            print(f"table files, {what}: {size / 2**20:.1f} MB in {1000 * dt:.0f} ms, {len(found)} damaged")
        print(f"start-up check after a clean shutdown: {1000 * took[2]:.0f} ms vs {1000 * took[1]:.0f} ms reading "
              f"every file (x{took[1] / took[2]:.1f} faster; sample {DEFAULT_SAMPLE_BYTES >> 20} MiB per start)")
        store = OxigraphStore(store_dir)
        t = time.perf_counter()
        store.verify()
        print(f"verify (first {min(VERIFY_SAMPLE, args.quads)} of {args.quads} quads read): "
              f"{1000 * (time.perf_counter() - t):.0f} ms")
        store.close()


if __name__ == "__main__":
    main()
