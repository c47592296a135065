"""docker/: the image installs with `make install` and copies every package the project ships, and the
compose file wires the API processes and the workers to one Oxigraph server (TASKKB_STORE) and one
PostgreSQL queue (TASKKB_QUEUE) behind the proxy. (No Docker engine here.)"""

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
    for service in ("proxy", "taskkb", "worker", "oxigraph", "postgres"):
        assert re.search(rf"^  {service}:\s*(#.*)?$", text, re.M), service
    stores = re.findall(r"TASKKB_STORE:\s*(\S+)", text)
    assert stores and set(stores) == {"oxigraph+http://oxigraph:7878"}  # API and workers share one store
    queues = re.findall(r"TASKKB_QUEUE:\s*(\S+)", text)
    assert len(queues) == 2 and queues[0] == queues[1] and queues[0].startswith("postgresql://")
    assert '"--no-ingest"' in text and '"worker"' in text
    assert "--bind" in text and "0.0.0.0:7878" in text
    assert "server taskkb:8000" in (ROOT / "docker" / "nginx.conf").read_text()
