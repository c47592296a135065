"""C3D marker files (Vicon, Qualisys, OptiTrack exports) -> :class:`~ingest.parser.importers.mapping.Streams`.

Read with the ``c3d`` package (pure Python, PyPI). Every labelled 3D point is a point stream named
by its label (``POINT:LABELS``, trimmed); a point whose residual is negative is lost in that frame
(NaN). The frame rate is ``POINT:RATE`` and the length unit ``POINT:UNITS`` (``mm`` in most exports),
both overridable in the mapping. Analog channels (force plates) are not read.
"""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np

from ingest.formats import FormatError
from ingest.parser.importers.mapping import Streams

__all__ = ["read", "write"]

_UNITS = {"mm": "mm", "cm": "cm", "m": "m"}


def read(inputs: list[str | Path]) -> Streams:
    """Read one C3D file's labelled points.

    Parameters
    ----------
    inputs : list of str or Path
        Exactly one ``.c3d`` file.

    Returns
    -------
    Streams
        ``points`` by label, ``fps`` and ``length_unit`` from the file.

    Raises
    ------
    ingest.formats.FormatError
        Not one file, not a C3D file, or an unknown length unit.

    Notes
    -----
    O(frames * points).

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "two.c3d"
    >>> pts = np.zeros((3, 2, 3)); pts[:, 0, 0] = [0, 10, 20]; pts[1, 1] = np.nan  # mm; b lost at frame 1
    >>> write(path, ["a", "b"], pts, rate=100.0)
    >>> s = read([path])
    >>> s.fps, s.length_unit, s.points["a"][:, 0].tolist(), bool(np.isnan(s.points["b"][1]).all())
    (100.0, 'mm', [0.0, 10.0, 20.0], True)
    """
    import c3d

    if len(inputs) != 1:
        raise FormatError("", f"the c3d importer reads one file, got {len(inputs)}")
    path = Path(inputs[0])
    try:
        with open(path, "rb") as f, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "No analog data found": marker-only files are the usual case
            reader = c3d.Reader(f)
            labels = [str(x).strip() for x in reader.point_labels]
            rate = float(reader.point_rate)
            units_param = reader.get("POINT").get("UNITS") if reader.get("POINT") else None
            unit = units_param.string_value.strip().lower() if units_param is not None else "mm"
            frames = [pts for _, pts, _ in reader.read_frames()]
    except (OSError, ValueError, AssertionError, struct.error) as exc:
        raise FormatError("", f"{path.name}: not a readable C3D file: {exc}") from None
    if unit not in _UNITS:
        raise FormatError("", f"{path.name}: POINT:UNITS is {unit!r}; set length_unit in the mapping")
    arr = np.stack(frames) if frames else np.zeros((0, len(labels), 5))
    xyz = np.where(arr[:, :, 3:4] < 0, np.nan, arr[:, :, :3]).astype(float)
    points = {}
    for i, name in enumerate(labels[: xyz.shape[1]]):
        points[name or f"point{i + 1}"] = xyz[:, i, :]
    return Streams(fps=rate, points=points, length_unit=_UNITS[unit], source=path.name)


def write(path: str | Path, labels: list[str], points: np.ndarray, rate: float, units: str = "mm") -> None:
    """Write points as a C3D file (for fixtures and round trips): NaN points are written as lost.

    Parameters
    ----------
    path : str or Path
    labels : list of str
        One per point.
    points : ndarray, shape (N, P, 3)
        In ``units``; NaN where lost.
    rate : float
        Frames per second.
    units : str
        ``POINT:UNITS``.

    Notes
    -----
    O(N * P). Uses ``c3d.Writer``; the fixture of ``tests/ingest/parser/importers`` is made by it from
    a simulated demonstration (no licensed real C3D file is in the repository).
    """
    import c3d

    writer = c3d.Writer(point_rate=float(rate), point_units=f"{units:<4}")
    writer.set_point_labels(labels)
    frames = []
    for fr in np.asarray(points, dtype=float):
        out = np.zeros((fr.shape[0], 5), np.float32)
        lost = np.isnan(fr).any(axis=1)
        out[:, :3] = np.nan_to_num(fr)
        out[lost, 3] = -1.0
        frames.append((out, np.zeros((0, 0), np.float32)))
    writer.add_frames(frames)
    with open(path, "wb") as f, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        writer.write(f)
