"""The KTH human-human handover data (Khanna, Björkman, Smith, RO-MAN 2023) as ``tracks/1``.

Input: a ``handover_sample`` directory of Motive CSVs at 120 Hz (see
``tests/data/kth_handovers_sample/PROVENANCE.md``): ``{giver,taker}_{L,R}Hand_pose_saved.csv`` and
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

from ingest.formats import Tracks

__all__ = ["FPS", "grip_forces", "load_kth"]

#: The Motive capture rate of the KTH recordings, frames per second.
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
    """Grip force per frame of the giver's and the taker's handle: −Fz of its force sensor.

    Parameters
    ----------
    directory : str or Path
        A ``handover_sample`` directory with ``Wrench_giver_saved.csv`` and ``Wrench_taker_saved.csv``
        (columns ``Fx,Fy,Fz,Tx,Ty,Tz``).

    Returns
    -------
    dict of str to ndarray
        ``"giver"`` and ``"taker"`` -> newtons per frame (NaN for an empty cell).

    Raises
    ------
    OSError
        If a file is missing.

    Notes
    -----
    O(N). Not used by the parser: the forces show when each side holds the baton, a check of the
    parser's handover on this data (``tests/ingest/parser/test_segmentation.py``).

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for who, fz in (("giver", -18.9), ("taker", -0.2)):
    ...     _ = (d / f"Wrench_{who}_saved.csv").write_text(f"Fx,Fy,Fz,Tx,Ty,Tz\\n0,0,{fz},0,0,0\\n")
    >>> {k: v.tolist() for k, v in grip_forces(d).items()}
    {'giver': [18.9], 'taker': [0.2]}
    >>> shutil.rmtree(d)
    """
    d = Path(directory)
    return {who: -_read(d / f"Wrench_{who}_saved.csv")[:, 2] for who in ("giver", "taker")}


def load_kth(directory: str | Path, baton_length: float = 0.45, demo_id: str = "kth-handover-sample") -> Tracks:
    """A KTH handover sample directory as a validated ``tracks/1`` document.

    The ``optitrack`` importer with the shipped mapping ``maps/kth_handover.yaml``: each of the four
    hands (giver/taker x left/right) is one keypoint, the hand segment's origin (null where Motive
    lost it). The baton is the segment of ``baton_length`` along its local x axis, centred on its
    position; the table is a static 3 m x 3 m support rectangle 1.5 cm below the baton's lowest end
    point at rest. The taker is the main agent, the giver the assistant; times are ``i / FPS``.

    Parameters
    ----------
    directory : str or Path
        A ``handover_sample`` directory: ``baton_pose_saved.csv`` and
        ``{giver,taker}_{L,R}Hand_pose_saved.csv`` (columns ``x,y,z,q0,q1,q2,q3``, metres,
        quaternion x, y, z, w).
    baton_length : float
        Metres.
    demo_id : str

    Returns
    -------
    ingest.formats.Tracks
        Task ``handover``; objects ``baton`` (part) and ``table`` (support).

    Raises
    ------
    ingest.formats.FormatError
        If a file is missing or the data do not make a valid ``tracks/1`` document.

    Notes
    -----
    O(N). The data: Khanna, Björkman, Smith, "A multimodal data set of human handovers with design
    implications for human-robot handovers", RO-MAN 2023.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> rows = "x,y,z,q0,q1,q2,q3\\n0,0,0.8,0,0,0,1\\n0.01,0,0.8,0,0,0,1\\n"  # identity rotation
    >>> for name in ["baton"] + [f"{w}_{s}Hand" for w in ("giver", "taker") for s in "LR"]:
    ...     _ = (d / f"{name}_pose_saved.csv").write_text(rows)
    >>> tracks = load_kth(d)
    >>> sorted(tracks.hands), tracks.agents["taker"].role
    (['giver.left', 'giver.right', 'taker.left', 'taker.right'], 'main')
    >>> tracks.arrays.objects["baton"][0].round(3).tolist()  # along x, centred on the pose
    [[-0.225, 0.0, 0.8], [0.225, 0.0, 0.8]]
    >>> shutil.rmtree(d)
    """
    from ingest.parser.importers import MAPS, convert
    from ingest.parser.importers.mapping import load_mapping

    mapping = load_mapping(MAPS / "kth_handover.yaml")
    baton = mapping.objects["baton"].model_copy(update={"length": baton_length})
    mapping = mapping.model_copy(update={"demo_id": demo_id, "objects": {**mapping.objects, "baton": baton}})
    return convert("optitrack", [directory], mapping)
