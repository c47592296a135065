"""docker/: the image installs with `make install` and copies every package the project ships, and the
compose file wires taskkb to an Oxigraph server through TASKKB_STORE. (No Docker engine here.)"""

from __future__ import annotations

import re
import tomllib

from testdata import ROOT


def test_dockerfile_runs_make_install_and_copies_every_package() -> None:
    text = (ROOT / "docker" / "Dockerfile").read_text()
    assert re.search(r"^RUN make install\b", text, re.M)
    copied = set(re.findall(r"^COPY (\S+) ", text, re.M))
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    packages = {p.rstrip("*") for p in project["tool"]["setuptools"]["packages"]["find"]["include"]}
    assert packages <= copied, packages - copied
    assert "pyproject.toml" in text and "Makefile" in text


def test_compose_points_taskkb_at_the_oxigraph_service() -> None:
    text = (ROOT / "docker" / "compose.yaml").read_text()
    assert re.search(r"^\s+oxigraph:\s*$", text, re.M) and re.search(r"^\s+taskkb:\s*$", text, re.M)
    m = re.search(r"TASKKB_STORE:\s*(\S+)", text)
    assert m and m.group(1) == "http://oxigraph:7878"
    assert "--bind" in text and "0.0.0.0:7878" in text
