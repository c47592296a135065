"""Recordings in the importers' formats as uploads: multipart `file` part(s) + `mapping` part with
`?format=` (or a `format` field), converted by the worker over a real server; a bad mapping is a 422
naming the field (at once when the mapping itself is invalid; via the job when the recording lacks a
stream it names), and nothing is stored."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from live_server import Live, settings, start_server
from testdata import DATA

from ingest.parser.importers import MAPS
from ingest.parser.importers.import_bundle import SUFFIX
from ingest.upload_header import IMPORT_SUFFIX

IMPORTERS = DATA / "importers"
KTH = DATA / "kth_handovers_sample" / "handover_sample"


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[Live]:
    live = start_server(settings(store=None, data_dir=str(tmp_path_factory.mktemp("import-data"))))
    yield live
    live.stop()


def _parts(mapping: Path | tuple[str, bytes], *files: Path) -> list[tuple[str, tuple[str, bytes, str]]]:
    name, data = (mapping.name, mapping.read_bytes()) if isinstance(mapping, Path) else mapping
    return [("mapping", (name, data, "application/yaml")),
            *(("file", (f.name, f.read_bytes(), "application/octet-stream")) for f in files)]


def _job(c, job_id: str) -> dict:
    for _ in range(1200):
        job = c.get(f"/jobs/{job_id}").json()
        if job["state"] in ("done", "failed"):
            return job
        time.sleep(0.05)
    raise AssertionError(job)


def test_the_suffix_is_one_name() -> None:
    assert SUFFIX == IMPORT_SUFFIX


@pytest.mark.parametrize("fmt,mapping,files", [
    ("c3d", IMPORTERS / "sim_c3d.yaml", [IMPORTERS / "sim.c3d"]),
    ("rosbag", IMPORTERS / "sim_rosbag.yaml", sorted((IMPORTERS / "sim_ros2").iterdir())),  # a ROS 2 bag: two files
    ("optitrack", MAPS / "kth_handover.yaml", sorted(KTH.glob("*_pose_saved.csv"))),  # one CSV per rigid body
])
def test_an_importer_upload_is_converted_and_stored(server: Live, fmt: str, mapping: Path, files: list[Path]) -> None:
    with server.client() as c:
        r = c.post("/demonstrations", params={"format": fmt, "wait": "true", "timeout": 300}, headers=server.auth,
                   files=_parts(mapping, *files), timeout=300)
        assert r.status_code == 201, r.text
        demo = r.json()["demo_id"]
        detail = c.get(f"/demonstrations/{demo}").json()
        assert detail["format"] == "tracks/1" and detail["segments"], detail
        # the same parts again: the same bytes, the same (done) job
        again = c.post("/demonstrations", params={"format": fmt}, headers=server.auth, files=_parts(mapping, *files), timeout=300)
        assert again.status_code == 202 and again.json()["job"] == r.json()["job"], again.text
        # kept for a re-parse: as the tracks it became
        reparse = c.post(f"/tasks/{detail['task']}/reparse", headers=server.auth).json()
        assert demo in [j["demo_id"] for j in reparse["jobs"]], reparse
        assert all(_job(c, j["job"])["state"] == "done" for j in reparse["jobs"])


def test_a_mapping_naming_a_missing_marker_is_422_naming_it(server: Live) -> None:
    text = (IMPORTERS / "sim_c3d.yaml").read_text().replace("demo_id: sim-c3d", "demo_id: sim-c3d-bad")
    bad = ("bad.yaml", text.replace("h1.left.wrist,", "h1.left.wristband,").encode())
    with server.client() as c:
        before = c.get("/demonstrations").json()["total"]
        r = c.post("/demonstrations", params={"format": "c3d", "wait": "true"}, headers=server.auth,
                   files=_parts(bad, IMPORTERS / "sim.c3d"))
        assert r.status_code == 422, r.text
        err = r.json()
        assert err["where"] == "hands.h1.left.keypoints" and "'h1.left.wristband'" in err["reason"], err
        assert "h1.left.wrist" in err["reason"]  # the recording's streams are listed
        # without wait: accepted, and the job fails with that body
        r = c.post("/demonstrations", data={"format": "c3d"}, headers=server.auth, files=_parts(bad, IMPORTERS / "sim.c3d"))
        assert r.status_code == 202, r.text
        job = _job(c, r.json()["job"])
        assert job["state"] == "failed" and job["problem"] == {"status": 422, "where": err["where"], "reason": err["reason"]}
        assert "/tmp" not in job["error"] and "taskkb-import" not in job["error"]
        assert c.get("/demonstrations").json()["total"] == before
        assert c.get("/demonstrations/sim-c3d-bad").status_code == 404


def test_bad_importer_requests_are_422_at_once(server: Live) -> None:
    good = IMPORTERS / "sim_c3d.yaml"
    invalid = ("m.yaml", good.read_text().replace("agents:", "agentz:").encode())
    cases = [  # (params, parts, where, words)
        ({"format": "vhs"}, _parts(good, IMPORTERS / "sim.c3d"), "format", "optitrack"),
        ({}, _parts(good, IMPORTERS / "sim.c3d"), "format", "?format="),
        ({"format": "c3d"}, _parts(good)[1:] + [("file", ("sim.c3d", b"x", "application/octet-stream"))], "mapping", "mapping/1"),
        ({"format": "c3d"}, _parts(good), "file", "no recording"),
        ({"format": "c3d"}, _parts(invalid, IMPORTERS / "sim.c3d"), "mapping.agents", "mapping m.yaml"),
    ]
    with server.client() as c:
        before = c.get("/health").json()["jobs"]
        for params, parts, where, words in cases:
            r = c.post("/demonstrations", params=params, headers=server.auth, files=parts)
            assert r.status_code == 422 and r.json()["where"] == where and words in r.json()["error"], (params, r.text)
        r = c.post("/demonstrations", params={"format": "c3d"}, headers={**server.auth, "content-type": "application/json"},
                   content=b"{}")
        assert r.status_code == 415 and r.json()["where"] == "format", r.text
        assert c.get("/health").json()["jobs"] == before  # nothing queued
