"""``taskkb schemas DIR``: write the JSON Schema of each input format (from the pydantic models)."""

from __future__ import annotations

import argparse
import json
import os

HELP = "write the JSON Schema files of tracks/1, segments/1, the parser settings and importer mappings"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The output directory."""
    p.add_argument("outdir", help="directory to write <name>.schema.json into")


def run(args: argparse.Namespace) -> int:
    """Write ``<name>.schema.json`` of each input format."""
    os.makedirs(args.outdir, exist_ok=True)
    for name, schema in all_schemas().items():
        with open(os.path.join(args.outdir, f"{name}.schema.json"), "w") as f:
            json.dump(schema, f, indent=1, sort_keys=True)
            f.write("\n")
    return 0


def all_schemas() -> dict[str, dict]:
    """Every committed schema: the input formats, ``parser-settings`` (a settings file, ``--config``)
    and ``mapping-1`` (an importer's mapping file)."""
    from ingest.formats import json_schemas
    from ingest.parser.importers.mapping import Mapping
    from ingest.parser.state_variables import ParserConfig

    return {**json_schemas(), "parser-settings": ParserConfig.json_schema(), "mapping-1": Mapping.model_json_schema()}
