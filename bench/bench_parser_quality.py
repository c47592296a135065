"""Parser quality per condition, per demonstration: the worst demonstration and the pooled score.

The two recordings of tests/data/examples (another simulator), the conditions of the tests
(tests/ingest/parser/test_segmentation.py) on seeds the tests do not use (100-109), and the real KTH handover against its grip forces. Prints one table row per condition
(worst frame accuracy, worst F1@50, pooled frame accuracy, mean F1@50) and, for KTH, each hand's
handover IoU with the both-hold force window and its calibrated contact distance (the online parser's
latency: bench/bench_parser.py). About 20 s.

    .venv/bin/python bench/bench_parser_quality.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ingest.formats import parse_document  # noqa: E402
from ingest.parser.importers.kth import grip_forces, load_kth  # noqa: E402
from ingest.parser.metrics import evaluate  # noqa: E402
from ingest.parser.segmentation import segment  # noqa: E402
from ingest.parser.simulate import simulate  # noqa: E402

CONDITIONS = {
    "4 legs, flip, 10 mm": {"legs": 4, "noise_mm": 10.0, "flip": True},
    "8% tracker dropout": {"legs": 4, "noise_mm": 3.0, "lost_fraction": 0.08},
    "2 legs, 12 mm": {"legs": 2, "noise_mm": 12.0},
    "2 legs, 1 mm": {"legs": 2, "noise_mm": 1.0},
    "4 legs, 6 mm": {"legs": 4, "noise_mm": 6.0},
}
SEEDS = range(100, 110)
KTH = ROOT / "tests" / "data" / "kth_handovers_sample" / "handover_sample"


def examples() -> None:
    from ingest.formats import parse_file

    for path in sorted((ROOT / "tests" / "data" / "examples").glob("*.tracks.json")):
        tr, truth = parse_file(str(path)), parse_file(str(path).replace(".tracks.", ".truth."))
        r = evaluate(segment(tr), truth, tr.arrays.time)
        print(f"{path.name.split('.')[0]:<22} {1:>5} {r.accuracy:>9.3f} {r.f1['F1@50']:>11.1f}")


def quality() -> None:
    print(f"{'condition':<22} {'demos':>5} {'worst acc':>9} {'worst F1@50':>11} {'pooled acc':>10} {'mean F1@50':>10}")
    examples()
    for name, kw in CONDITIONS.items():
        accs, f1s, right, total = [], [], 0.0, 0
        for seed in SEEDS:
            tr_doc, truth_doc = simulate(seed, **kw)
            tr, truth = parse_document(tr_doc), parse_document(truth_doc)
            r = evaluate(segment(tr), truth, tr.arrays.time)
            accs.append(r.accuracy)
            f1s.append(r.f1["F1@50"])
            right += r.accuracy * r.frames
            total += r.frames
        print(f"{name:<22} {len(accs):>5} {min(accs):>9.3f} {min(f1s):>11.1f} {right / total:>10.3f} {np.mean(f1s):>10.1f}")


def kth() -> None:
    tr = load_kth(KTH)
    f = grip_forces(KTH)
    t = tr.arrays.time
    both = (f["giver"] >= 1.0) & (f["taker"] >= 1.0)
    edges = np.diff(np.r_[0, both.astype(int), 0])
    runs = list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True))
    a, b = max(runs, key=lambda r: r[1] - r[0])
    window = (float(t[a]), float(t[b + 1]))
    out = segment(tr)
    print(f"KTH handover, default settings; both grip forces >= 1 N: {window[0]:.3f}-{window[1]:.3f} s")
    contact = (out.parser or {})["contact"]
    for hand in ("giver.right", "taker.right"):
        segs = [s for s in out.segments if s.hand == hand and s.motion == "handover"]
        iou = max((max(0.0, min(s.end, window[1]) - max(s.start, window[0]))
                   / (max(s.end, window[1]) - min(s.start, window[0])) for s in segs), default=0.0)
        span = ", ".join(f"{s.start:.3f}-{s.end:.3f}" for s in segs) or "none"
        c = contact[hand]
        print(f"  {hand:<12} handover {span} s, IoU {iou:.2f}; contact offset {c['offset']:.4f} m -> "
              f"contact distance {c['contact_distance']:.4f} m ({c['source']}, {c['frames']} co-motion frames)")


if __name__ == "__main__":
    quality()
    kth()
