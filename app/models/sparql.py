"""Documentation models of the SPARQL 1.1 Protocol answers (``/sparql``)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict


class SparqlJsonResults(BaseModel):
    """The SPARQL 1.1 Query Results JSON Format (SELECT or ASK), for documentation only."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"head": {"vars": ["name"]}, "results": {"bindings": [{"name": {"type": "literal", "value": "hold_table_top"}}]}}]})

    head: dict[str, Any]
    results: dict[str, Any] | None = None
    boolean: bool | None = None
