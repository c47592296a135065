"""``taskkb graph FILE...``: learn the task graph and hierarchical task model of demonstrations of one task."""

from __future__ import annotations

import argparse
import gc
import os
import sys
from typing import TYPE_CHECKING

from app.commands import CliError, read_demonstration

if TYPE_CHECKING:
    from ingest.formats import Segments

HELP = "learn the task graph and hierarchical task model from demonstrations (segments/1 or tracks/1)"
FORMATS = ("json", "graphml", "dot", "svg", "png", "hddl", "temporal", "pddl21")
#: Formats written as DIR/domain.* and DIR/problem.*: export format of each (temporal = pddl21).
_PLANNING = {"hddl": "hddl", "temporal": "pddl21", "pddl21": "pddl21"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The demonstrations, the threshold, the method and the output."""
    p.add_argument("files", nargs="+", metavar="FILE", help="demonstrations of one task: segments/1 or tracks/1 (JSON or .npz)")
    p.add_argument("--min-support", type=float, default=1.0, metavar="S",
                   help="a before b when a starts first in at least this fraction of the demonstrations with both (0.5 < S <= 1; default 1: all)")
    p.add_argument("--min-node-support", type=float, default=0.5, metavar="S",
                   help="leave out nodes in fewer than this fraction of a variant's demonstrations (0 <= S <= 1; "
                        "default 0.5; 0 keeps every node)")
    p.add_argument("--variant", metavar="ID", help="the variant (parts joined by '+') to write; default the primary")
    p.add_argument("--method", choices=("hasse", "paper"), default="hasse",
                   help="hasse: transitive reduction of the precedence order (default); paper: the paper's Algorithm 1")
    p.add_argument("--format", choices=FORMATS, default="json", help="output format (default json)")
    p.add_argument("--picture", choices=("both", "graph", "tree"), default="both",
                   help="for svg/png: the task graph, the tree, or both side by side (default)")
    p.add_argument("-o", "--output", metavar="PATH",
                   help="output file (default stdout); for hddl and temporal (PDDL 2.1, alias pddl21) a directory")


def _load(path: str) -> Segments:
    from ingest.formats import Tracks

    doc = read_demonstration(path)
    if isinstance(doc, Tracks):
        from ingest.parser.segmentation import segment

        return segment(doc)
    return doc


def run(args: argparse.Namespace) -> int:
    """Learn the task model of the demonstrations and write it in the chosen format."""
    from ingest.taskgraph.variants import learn_variants, variant_model

    if not (0.5 < args.min_support <= 1.0):
        raise CliError(f"--min-support must be in (0.5, 1], got {args.min_support}")
    if not (0.0 <= args.min_node_support <= 1.0):
        raise CliError(f"--min-node-support must be in [0, 1], got {args.min_node_support}")
    if args.format == "png" and not args.output and sys.stdout.isatty():
        raise CliError("--format png writes a binary file: give -o FILE.png (or redirect stdout to a file)")
    if args.format in _PLANNING and not args.output:
        ext = "hddl" if args.format == "hddl" else "pddl"
        raise CliError(f"--format {args.format} needs -o DIR (it writes DIR/domain.{ext} and DIR/problem.{ext})")
    # Reading and learning make a few objects per segment and keep them all, none in a cycle: the
    # cyclic collector would only rescan them (40% of a 1000-file run), so it waits until the end.
    gc.disable()
    try:
        demos = [_load(p) for p in args.files]
        model = variant_model(learn_variants(demos, min_support=args.min_support, method=args.method,
                                             min_node_support=args.min_node_support), args.variant)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    except KeyError as exc:  # an unknown --variant
        raise CliError(f"--variant: {exc.args[0]}") from None
    finally:
        # Everything made meanwhile counts as new: the first young collection after enable() would
        # scan it all (7% of a 1000-file run). It is kept, so it goes straight to the oldest generation.
        gc.freeze()
        gc.unfreeze()
        gc.enable()
    from ingest import export  # networkx; matplotlib only inside export.png

    if args.format in _PLANNING:
        files = export.planning_files(model, _PLANNING[args.format])
        if os.path.exists(args.output) and not os.path.isdir(args.output):
            raise CliError(f"-o {args.output}: exists and is not a directory")
        os.makedirs(args.output, exist_ok=True)
        for name, text in files.items():
            with open(os.path.join(args.output, name), "w") as f:
                f.write(text)
        return 0
    if args.format in ("svg", "png"):
        data = export.svg(model, args.picture).encode() if args.format == "svg" else export.png(model, args.picture)
    else:
        data, _ = export.render(model, args.format)
    if args.output:
        with open(args.output, "wb") as f:
            f.write(data)
    else:
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
    return 0
