"""The examples in the algorithm modules' docstrings run and give what they say (``doctest``).

Every module of the method's packages (parser, semantic model, task graph, exports) is documented
like networkx's ``algorithms/dag.py``: each public function says what it computes and shows it on a
small example; this runs those examples, one test per module.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

PACKAGES = ["ingest.parser", "ingest.semantic", "ingest.taskgraph", "ingest.export"]


def _modules() -> list[str]:
    out = list(PACKAGES)  # the packages themselves too: ingest.export's __init__ holds render()
    for name in PACKAGES:
        pkg = importlib.import_module(name)
        out += [m.name for m in pkgutil.walk_packages(pkg.__path__, prefix=name + ".")]
    return sorted(out)


@pytest.mark.parametrize("module", _modules())
def test_docstring_examples_run(module: str) -> None:
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{module}: {result.failed} of {result.attempted} doctest examples failed"
