"""``taskkb ingest FILE...``: many files with a progress bar; bad files reported, exit 2, nothing of them written."""

from __future__ import annotations

import json
from pathlib import Path

from app.cli import main
from queries import loader


def _demo_ids(data: Path) -> list[str]:
    from ontology.store import open_store

    store = open_store(str(data / "store"))
    try:
        return sorted(str(r["demo_id"]) for r in loader.run(store, "demonstrations").rows)
    finally:
        store.close()


def test_ingest_files_and_report_bad_ones(tmp_path: Path, truth_files, capsys):
    data = tmp_path / "data"
    bad = tmp_path / "bad.json"
    doc = json.loads(truth_files[0].read_text())
    doc["demo_id"] = "bad-one"
    doc["segments"][3]["motion"] = "juggle"
    bad.write_text(json.dumps(doc))
    code = main(["ingest", *map(str, truth_files), str(bad), "--data", str(data), "--processes", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{bad}: segments[3].motion: unknown motion 'juggle'" in err
    ids = sorted(json.loads(p.read_text())["demo_id"] for p in truth_files)
    assert _demo_ids(data) == ids  # the good files went in, the bad one did not

    # again, with everything already there: nothing new, success
    assert main(["ingest", *map(str, truth_files), "--data", str(data)]) == 0
    assert _demo_ids(data) == ids


def test_conflict_needs_replace(tmp_path: Path, truth_files, capsys):
    data = tmp_path / "data"
    assert main(["ingest", str(truth_files[0]), "--data", str(data)]) == 0
    doc = json.loads(truth_files[0].read_text())
    doc["segments"][2]["end"] += 0.01
    changed = tmp_path / "changed.json"
    changed.write_text(json.dumps(doc))
    assert main(["ingest", str(changed), "--data", str(data)]) == 2
    assert "--replace" in capsys.readouterr().err
    assert main(["ingest", str(changed), "--data", str(data), "--replace"]) == 0
    assert main(["ingest", str(tmp_path / "missing.json"), "--data", str(data)]) == 2
