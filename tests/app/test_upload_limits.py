"""What one upload may hold is a setting (``max_frames`` ... ``max_json_depth``): from the settings
class (so the environment), from ``taskkb serve --limits FILE`` / ``--set-limit``, and a real server
started with lower caps refuses what the defaults accept, at the header (``.npz``: frames, hands) or in
the worker (JSON: frames), with the same 422 body, and stores nothing."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from live_server import free_port, settings, start_server
from testdata import EXAMPLES

from app.commands import CliError, limit_flags
from ingest.formats import parse_file, to_npz
from ingest.input_limits import InputLimits
from ontology.settings import Settings


def test_caps_are_settings_read_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TASKKB_MAX_FRAMES", "1234")
    monkeypatch.setenv("TASKKB_MAX_JSON_DEPTH", "40")
    caps = InputLimits.from_settings(Settings())
    assert (caps.frames, caps.depth, caps.hands) == (1234, 40, InputLimits().hands)
    monkeypatch.setenv("TASKKB_MAX_HANDS", "0")
    with pytest.raises(ValueError, match="max_hands"):
        Settings()


def test_limits_file_and_set_limit(tmp_path: Path) -> None:
    f = tmp_path / "caps.yaml"
    f.write_text("max_frames: 500\nmax_objects: 8\n")
    flags = limit_flags(str(f), ["max_frames=600"])
    assert flags == {"max_frames": "600", "max_objects": 8}
    assert Settings(**flags).max_frames == 600
    with pytest.raises(CliError, match="unknown upload cap 'max_legs'"):
        limit_flags(None, ["max_legs=4"])
    with pytest.raises(CliError, match="expected NAME=VALUE"):
        limit_flags(None, ["max_frames"])
    r = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--memory", "--port", str(free_port()),
                        "--set-limit", "max_frames=-3"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "max_frames" in r.stderr, r.stderr


def test_a_server_with_lower_caps_refuses_what_the_defaults_take() -> None:
    path = next(EXAMPLES.glob("*.tracks.json"))
    doc = parse_file(str(path))
    frames = len(doc.time)
    live = start_server(settings(max_frames=frames - 1, max_hands=len(doc.hands) - 1))
    try:
        with live.client() as c:
            graphs = c.get("/rdf-graphs").text if c.get("/rdf-graphs").status_code == 200 else ""
            # JSON: the header is fine, the worker counts the frames; with wait the same 422 as ever
            r = c.post("/demonstrations", params={"wait": "true"}, headers={**live.auth, "content-type": "application/json"},
                       content=json.dumps({**json.loads(path.read_text()), "hands": {}}).encode())
            assert r.status_code == 422 and r.json()["where"] == "time" and f"at most {frames - 1}" in r.json()["error"], r.text
            # the JSON header already says too many hands: refused at once, without wait
            r = c.post("/demonstrations", headers={**live.auth, "content-type": "application/json"},
                       content=path.read_bytes())
            assert r.status_code == 422 and r.json()["where"] == "hands" and "at most" in r.json()["error"], r.text
            # .npz: the frame count from the `time` member's header, nothing inflated
            r = c.post("/demonstrations", headers=live.auth, files={"file": ("d.npz", to_npz(doc), "application/octet-stream")})
            assert r.status_code == 422 and r.json()["where"] == "time" and "frames" in r.json()["error"], r.text
            assert c.get("/demonstrations").json()["total"] == 0
            assert (c.get("/rdf-graphs").text if c.get("/rdf-graphs").status_code == 200 else "") == graphs
    finally:
        live.stop()
