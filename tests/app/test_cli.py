"""``taskkb`` imports per command only what that command uses: each case runs the CLI in a fresh
interpreter and lists the heavy packages it loaded."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from testdata import BUNDLED, EXAMPLES

HEAVY = ("matplotlib", "fastapi", "uvicorn", "rdflib", "pyoxigraph", "networkx")

PROBE = """
import contextlib, io, json, sys
from app.cli import main
out = io.TextIOWrapper(io.BytesIO())
with contextlib.redirect_stdout(out):
    try:
        code = main(sys.argv[1:])
    except SystemExit as exc:  # --help
        code = exc.code
print(json.dumps({"code": code, "loaded": sorted({m.split('.')[0] for m in sys.modules})}))
"""


def loaded(*argv: str) -> tuple[int, set[str]]:
    """Exit code and top-level packages imported by ``taskkb argv`` in a fresh interpreter."""
    r = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=False, timeout=120)
    got = json.loads(r.stdout.strip().splitlines()[-1])
    return got["code"], set(got["loaded"])


@pytest.mark.parametrize("argv", [["--help"], ["segment", "--help"], ["graph", "--help"], ["serve", "--help"]])
def test_help_imports_nothing_heavy(argv: list[str]) -> None:
    code, mods = loaded(*argv)
    assert code == 0
    assert not mods & {*HEAVY, "pydantic", "numpy"}, mods & {*HEAVY, "pydantic", "numpy"}


def test_segment_imports_no_drawing_server_or_store() -> None:
    code, mods = loaded("segment", str(BUNDLED / "lack-sim-01.tracks.json"))
    assert code == 0
    assert "numpy" in mods
    assert not mods & set(HEAVY), mods & set(HEAVY)
    assert "pydantic_settings" not in mods  # the upload caps' defaults come without the settings class
    assert "pydantic" not in mods  # a plainly valid recording: msgspec in, msgspec out, no model built


def test_segment_of_a_bad_recording_names_the_field_as_the_model_does(tmp_path: Path) -> None:
    """A recording the msgspec reader hands over: the model's error, its JSON path, exit 2."""
    doc = json.loads((BUNDLED / "lack-sim-01.tracks.json").read_text())
    doc["fps"] = 0
    bad = tmp_path / "bad.tracks.json"
    bad.write_text(json.dumps(doc))
    r = subprocess.run([sys.executable, "-m", "app.cli", "segment", str(bad)], capture_output=True, text=True,
                       check=False, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == f"taskkb segment: {bad}: fps: Input should be greater than 0"


def test_graph_json_imports_no_drawing_server_or_store(tmp_path: Path) -> None:
    out = tmp_path / "model.json"
    code, mods = loaded("graph", *map(str, sorted(EXAMPLES.glob("*.truth.json"))[:3]), "-o", str(out))
    assert code == 0
    assert json.loads(out.read_text())["prm"]["labels"]
    assert not mods & {"matplotlib", "fastapi", "uvicorn", "rdflib", "pyoxigraph"}


def test_version_prints_the_installed_version_and_imports_nothing_heavy() -> None:
    from importlib.metadata import version

    done = subprocess.run([sys.executable, "-m", "app.cli", "--version"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == f"taskkb {version('taskkb')}"
    code, mods = loaded("--version")
    assert code == 0 and not mods & {*HEAVY, "pydantic", "numpy"}, mods & {*HEAVY, "pydantic", "numpy"}
