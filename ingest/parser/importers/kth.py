"""The KTH human-human handover data (Khanna, Björkman, Smith, RO-MAN 2023) as ``tracks/1``.

Input: a ``handover_sample`` directory of Motive CSVs at 120 Hz (see ``../shared/data/
kth_handovers_sample/PROVENANCE.md``): ``{giver,taker}_{L,R}Hand_pose_saved.csv`` and
``baton_pose_saved.csv`` with columns ``x,y,z,q0,q1,q2,q3`` (metres; quaternion x, y, z, w).
Each hand is one point (the segment origin, used as the wrist). The baton is a line segment of
``baton_length`` along its local x axis, centred on its pose; the table it rests on is a support
rectangle just below the lowest baton position. The giver is the assistant, the taker the main.
Also reads the grip forces (−Fz of the handle sensors) for checking. O(N).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ingest.formats import Tracks, parse_document

FPS = 120.0


def _read(path: Path) -> np.ndarray:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return np.array([[float(v) if v not in ("", "nan", "NaN") else np.nan for v in r] for r in rows[1:]], dtype=float)


def _rotate_x(q: np.ndarray) -> np.ndarray:
    """The local x axis (1, 0, 0) rotated by unit quaternions (x, y, z, w), (N, 4) -> (N, 3)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)], axis=1)


def grip_forces(directory: str | Path) -> dict[str, np.ndarray]:
    """Grip force (N) per frame of the giver's and the taker's handle: −Fz."""
    d = Path(directory)
    return {who: -_read(d / f"Wrench_{who}_saved.csv")[:, 2] for who in ("giver", "taker")}


def load_kth(directory: str | Path, baton_length: float = 0.45, demo_id: str = "kth-handover-sample") -> Tracks:
    """A KTH handover sample directory -> validated :class:`Tracks`."""
    d = Path(directory)
    baton = _read(d / "baton_pose_saved.csv")
    n = baton.shape[0]
    axis = _rotate_x(baton[:, 3:7] / np.linalg.norm(baton[:, 3:7], axis=1, keepdims=True))
    ends = np.stack([baton[:, :3] - 0.5 * baton_length * axis, baton[:, :3] + 0.5 * baton_length * axis], axis=1)
    hands: dict[str, dict] = {}
    for who, agent in (("giver", "giver"), ("taker", "taker")):
        for side, name in (("L", "left"), ("R", "right")):
            p = _read(d / f"{who}_{side}Hand_pose_saved.csv")[:n, :3]
            pos = [None if np.isnan(r).any() else [r.tolist()] for r in p]
            hands[f"{agent}.{name}"] = {"agent": agent, "side": name, "keypoints": ["wrist"], "positions": pos}
    z = float(np.nanmin(ends[:, :, 2])) - 0.015
    cx, cy = np.nanmean(baton[:, 0]), np.nanmean(baton[:, 1])
    table = [[cx - 1.5, cy - 1.5, z], [cx + 1.5, cy - 1.5, z], [cx + 1.5, cy + 1.5, z], [cx - 1.5, cy + 1.5, z]]
    doc = {
        "format": "tracks/1", "demo_id": demo_id, "task": "handover", "fps": FPS, "units": "m",
        "agents": {"taker": {"role": "main"}, "giver": {"role": "assistant"}},
        "time": (np.arange(n) / FPS).tolist(),
        "hands": hands,
        "objects": {
            "baton": {"type": "baton", "role": "part", "shape": "segment", "positions": ends.tolist()},
            "table": {"type": "table", "role": "support", "shape": "rectangle", "static": True, "positions": table},
        },
    }
    out = parse_document(doc)
    assert isinstance(out, Tracks)
    return out
