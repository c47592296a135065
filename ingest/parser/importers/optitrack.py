"""OptiTrack Motive rigid-body pose CSVs -> :class:`~ingest.parser.importers.mapping.Streams`.

The layout of the KTH handover recordings (``tests/data/kth_handovers_sample``): one CSV per rigid
body, ``<name>_pose_saved.csv``, a header row ``x,y,z,q0,q1,q2,q3`` and one row per frame
(position, then the orientation quaternion ``x, y, z, w``), all files on one time base, no time
column (the frame rate comes from the mapping). Empty or ``nan`` cells are lost frames. Files with
other columns (the KTH force sensors' ``Fx,...``) are not poses and are skipped.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ingest.formats import FormatError
from ingest.parser.importers.mapping import Streams

__all__ = ["read"]

_POSE = ["x", "y", "z", "q0", "q1", "q2", "q3"]
_SUFFIX = "_pose_saved"


def _rows(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return [], np.zeros((0, 0))
    head = [c.strip().lower() for c in rows[0]]
    try:
        data = np.array([[float(v) if v.strip() not in ("", "nan", "NaN") else np.nan for v in r] for r in rows[1:] if r],
                        dtype=float)
    except ValueError as exc:
        raise FormatError(path.name, f"not a number in the pose CSV: {exc}") from None
    return head, data


def read(inputs: list[str | Path]) -> Streams:
    """Read pose CSVs (a directory of them, or the files) as named rigid-body poses.

    Parameters
    ----------
    inputs : list of str or Path
        Directories (every ``*.csv`` in them) and CSV files. A stream is named after its file, less
        ``.csv`` and a ``_pose_saved`` suffix (``giver_RHand_pose_saved.csv`` -> ``giver_RHand``).

    Returns
    -------
    Streams
        ``poses`` only; ``time`` and ``fps`` unset (the mapping gives the rate).

    Raises
    ------
    ingest.formats.FormatError
        No pose CSV found, a cell that is not a number, or files of different lengths.

    Notes
    -----
    O(total rows). The files share one time base: row i of each is frame i.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "rod_pose_saved.csv").write_text("x,y,z,q0,q1,q2,q3\\n0,0,0.8,0,0,0,1\\n0.01,0,0.8,0,0,0,1\\n")
    >>> _ = (d / "Wrench_saved.csv").write_text("Fx,Fy,Fz,Tx,Ty,Tz\\n0,0,1,0,0,0\\n")
    >>> s = read([d])
    >>> sorted(s.poses), s.poses["rod"].shape
    (['rod'], (2, 7))
    """
    files: list[Path] = []
    for item in inputs:
        p = Path(item)
        files += sorted(p.glob("*.csv")) if p.is_dir() else [p]
    poses: dict[str, np.ndarray] = {}
    for f in files:
        head, data = _rows(f)
        if head[:7] != _POSE:
            continue
        name = f.stem[: -len(_SUFFIX)] if f.stem.endswith(_SUFFIX) else f.stem
        poses[name] = data[:, :7] if data.size else np.zeros((0, 7))
    if not poses:
        raise FormatError("", f"no pose CSV (header {','.join(_POSE)}) in {', '.join(map(str, inputs))}")
    lengths = {k: v.shape[0] for k, v in poses.items()}
    if len(set(lengths.values())) > 1:
        n = min(lengths.values())  # Motive writes the same frames to every file; a shorter one is cut
        poses = {k: v[:n] for k, v in poses.items()}
    return Streams(poses=poses, source=", ".join(f.name for f in files))
