"""Read-side services the HTTP routes call, one module per resource (parallel to ``app/routes``).

Every read is a canned query in ``queries/*.rq`` with bound parameters; the helpers below turn the
rows' RDF terms into the plain values the response models (``app/models``) hold.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime

from rdflib.term import Node

from ontology.vocab import TKB

#: The role individuals of the TBox by the names the API uses.
ROLE_NAMES = {str(TKB.MainRole): "main", str(TKB.AssistantRole): "assistant", str(TKB.JointRole): "joint"}


def local_name(term: Node | None) -> str | None:
    """The local name of a tkb: IRI (``tkb:hold`` -> ``hold``)."""
    if term is None:
        return None
    return str(term).rsplit("#", 1)[-1]


def role_name(term: Node | None) -> str:
    """A role individual's API name (``tkb:MainRole`` -> ``main``), else its local name."""
    return ROLE_NAMES.get(str(term), local_name(term) or "")


def text(row: dict[str, Node], key: str) -> str | None:
    """A row's value as a string, None when unbound."""
    v = row.get(key)
    return None if v is None else str(v)


def number(row: dict[str, Node], key: str) -> float:
    """A row's (bound) numeric literal as a float."""
    return float(row[key].toPython())  # type: ignore[union-attr]


def integer(row: dict[str, Node], key: str) -> int:
    """A row's (bound) numeric literal as an int."""
    return int(row[key].toPython())  # type: ignore[union-attr]


def instant(row: dict[str, Node], key: str) -> datetime | None:
    """A row's xsd:dateTime as a timezone-aware datetime (a time without a zone is UTC, as the writer
    wrote it); None when unbound or not a date-time."""
    v = row.get(key)
    value = v.toPython() if v is not None and hasattr(v, "toPython") else None
    if not isinstance(value, datetime):
        return None
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)


def points(row: dict[str, Node]) -> list[list[float]]:
    """A row's ``?points`` (a JSON array of x y z points), empty when unbound."""
    return json.loads(str(row["points"])) if "points" in row else []
