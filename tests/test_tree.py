"""The tree tells a reader where each change belongs: no module name appears twice, except the
per-resource parallels (``app/routes``, ``app/services``, ``app/models``) and the per-command modules
of ``app/commands``; and the README's architecture map names every module of the source tree."""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

from testdata import ROOT

SOURCES = ("app", "ingest", "ontology", "queries")
PARALLELS = {"app/routes", "app/services", "app/models"}
EXEMPT = {"app/commands"}


def _modules() -> list[Path]:
    return sorted(p.relative_to(ROOT) for s in SOURCES for p in (ROOT / s).rglob("*.py"))


def test_no_module_name_appears_twice() -> None:
    homes: dict[str, list[str]] = defaultdict(list)
    for path in _modules():
        folder = path.parent.as_posix()
        if path.name == "__init__.py" or folder in EXEMPT:
            continue
        homes[path.stem].append("parallel" if folder in PARALLELS else path.as_posix())
    # A name may be shared by the parallels (one resource) and by no other module; a package counts
    # as a module of its folder's name.
    for pkg in {p.parent for p in _modules() if p.name == "__init__.py" and p.parent.as_posix() not in SOURCES}:
        homes[pkg.name].append(pkg.as_posix() + "/")
    twice = {name: where for name, where in homes.items() if len([w for w in where if w != "parallel"])
             + (1 if "parallel" in where else 0) > 1}
    assert twice == {}


def _mapped_paths(block: str) -> set[str]:
    """The module paths the map names. A path that starts at a source folder is taken as it is and
    sets the folder that the relative names after it (``geometry.py``, ``backends/remote.py``) are in:
    a folder (``ingest/parser/``) itself, a module (``ontology/store.py``) its folder."""
    named: set[str] = set()
    folder = ""
    for token in re.findall(r"[\w./*]+", block):
        rooted = token.split("/")[0] in SOURCES and "/" in token
        if token.endswith("/") and rooted:
            folder = token
        elif token.endswith(".py"):
            named.add(token if rooted else folder + token)
            if rooted:
                folder = token.rsplit("/", 1)[0] + "/"
    return named


def test_readme_map_names_every_module() -> None:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Architecture", 1)[1].split("\n## ", 1)[0]
    block = section.split("```", 2)[1]
    named = _mapped_paths(block)
    modules = {p.as_posix() for p in _modules() if p.name != "__init__.py"}
    assert sorted(modules - named) == [], "modules the README's map does not name"
    assert sorted(named - modules - {p.as_posix() for p in _modules()}) == [], "the map names modules that do not exist"
