"""Where the test fixtures are: ``tests/data/`` in the repository, each source with its licence
(``tests/data/README.md``). A module of its own (not conftest) so that test files can import it by
a name no other conftest.py shadows."""

from __future__ import annotations

from pathlib import Path

from ingest.formats import Demonstration, parse_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
EXAMPLES = DATA / "examples"
KTH_SAMPLE = DATA / "kth_handovers_sample" / "handover_sample"
SOMA = DATA / "soma"
W3C = DATA / "w3c"
BUNDLED = ROOT / "ingest" / "bundled"


def load(path: Path) -> Demonstration:
    """A tracks/1 or segments/1 file, validated."""
    return parse_file(str(path))
