"""The committed JSON Schema files are the pydantic models' own (regenerate: `make schemas`)."""

from __future__ import annotations

import json

from testdata import ROOT

from ingest.formats import json_schemas


def test_committed_schemas_match_the_models() -> None:
    for name, schema in json_schemas().items():
        committed = json.loads((ROOT / "schemas" / f"{name}.schema.json").read_text())
        assert committed == schema, f"schemas/{name}.schema.json is stale: run `make schemas`"


def test_schemas_name_the_format_tags() -> None:
    schemas = json_schemas()
    assert schemas["tracks-1"]["properties"]["format"]["const"] == "tracks/1"
    assert schemas["segments-1"]["properties"]["format"]["const"] == "segments/1"
    assert "segments" in schemas["segments-1"]["required"]


def test_committed_settings_and_mapping_schemas_match_the_models() -> None:
    from app.commands.schemas import all_schemas

    for name in ("parser-settings", "mapping-1"):
        committed = json.loads((ROOT / "schemas" / f"{name}.schema.json").read_text())
        assert committed == all_schemas()[name], f"schemas/{name}.schema.json is stale: run `make schemas`"
