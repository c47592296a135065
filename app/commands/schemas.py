"""``taskkb schemas DIR``: write the JSON Schema of each input format (from the pydantic models)."""

from __future__ import annotations

import argparse
import json
import os

HELP = "write the JSON Schema files of tracks/1 and segments/1"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The output directory."""
    p.add_argument("outdir", help="directory to write <name>.schema.json into")


def run(args: argparse.Namespace) -> int:
    """Write ``<name>.schema.json`` of each input format."""
    from ingest.formats import json_schemas

    os.makedirs(args.outdir, exist_ok=True)
    for name, schema in json_schemas().items():
        with open(os.path.join(args.outdir, f"{name}.schema.json"), "w") as f:
            json.dump(schema, f, indent=1, sort_keys=True)
            f.write("\n")
    return 0
