"""The TBox in the store and HermiT on an export (not a test): the triple counts of graph ``data:tbox``
(TBox, alignment, inferred hierarchy, total as stored), the time ``ensure_tbox`` takes to write it and to
find it current, and HermiT's time on ``taskkb export --format owl --tbox`` of the bundled knowledge
base (the document opened as a tool would, JVM start included), next to HermiT on ``taskkb.owl`` alone.

    .venv/bin/python bench/bench_tbox.py [--runs 1]

Takes about half a minute (HermiT on the export dominates).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from rdflib import Graph

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.cli import main as cli  # noqa: E402
from app.services.demonstrations import bundled_files  # noqa: E402
from ontology.owl_document import OWL_FILE  # noqa: E402
from ontology.reasoning import ALIGNMENT_FILE, INFERRED_FILE, TBOX_FILE, check_document  # noqa: E402
from ontology.store import open_store  # noqa: E402
from ontology.tbox import ensure_tbox  # noqa: E402
from ontology.vocab import TBOX_GRAPH  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1, help="HermiT runs per document (median printed)")
    args = ap.parse_args()
    for name, path in (("TBox (taskkb.ttl)", TBOX_FILE), ("alignment (alignment.ttl)", ALIGNMENT_FILE),
                       ("inferred hierarchy (inferred/hierarchy.ttl)", INFERRED_FILE)):
        print(f"{name:45s} {len(Graph().parse(path, format='turtle')):6d} triples")
    store = open_store("memory")
    t0 = time.perf_counter()
    ensure_tbox(store)
    write = time.perf_counter() - t0
    t0 = time.perf_counter()
    ensure_tbox(store)
    check = time.perf_counter() - t0
    n = len(store.get_graph(TBOX_GRAPH))
    print(f"{'data:tbox as stored (union + version marker)':45s} {n:6d} triples")
    print(f"ensure_tbox: first write {write * 1000:.0f} ms, already current {check * 1000:.1f} ms (in-memory store)")
    with tempfile.TemporaryDirectory(prefix="taskkb-bench-tbox-") as tmp:
        data, out = Path(tmp) / "kb", Path(tmp) / "kb.owl"
        if cli(["ingest", *bundled_files(), "--data", str(data), "--processes", "1"]) != 0:
            return 1
        if cli(["export", "--data", str(data), "--format", "owl", "--tbox", "-o", str(out)]) != 0:
            return 1
        triples = len(Graph().parse(out, format="xml"))
        for label, doc in (("taskkb.owl (TBox + alignment)", OWL_FILE),
                           (f"export of the bundled KB ({triples} triples)", out)):
            runs = [check_document(doc) for _ in range(args.runs)]
            ok = all(r.consistent for r in runs)
            print(f"HermiT on {label}: {statistics.median(r.seconds for r in runs):.1f} s "
                  f"(median of {args.runs}), consistent={ok}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
