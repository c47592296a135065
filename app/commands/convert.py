"""``taskkb convert --from FORMAT IN... --map MAP -o OUT.tracks.json``: a real recording as tracks/1.

The importer of FORMAT (``ingest.parser.importers.IMPORTERS``: optitrack, c3d, rosbag, keypoints)
reads the recording's streams; the mapping file (``mapping/1``, YAML or JSON) says which marker,
rigid body or keypoint is which hand or object, and the units. The document written is checked as an
upload is (``ingest.formats``: units, plausibility): a bad mapping or an implausible recording exits
with code 2 and writes nothing.
"""

from __future__ import annotations

import argparse
import os
import sys

from app.commands import CliError

HELP = "convert a recording (OptiTrack CSV, C3D, ROS bag, keypoint JSON) to tracks/1 with a mapping file"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The format, the inputs, the mapping and the output."""
    p.add_argument("--from", dest="fmt", required=True, metavar="FORMAT",
                   help="optitrack | c3d | rosbag | keypoints")
    p.add_argument("inputs", nargs="+", metavar="IN", help="the recording's files or directories")
    p.add_argument("--map", required=True, metavar="MAP", help="mapping/1 file (.yaml, .yml or .json)")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="the tracks/1 file to write (.json, or .npz)")


def run(args: argparse.Namespace) -> int:
    """Convert, validate and write; print a one-line summary to stderr."""
    from ingest.formats import FormatError, to_npz
    from ingest.parser.importers import convert

    try:
        tracks = convert(args.fmt, args.inputs, args.map)
    except FormatError as exc:
        raise CliError(f"{exc.where + ': ' if exc.where else ''}{exc.reason}") from None
    except OSError as exc:
        raise CliError(str(exc)) from None
    data = to_npz(tracks) if args.output.endswith(".npz") else (
        tracks.model_dump_json(exclude_none=True).encode() + b"\n")
    tmp = f"{args.output}.tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, args.output)
    a = tracks.arrays
    print(f"{args.output}: {tracks.demo_id}, {a.time.size} frames, {float(a.time[-1] - a.time[0]):.2f} s, "
          f"{len(tracks.hands)} hands, {len(tracks.objects)} objects", file=sys.stderr)
    return 0
