"""What a parser process imports: the parse step's module loads neither the store, the RDF nor the
task learning (a fresh interpreter per check, listing the loaded packages)."""

from __future__ import annotations

import json
import subprocess
import sys

from testdata import ROOT

HEAVY = ["ingest.pipeline", "ingest.rdf", "ingest.taskgraph.model", "rdflib", "networkx", "pyoxigraph"]


def _loaded(code: str) -> dict[str, bool]:
    out = subprocess.run([sys.executable, "-c", f"import sys, json\n{code}\n"
                          f"print(json.dumps({{m: m in sys.modules for m in {HEAVY + ['ingest.parser.segmentation']!r}}}))"],
                         cwd=ROOT, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_a_parser_process_imports_no_store_rdf_or_learning() -> None:
    loaded = _loaded("from ingest.prepare import prepare_bytes, warm\nwarm()")
    assert not any(loaded[m] for m in HEAVY), loaded
    assert loaded["ingest.parser.segmentation"]  # warm() imported what the first parse needs


def test_the_worker_submits_the_light_entry_point() -> None:
    from ingest import worker
    from ingest.prepare import prepare_bytes

    assert worker.prepare_bytes is prepare_bytes and prepare_bytes.__module__ == "ingest.prepare"
