"""The algorithm modules are documented like networkx's ``algorithms/dag.py``, and their examples run.

Every module of the method's packages (parser, semantic model, task graph, exports) declares its
public API in ``__all__``, and every public function and class in it says what it computes; the
examples in those docstrings run here with ``doctest`` (one test per module), and so do the examples
in the store, vocabulary and query modules.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil

import pytest

ALGORITHMS = ["ingest.parser", "ingest.semantic", "ingest.taskgraph", "ingest.export"]
DOCUMENTED = [*ALGORITHMS, "ingest", "ontology", "queries", "app"]


def _modules(packages: list[str]) -> list[str]:
    out = list(packages)  # the packages themselves too: ingest.export's __init__ holds render()
    for name in packages:
        pkg = importlib.import_module(name)
        out += [m.name for m in pkgutil.walk_packages(pkg.__path__, prefix=name + ".")]
    return sorted(set(out))


@pytest.mark.parametrize("module", _modules(DOCUMENTED))
def test_docstring_examples_run(module: str) -> None:
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{module}: {result.failed} of {result.attempted} doctest examples failed"


def _is_package(module: str) -> bool:
    return hasattr(importlib.import_module(module), "__path__")


@pytest.mark.parametrize("module", [m for m in _modules(ALGORITHMS) if not _is_package(m)])
def test_algorithm_module_declares_and_documents_its_api(module: str) -> None:
    mod = importlib.import_module(module)
    assert mod.__doc__, f"{module} has no module docstring"
    public = getattr(mod, "__all__", None)
    assert public, f"{module} has no __all__"
    # a class's own docstring, not one inherited from its base (pydantic's BaseModel has one)
    undocumented = [name for name in public
                    if (inspect.isfunction(obj := getattr(mod, name)) or inspect.isclass(obj))
                    and not (vars(obj).get("__doc__") if inspect.isclass(obj) else obj.__doc__)]
    assert undocumented == []
    examples = sum(len(t.examples) for t in doctest.DocTestFinder().find(mod))
    assert examples > 0, f"{module} shows no example"
