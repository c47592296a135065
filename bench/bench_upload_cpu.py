"""What one upload costs the writer at ``--demos`` (300) demonstrations against into an empty task,
in process (``Ingestor.ingest_prepared`` on an on-disk store, parse excluded): the medians of
``--runs`` uploads, as CPU time of the process (less swayed by other load on a shared machine than
wall time) and as wall time.

The per-write work that grows with the task is the difference of the two; the HTTP ratio of
``bench_targets.py`` adds the server's constant on both sides.

    .venv/bin/python bench/bench_upload_cpu.py [--demos 300] [--runs 15] [--learner here,process]

``--learner process`` learns in a learner process (``Ingestor.use_learner_process``, what ``taskkb serve``
does): the CPU time is then this process's only, what a write costs the web process's interpreter, and
the wall time includes the wait for the learner. Several values run one after another in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_api import _demos  # noqa: E402

from ingest.formats import parse_bytes  # noqa: E402
from ingest.pipeline import Ingestor, prepare  # noqa: E402
from ontology.arrays import ArrayStore  # noqa: E402
from ontology.store import open_store  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--demos", type=int, default=300)
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--learner", default="here", help="here, process, or both comma-separated")
    args = ap.parse_args()
    bodies = _demos(args.demos + 2 * args.runs)
    for learner in args.learner.split(","):
        _measure(args, bodies, learner)


def _measure(args: argparse.Namespace, bodies: list[bytes], learner: str) -> None:
    with tempfile.TemporaryDirectory(prefix="taskkb-bench-") as tmp:
        ing = Ingestor(open_store(str(Path(tmp) / "store")), ArrayStore(str(Path(tmp) / "arrays")))
        if learner == "process":
            ing.use_learner_process()
        wall: dict[str, list[float]] = {"empty": [], "full": []}
        cpu: dict[str, list[float]] = {"empty": [], "full": []}

        def timed(kind: str, body: bytes) -> None:
            p = prepare(parse_bytes(body))
            t, c = time.perf_counter(), time.process_time()
            ing.ingest_prepared(p)
            cpu[kind].append(time.process_time() - c)
            wall[kind].append(time.perf_counter() - t)

        for body in bodies[args.demos + args.runs:]:  # into an empty task each time: upload, time, delete
            timed("empty", body)
            ing.delete(parse_bytes(body).demo_id)
        prepared = [prepare(parse_bytes(b)) for b in bodies[:args.demos]]
        for k in range(0, len(prepared), 50):
            ing.ingest_batch([(p, False) for p in prepared[k:k + 50]])
        for body in bodies[args.demos:args.demos + args.runs]:
            timed("full", body)
        ing.close_learner()
    for name, got in (("CPU time", cpu), ("wall time", wall)):
        e, f = statistics.median(got["empty"]), statistics.median(got["full"])
        print(f"upload, learner {learner}, {name}, median of {args.runs}: {e * 1000:.1f} ms into an empty task, "
              f"{f * 1000:.1f} ms at {args.demos}: {f / e:.2f}x (+{(f - e) * 1000:.1f} ms)")


if __name__ == "__main__":
    main()
