"""Data flows one way: each step imports only the steps before it (its inputs), never those after.

The rule is the table in the README's architecture section (the fenced block after "Who imports
whom"): one line per step, ``step -> the steps it may import``; ``x.*`` stands for ``x`` and every step
under it. A step may always import its own modules. Every module of the tree belongs to the step with
the longest matching name, and every import inside it (module level or inside a function) is checked
against its step's line.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from testdata import ROOT

SOURCES = ("app", "ingest", "ontology", "queries")


def _rules() -> dict[str, set[str]]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"Who imports whom.*?```text\n(.*?)```", text, re.S)
    assert block, "the README's architecture section has no 'Who imports whom' block"
    rules: dict[str, set[str]] = {}
    for line in block.group(1).splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        step, _, allowed = line.partition("->")
        rules[step.strip()] = {a.strip() for a in allowed.split(",") if a.strip() and a.strip() != "(nothing)"}
    return rules


RULES = _rules()


def _step(module: str) -> str | None:
    """The step a module belongs to: the longest rule name equal to it or a prefix of it."""
    best = None
    for step in RULES:
        if (module == step or module.startswith(step + ".")) and (best is None or len(step) > len(best)):
            best = step
    return best


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}  # `from ingest import rdf` imports a module
    return {m for m in out if m.split(".")[0] in SOURCES}


MODULES = sorted(p for s in SOURCES for p in (ROOT / s).rglob("*.py"))


def test_every_module_has_a_step() -> None:
    assert [str(p.relative_to(ROOT)) for p in MODULES if _step(_module_name(p)) is None] == []


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_only_the_steps_before(path: Path) -> None:
    me = _step(_module_name(path))
    assert me is not None
    allowed = RULES[me] | {me}
    bad = sorted(f"{target} ({step})" for target in _imports(path)
                 if (step := _step(target)) is not None and not _allowed(step, allowed))
    assert bad == [], f"{_module_name(path)} ({me}) may import only {sorted(allowed)}"


def _allowed(step: str, allowed: set[str]) -> bool:
    return any(step == a or (a.endswith(".*") and (step == a[:-2] or step.startswith(a[:-1]))) for a in allowed)
