"""What an upload costs the web process before its 202, side by side in one run: what the web process
does now (``ingest.upload_header.read_header`` + the sha256 of the bytes: ``JobQueue.submit`` minus its
SQLite commit) against what it did before (``ingest.formats.parse_bytes`` + ``content_hash``, the full
decode and validation, which now runs once, in a parser process of the worker).

    .venv/bin/python bench/bench_upload_door.py [--runs 5]

Inputs: the bundled example recording as tracks/1 JSON (540 KB), the same recording repeated to
about 9 MB of JSON, and a 485 KiB-class ``.npz`` of 200,000 zero frames (compressed zeros; refused
by the frame cap either way). Prints per input the median wall time, the process CPU time and the
peak of Python allocations (tracemalloc) of each side, and the ratio.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ingest.formats import FormatError, content_hash, parse_bytes, parse_file, to_npz  # noqa: E402
from ingest.upload_header import read_header  # noqa: E402

EXAMPLE = ROOT / "tests" / "data" / "examples" / "lack-example-101-00.tracks.json"


def big_json(times: int = 16) -> bytes:
    """The example recording with its frames repeated ``times`` over (about 9 MB)."""
    doc = json.loads(EXAMPLE.read_text())
    n = len(doc["time"])
    dt = doc["time"][1] - doc["time"][0]
    doc["time"] = [i * dt for i in range(n * times)]
    for h in doc["hands"].values():
        h["positions"] = h["positions"] * times
    for o in doc["objects"].values():
        if not o.get("static"):
            o["positions"] = o["positions"] * times
    return json.dumps(doc).encode()


def zero_npz(frames: int = 200_000) -> bytes:
    """The example's arrays with ``frames`` zero frames (the hostile upload of issue 14)."""
    z = np.load(io.BytesIO(to_npz(parse_file(str(EXAMPLE)))))
    arrays = {k: z[k] for k in z.files}
    arrays["time"] = np.arange(frames, dtype=float) / 120
    for k in arrays:
        if k.startswith(("hands/", "objects/")) and arrays[k].ndim >= 3:
            arrays[k] = np.zeros((frames, *arrays[k].shape[1:]))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def before(data: bytes, name: str) -> None:
    """The old submit: decode, validate, hash the content."""
    try:
        content_hash(parse_bytes(data, filename=name, max_bytes=1 << 30))
    except FormatError:
        pass


def now(data: bytes, name: str) -> None:
    """The new submit: the header and the hash of the bytes."""
    try:
        read_header(data, filename=name, max_bytes=1 << 30)
    except FormatError:
        pass
    hashlib.sha256(data).hexdigest()


def measure(fn: Callable[[bytes, str], None], data: bytes, name: str, runs: int) -> tuple[float, float, float]:
    """Median wall and CPU seconds over ``runs``, and the peak of Python allocations (MB) of one run."""
    walls, cpus = [], []
    for _ in range(runs):
        w, c = time.perf_counter(), time.process_time()
        fn(data, name)
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    tracemalloc.start()
    fn(data, name)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return statistics.median(walls), statistics.median(cpus), peak


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    inputs = [("example tracks/1 JSON", EXAMPLE.read_bytes(), "x.json"), ("9 MB tracks/1 JSON", big_json(), "x.json"),
              ("200,000 zero frames .npz", zero_npz(), "x.npz")]
    print(f"{'input':28} {'size':>9}  {'before wall/cpu/peak':>26}  {'now wall/cpu/peak':>24}  ratio (cpu)")
    for label, data, name in inputs:
        b = measure(before, data, name, args.runs)
        n = measure(now, data, name, args.runs)
        print(f"{label:28} {len(data) / 1024:7.0f}KB  {b[0] * 1e3:8.1f} / {b[1] * 1e3:7.1f} ms / {b[2]:6.1f} MB"
              f"  {n[0] * 1e3:6.1f} / {n[1] * 1e3:6.1f} ms / {n[2]:5.1f} MB  {b[1] / max(n[1], 1e-6):8.0f}x")


if __name__ == "__main__":
    main()
