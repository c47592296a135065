"""Data flows one way: ``ontology/`` and ``queries/`` import nothing from ``ingest/`` or ``app/``, and
``ingest/`` nothing from ``app/`` (the web layer calls services, never the other way round)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from testdata import ROOT

FORBIDDEN = {"ontology": {"ingest", "app"}, "queries": {"ingest", "app"}, "ingest": {"app"}}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_import_of_a_later_step(package: str) -> None:
    files = sorted((ROOT / package).rglob("*.py"))
    assert files
    bad = {str(f.relative_to(ROOT)): sorted(_imports(f) & FORBIDDEN[package]) for f in files}
    assert {f: b for f, b in bad.items() if b} == {}
