"""``taskkb simulate OUTDIR --count N --seed S [--legs 2|4] [--noise MM]``: simulated LACK demonstrations.

The bundled demonstrations (``ingest/bundled/``) are made with
``taskkb simulate ingest/bundled --count 4 --seed 1 --leg-order alternate``.
"""

from __future__ import annotations

import argparse
import json
import os

from app.commands import CliError

HELP = "write simulated LACK demonstrations (tracks/1) with their ground truth (segments/1)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The output directory, how many, the seed and the noise."""
    p.add_argument("outdir", help="directory for <id>.tracks.json and <id>.truth.json")
    p.add_argument("--count", type=int, default=1, help="number of demonstrations (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first demonstration; the next ones count up")
    p.add_argument("--legs", type=int, default=2, choices=(2, 4), help="legs per table (2 or 4)")
    p.add_argument("--noise", type=float, default=3.0, help="keypoint noise, mm (default 3)")
    p.add_argument("--prefix", default="lack-sim", help="demo id prefix (default lack-sim)")
    p.add_argument("--leg-order", choices=("random", "alternate"), default="random",
                   help="random per seed, or alternate (ascending for even k, descending for odd k)")


def run(args: argparse.Namespace) -> int:
    """Write simulated LACK recordings with their ground truth."""
    from ingest.parser.simulate import simulate

    if args.count < 1:
        raise CliError("--count must be at least 1")
    if args.noise < 0:
        raise CliError("--noise must be >= 0")
    os.makedirs(args.outdir, exist_ok=True)
    for k in range(args.count):
        seed = args.seed + k
        demo_id = f"{args.prefix}-{seed:02d}"
        order = None
        if args.leg_order == "alternate":
            order = list(range(args.legs)) if k % 2 == 0 else list(reversed(range(args.legs)))
        tracks, truth = simulate(seed, legs=args.legs, noise_mm=args.noise, demo_id=demo_id, leg_order=order)
        for suffix, doc in ((".tracks.json", tracks), (".truth.json", truth)):
            with open(os.path.join(args.outdir, demo_id + suffix), "w") as f:
                json.dump(doc, f, separators=(",", ":"))
                f.write("\n")
        print(os.path.join(args.outdir, demo_id))
    return 0
