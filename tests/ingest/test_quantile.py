"""``ingest.quantile`` gives numpy's percentiles and medians bit for bit (seeded random arrays with
ties, NaN, tiny and large values, odd and even sizes), and ``taskkb segment`` does not import
``numpy.ma`` (what numpy's own functions cost on their first call)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
from testdata import BUNDLED

from ingest.quantile import median, percentile, percentile_sorted


def _arrays(seed: int, count: int = 3000):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n, m = int(rng.integers(1, 60)), int(rng.integers(1, 4))
        x = rng.random((n, m)) * 10.0 ** int(rng.integers(-6, 6))
        if rng.random() < 0.3:
            x = np.round(x, 2)  # ties
        if rng.random() < 0.05:
            x[rng.integers(n), rng.integers(m)] = np.nan
        yield x


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def test_percentiles_are_numpys() -> None:
    for i, x in enumerate(_arrays(1)):
        q = (90.0, 50.0, 10.0, 75.0, 99.0, 100.0, 0.0, 33.3)[i % 8]
        col = x[:, 0]
        assert _same(percentile(col, q), float(np.percentile(col, q))), (col, q)
        if not np.isnan(col).any():
            assert percentile_sorted(np.sort(col), q) == float(np.percentile(col, q))


def test_medians_are_numpys() -> None:
    for x in _arrays(2):
        assert median(x, axis=0).tobytes() == np.median(x, axis=0).tobytes(), x
        assert _same(median(x[:, 0]), float(np.median(x[:, 0])))


def test_segment_imports_no_numpy_ma() -> None:
    probe = ("import contextlib, io, sys\nfrom app.cli import main\n"
             "with contextlib.redirect_stdout(io.TextIOWrapper(io.BytesIO())):\n    code = main(sys.argv[1:])\n"
             "print(code, 'numpy.ma' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", probe, "segment", str(BUNDLED / "lack-sim-01.tracks.json")],
                       capture_output=True, text=True, check=True, timeout=120)
    assert r.stdout.split() == ["0", "False"]
