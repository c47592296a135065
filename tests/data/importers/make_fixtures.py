"""Writes the importer fixtures of this directory from one simulated demonstration, each with the
format's own library (no licensed real C3D, bag or keypoint file is available; the real OptiTrack
recording is ``../kth_handovers_sample``):

    .venv/bin/python tests/data/importers/make_fixtures.py

- ``sim.c3d``: every hand keypoint and object corner as a labelled marker, in millimetres (c3d.Writer);
- ``sim_ros2/`` (ROS 2, sqlite3) and ``sim.bag`` (ROS 1): wrists as PoseStamped topics, the legs and
  the top as /tf frames, the platform on /tf_static... (rosbags' writers);
- ``sim_mediapipe.json``: MediaPipe-layout world landmarks (wrist and fingertips) and object poses.

The source is ``simulate(3, legs=2, noise_mm=3.0, fps=30.0)`` cut to its first 12 s.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from ingest.parser.importers.c3dfile import write as write_c3d  # noqa: E402
from ingest.parser.importers.keypoints import HAND_KEYPOINTS  # noqa: E402
from ingest.parser.importers.rosbag import write_poses  # noqa: E402
from ingest.parser.simulate import simulate  # noqa: E402

SECONDS = 12.0
#: The simulator's keypoints -> MediaPipe landmark names.
MP_NAMES = {"wrist": "wrist", "thumb_tip": "thumb_tip", "index_tip": "index_finger_tip",
            "middle_tip": "middle_finger_tip", "pinky_tip": "pinky_tip"}


def source() -> dict:
    doc, _ = simulate(3, legs=2, noise_mm=3.0, fps=30.0)
    n = int(np.searchsorted(np.array(doc["time"]), SECONDS))
    doc["time"] = doc["time"][:n]
    for h in doc["hands"].values():
        h["positions"] = h["positions"][:n]
    for o in doc["objects"].values():
        if not o.get("static"):
            o["positions"] = o["positions"][:n]
    return doc


def hand_array(h: dict) -> np.ndarray:
    k = len(h["keypoints"])
    return np.array([[[np.nan] * 3] * k if f is None else f for f in h["positions"]], dtype=float)


def quat_x_to(d: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) turning the x axis onto unit vectors d (N, 3)."""
    x = np.array([1.0, 0, 0])
    q = np.concatenate([np.cross(x, d), 1.0 + d @ x[:, None]], axis=1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def main() -> None:
    doc = source()
    t = np.array(doc["time"])
    hands = {hid: hand_array(h) for hid, h in doc["hands"].items()}
    objs = {oid: np.array(o["positions"], dtype=float) for oid, o in doc["objects"].items() if not o.get("static")}
    # C3D: markers in mm (hands' keypoints, the legs' ends, the top's corners)
    labels, cols = [], []
    for hid, arr in hands.items():
        for k, name in enumerate(doc["hands"][hid]["keypoints"]):
            labels.append(f"{hid}.{name}")
            cols.append(arr[:, k])
    for oid, arr in objs.items():
        for p in range(arr.shape[1]):
            labels.append(f"{oid}.{p}")
            cols.append(arr[:, p])
    # C3D frames are on a uniform grid at the rate: the simulator's jittered times are resampled
    n = int(round(t[-1] * 30.0)) + 1
    grid = np.arange(n) / 30.0
    pts = np.stack([np.stack([np.interp(grid, t, c[:, j]) for j in range(3)], axis=1) for c in cols], axis=1)
    lost = np.stack([np.interp(grid, t, np.isnan(c[:, 0]).astype(float)) > 0 for c in cols], axis=1)
    pts[lost] = np.nan
    write_c3d(HERE / "sim.c3d", labels, pts * 1000.0, rate=30.0)
    # ROS: wrists as PoseStamped (identity orientation), legs and top as /tf frames
    topics = {f"/{hid.replace('.', '/')}": np.concatenate([arr[:, 0], np.tile([0, 0, 0, 1.0], (t.size, 1))], axis=1)
              for hid, arr in hands.items()}
    tf = {}
    for oid, arr in objs.items():
        c = arr.mean(axis=1)
        if arr.shape[1] == 2:
            d = arr[:, 1] - arr[:, 0]
            tf[oid] = np.concatenate([c, quat_x_to(d / np.linalg.norm(d, axis=1, keepdims=True))], axis=1)
        else:
            tf[oid] = np.concatenate([c, np.tile([0, 0, 0, 1.0], (t.size, 1))], axis=1)
    shutil.rmtree(HERE / "sim_ros2", ignore_errors=True)
    (HERE / "sim.bag").unlink(missing_ok=True)
    write_poses(HERE / "sim_ros2", t, topics, tf)
    write_poses(HERE / "sim.bag", t, topics, tf, ros1=True)
    # MediaPipe layout: world landmarks of the wrist and fingertips, objects as poses
    frames = []
    person = {"h1": 0, "h2": 1}
    for i, ti in enumerate(t):
        fr: dict = {"time": round(float(ti), 5), "hands": [], "objects": {k: np.round(v[i], 4).tolist() for k, v in tf.items()}}
        for hid, arr in hands.items():
            if np.isnan(arr[i]).any():
                continue
            lm = np.zeros((len(HAND_KEYPOINTS), 3))
            for k, name in enumerate(doc["hands"][hid]["keypoints"]):
                lm[HAND_KEYPOINTS.index(MP_NAMES[name])] = arr[i, k]
            fr["hands"].append({"person": person[hid.split(".")[0]], "handedness": hid.split(".")[1].title(),
                                "landmarks": np.round(lm, 4).tolist()})
        frames.append(fr)
    (HERE / "sim_mediapipe.json").write_text(json.dumps({"fps": 30, "frames": frames}, separators=(",", ":")))


if __name__ == "__main__":
    main()
