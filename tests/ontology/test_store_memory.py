"""The embedded store's memory is bounded: writes are flushed from RocksDB's memtables to disk every
``store_flush_mb`` (pyoxigraph opens RocksDB with 128 MiB memtables for each of 12 column families and
no total bound, so an unflushed store's memory grows with everything written since it was opened)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from testdata import ROOT

from ontology.backends.oxigraph import OxigraphStore
from ontology.settings import Settings
from ontology.store import open_store

# Writes ~6 MiB of update text into a fresh store in a process of its own; prints the RSS growth
# (MiB), the bytes in table files (flushed to disk) and in write-ahead logs.
WRITER = """
import json, os, sys
from ontology.backends.oxigraph import OxigraphStore
from ontology.processes import return_freed_memory
return_freed_memory()  # as every taskkb process does
def rss():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024
path, flush = sys.argv[1], int(sys.argv[2])
s = OxigraphStore(path, flush_bytes=flush)
s.update("INSERT DATA { <http://x/warm> <http://x/p> 0 }")
before = rss()
for k in range(12):
    s.update("INSERT DATA { GRAPH <http://x/g%d> { " % k
             + " ".join(f"<http://x/s{k}-{i}> <http://x/p> \\"value {i} of batch {k}\\" ." for i in range(9000)) + " } }")
grown = rss() - before
files = [os.path.join(path, f) for f in os.listdir(path)]
size = lambda ext: sum(os.path.getsize(f) for f in files if f.endswith(ext))
print(json.dumps({"grown": grown, "sst": size(".sst"), "log": size(".log")}))
"""


def _write(path: Path, flush: int) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", WRITER, str(path), str(flush)], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_writes_are_flushed_and_memory_stays_bounded(tmp_path: Path) -> None:
    bounded = _write(tmp_path / "bounded", 2**20)
    unbounded = _write(tmp_path / "unbounded", 0)  # RocksDB's own: nothing flushed yet
    assert unbounded["sst"] < 1e6 < unbounded["log"], unbounded  # control: everything is still in memory
    assert bounded["sst"] > 0.5 * bounded["log"], bounded  # flushed: in table files on disk
    # side by side, one run: the bounded store grew by a fraction of what the unbounded one did
    assert bounded["grown"] < 0.4 * unbounded["grown"], (bounded, unbounded)
    store = OxigraphStore(str(tmp_path / "bounded"))  # and nothing was lost by flushing
    try:
        assert len(store.graphs()) == 12
        assert len(store.get_graph("http://x/g11")) == 9000
    finally:
        store.close()


def test_the_bound_is_a_setting(tmp_path: Path) -> None:
    default = open_store(str(tmp_path / "a"))
    chosen = open_store(str(tmp_path / "b"), settings=Settings(store_flush_mb=0.5))
    try:
        assert isinstance(default, OxigraphStore) and isinstance(chosen, OxigraphStore)
        assert default.flush_bytes == int(Settings().store_flush_mb * 2**20) > 0
        assert chosen.flush_bytes == 2**19
    finally:
        default.close()
        chosen.close()
