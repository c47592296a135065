"""Importers: real recording formats -> ``tracks/1``, through a mapping file.

Each importer reads one format into named streams (rigid-body poses, marker or keypoint points:
:class:`~ingest.parser.importers.mapping.Streams`); a ``mapping/1`` file says which stream is which
hand or object and the units (:mod:`ingest.parser.importers.mapping`), and :func:`convert` makes the
``tracks/1`` document, checked like any upload. The formats (:data:`IMPORTERS`):

- ``optitrack``: OptiTrack Motive rigid-body pose CSVs (the KTH handovers, :mod:`.optitrack`);
- ``c3d``: C3D marker files (Vicon, Qualisys, OptiTrack exports), via the ``c3d`` package (:mod:`.c3dfile`);
- ``rosbag``: ROS 1 and ROS 2 bags, ``tf``/``tf_static`` and ``geometry_msgs/PoseStamped`` topics, via
  ``rosbags`` (no ROS install; :mod:`.rosbag`);
- ``keypoints``: per-frame hand keypoint JSON of vision pipelines (MediaPipe Hands world landmarks,
  OpenPose) with object poses (:mod:`.keypoints`).

``kth`` keeps the KTH sample's mapping and grip forces (:mod:`.kth`).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from ingest.formats import FormatError, Tracks
from ingest.parser.importers.mapping import Mapping, Streams, build_tracks, load_mapping

__all__ = ["IMPORTERS", "MAPS", "read", "convert", "files_sha256"]

#: Format name -> the module whose ``read(inputs) -> Streams`` reads it (imported when used).
IMPORTERS: dict[str, str] = {
    "optitrack": "ingest.parser.importers.optitrack",
    "c3d": "ingest.parser.importers.c3dfile",
    "rosbag": "ingest.parser.importers.rosbag",
    "keypoints": "ingest.parser.importers.keypoints",
}
#: The mapping files shipped with taskkb.
MAPS = Path(__file__).with_name("maps")


def read(fmt: str, inputs: list[str | Path]) -> Streams:
    """Read a recording with the importer of ``fmt``.

    Parameters
    ----------
    fmt : str
        A key of :data:`IMPORTERS`.
    inputs : list of str or Path
        The recording's files or directories.

    Returns
    -------
    Streams

    Raises
    ------
    ingest.formats.FormatError
        An unknown format, or what the importer raises for a file it cannot read.

    Examples
    --------
    >>> read("vhs", [])
    Traceback (most recent call last):
        ...
    ingest.format_error.FormatError: from: unknown format 'vhs'; importers: optitrack, c3d, rosbag, keypoints
    """
    if fmt not in IMPORTERS:
        raise FormatError("from", f"unknown format {fmt!r}; importers: {', '.join(IMPORTERS)}")
    for item in inputs:
        if not Path(item).exists():
            raise FormatError("", f"{item}: no such file or directory")
    return importlib.import_module(IMPORTERS[fmt]).read(list(inputs))


def convert(fmt: str, inputs: list[str | Path], mapping: Mapping | str | Path) -> Tracks:
    """A recording as a validated ``tracks/1`` document.

    Parameters
    ----------
    fmt : str
        A key of :data:`IMPORTERS`.
    inputs : list of str or Path
    mapping : Mapping, or the path of a mapping file

    Returns
    -------
    ingest.formats.Tracks

    Raises
    ------
    ingest.formats.FormatError
        See :func:`read`, :func:`~ingest.parser.importers.mapping.load_mapping` and
        :func:`~ingest.parser.importers.mapping.build_tracks`.

    Examples
    --------
    >>> sorted(IMPORTERS)
    ['c3d', 'keypoints', 'optitrack', 'rosbag']
    """
    import hashlib

    if fmt not in IMPORTERS:
        read(fmt, inputs)  # the unknown-format error, before the mapping is read
    m = mapping if isinstance(mapping, Mapping) else load_mapping(mapping)
    streams = read(fmt, inputs)
    digest = hashlib.sha256(m.model_dump_json().encode()).hexdigest()
    source = {"importer": fmt, "files": streams.source or ", ".join(Path(p).name for p in inputs),
              "files_sha256": files_sha256(inputs), "mapping_sha256": digest}
    return build_tracks(streams, m, source)


def files_sha256(inputs: list[str | Path]) -> str:
    """One sha256 over the input files (each file's name and bytes, directories walked in name order).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "a.csv").write_text("x")
    >>> files_sha256([d]) == files_sha256([d / "a.csv"]), len(files_sha256([d]))
    (True, 64)
    """
    import hashlib

    h = hashlib.sha256()
    for item in inputs:
        p = Path(item)
        for f in sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p]:
            h.update(f.name.encode() + b"\0")
            with open(f, "rb") as fh:
                for chunk in iter(lambda fh=fh: fh.read(1 << 20), b""):
                    h.update(chunk)
    return h.hexdigest()
