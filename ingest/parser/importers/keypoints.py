"""Hand keypoints of vision pipelines (OpenPose, MediaPipe Hands) plus object poses ->
:class:`~ingest.parser.importers.mapping.Streams` (the paper's own setting: an RGB-D camera and hand keypoints).

Two layouts are read:

- **OpenPose** (``--write_json``, with ``--hand --3d``): a directory of one JSON per frame, in name
  order, each ``{"people": [{"hand_left_keypoints_3d": [x, y, z, score] * 21, "hand_right_keypoints_3d":
  ...}]}`` (the ``_2d`` arrays, ``[x, y, score]``, give z = 0). Points are named
  ``p<person>.<side>.<keypoint>``; a keypoint with score 0 is lost. The frame rate comes from the mapping.
- **MediaPipe Hands** world landmarks, one JSON file: ``{"fps": 30, "frames": [{"time": 0.0, "hands":
  [{"person": 0, "handedness": "Right", "landmarks": [[x, y, z]] * 21}], "objects": {"leg1": [x, y, z, qx,
  qy, qz, qw]}}]}`` (``time`` optional; ``objects`` are poses from an object tracker, for both layouts
  a pose file of this form can be given beside the OpenPose directory).

The 21 keypoints are the same in both (:data:`HAND_KEYPOINTS`: the wrist, then four per finger from
the base to the tip).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ingest.formats import FormatError
from ingest.parser.importers.mapping import Streams

__all__ = ["HAND_KEYPOINTS", "read"]

#: MediaPipe's hand landmark names, in its (and OpenPose's) order.
HAND_KEYPOINTS = ["wrist", "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
                  "index_finger_mcp", "index_finger_pip", "index_finger_dip", "index_finger_tip",
                  "middle_finger_mcp", "middle_finger_pip", "middle_finger_dip", "middle_finger_tip",
                  "ring_finger_mcp", "ring_finger_pip", "ring_finger_dip", "ring_finger_tip",
                  "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_tip"]


def _load(path: Path) -> object:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise FormatError("", f"{path.name}: cannot read keypoint JSON: {exc}") from None


def _openpose(files: list[Path]) -> dict[str, np.ndarray]:
    n = len(files)
    out: dict[str, np.ndarray] = {}
    for i, f in enumerate(files):
        doc = _load(f)
        people = doc.get("people", []) if isinstance(doc, dict) else []
        for pi, person in enumerate(people):
            for side in ("left", "right"):
                vals, width = person.get(f"hand_{side}_keypoints_3d"), 4
                if not vals:
                    vals, width = person.get(f"hand_{side}_keypoints_2d"), 3
                if not vals:
                    continue
                arr = np.asarray(vals, dtype=float).reshape(-1, width)
                for k, name in enumerate(HAND_KEYPOINTS[: arr.shape[0]]):
                    key = f"p{pi}.{side}.{name}"
                    xyz = np.r_[arr[k, :3], 0.0][:3] if width == 4 else np.r_[arr[k, :2], 0.0]
                    lost = arr[k, -1] <= 0
                    out.setdefault(key, np.full((n, 3), np.nan))[i] = np.nan if lost else xyz
    return out


def _mediapipe(doc: dict, name: str) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray | None, float | None]:
    frames = doc.get("frames")
    if not isinstance(frames, list) or not frames:
        raise FormatError("frames", f"{name}: expected a non-empty list of frames")
    n = len(frames)
    points: dict[str, np.ndarray] = {}
    poses: dict[str, np.ndarray] = {}
    times = [f.get("time") for f in frames]
    for i, fr in enumerate(frames):
        for h in fr.get("hands", []):
            side = str(h.get("handedness", "")).lower()
            if side not in ("left", "right"):
                raise FormatError(f"frames[{i}].hands", f"{name}: handedness must be Left or Right, got {side!r}")
            lm = np.asarray(h.get("landmarks", []), dtype=float)
            for k, kp in enumerate(HAND_KEYPOINTS[: lm.shape[0]]):
                points.setdefault(f"p{int(h.get('person', 0))}.{side}.{kp}", np.full((n, 3), np.nan))[i] = lm[k, :3]
        for oid, pose in (fr.get("objects") or {}).items():
            poses.setdefault(oid, np.full((n, 7), np.nan))[i] = np.asarray(pose, dtype=float)[:7]
    t = np.asarray(times, dtype=float) if all(x is not None for x in times) else None
    fps = doc.get("fps")
    return points, poses, t, float(fps) if fps else None


def read(inputs: list[str | Path]) -> Streams:
    """Read keypoints (an OpenPose directory and/or a MediaPipe-layout JSON file) as point and pose streams.

    Parameters
    ----------
    inputs : list of str or Path
        An OpenPose output directory (``*_keypoints.json``), a MediaPipe-layout JSON file, or both
        (the file then gives the object poses, time stamps and fps of the same frames).

    Returns
    -------
    Streams

    Raises
    ------
    ingest.formats.FormatError
        Nothing readable, or frame counts that disagree.

    Notes
    -----
    O(frames * keypoints).

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> hand = [[0.1 * k, 0.0, 0.5] for k in range(21)]
    >>> doc = {"fps": 30, "frames": [{"hands": [{"handedness": "Right", "landmarks": hand}],
    ...                               "objects": {"leg": [0, 0, 0.5, 0, 0, 0, 1]}}] * 2}
    >>> _ = (d / "mp.json").write_text(json.dumps(doc))
    >>> s = read([d / "mp.json"])
    >>> s.fps, s.points["p0.right.index_finger_tip"][0].tolist(), sorted(s.poses)
    (30.0, [0.8, 0.0, 0.5], ['leg'])
    """
    points: dict[str, np.ndarray] = {}
    poses: dict[str, np.ndarray] = {}
    time, fps, names = None, None, []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            files = sorted(p.glob("*_keypoints.json")) or sorted(p.glob("*.json"))
            if not files:
                raise FormatError("", f"{p}: no OpenPose *_keypoints.json file")
            points.update(_openpose(files))
            names.append(p.name)
        else:
            doc = _load(p)
            if not isinstance(doc, dict):
                raise FormatError("", f"{p.name}: expected a JSON object with frames")
            pts, pos, t, f = _mediapipe(doc, p.name)
            points.update(pts)
            poses.update(pos)
            time, fps = (t if t is not None else time), (f or fps)
            names.append(p.name)
    lengths = {a.shape[0] for a in (*points.values(), *poses.values())}
    if not lengths:
        raise FormatError("", "no hand keypoints in the input")
    if len(lengths) > 1:
        raise FormatError("", f"the inputs have different frame counts: {sorted(lengths)}")
    return Streams(time=time, fps=fps, points=points, poses=poses, source=", ".join(names))
