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
    unknown = tmp_path / "unknown-field.json"  # segments/1 is strict about its top-level fields
    unknown.write_text(json.dumps({**json.loads(truth_files[0].read_text()), "demo_id": "bad-two", "colour": "red"}))
    code = main(["ingest", *map(str, truth_files), str(bad), str(unknown), "--data", str(data), "--processes", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{bad}: segments[3].motion: unknown motion 'juggle'" in err
    assert f"{unknown}: colour: unknown field" in err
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


def test_ingest_with_parser_settings_records_how_it_was_made(tmp_path: Path, capsys):
    """``taskkb convert`` then ``taskkb ingest --set``: the demonstration's graph says (PROV-O) which
    recording, importer, parser version, settings and rule table made it."""
    from testdata import KTH_SAMPLE

    from ingest.parser.importers import MAPS
    from ontology.store import open_store

    tracks, data = tmp_path / "kth.tracks.json", tmp_path / "data"
    assert main(["convert", "--from", "optitrack", str(KTH_SAMPLE), "--map", str(MAPS / "kth_handover.yaml"),
                 "-o", str(tracks)]) == 0
    assert main(["ingest", str(tracks), "--data", str(data), "--set", "min_duration=0.25"]) == 0
    assert main(["ingest", str(tracks), "--data", str(tmp_path / "other"), "--set", "min_duration=-1"]) == 2
    assert "min_duration" in capsys.readouterr().err
    store = open_store(str(data / "store"))
    try:
        rows = store.query("""PREFIX prov: <http://www.w3.org/ns/prov#> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
            SELECT ?label ?value ?version WHERE { GRAPH ?g { ?d prov:wasGeneratedBy ?run . ?run prov:used ?e ;
            prov:wasAssociatedWith ?agent . ?agent rdfs:label ?version . ?e rdfs:label ?label ; prov:value ?value } }""")
        used = {str(r["label"]): str(r["value"]) for r in rows.rows}
        versions = {str(r["version"]) for r in rows.rows}
    finally:
        store.close()
    assert versions == {"taskkb-parser/2"}
    assert json.loads(used["parser settings"])["min_duration"] == 0.25
    importer = json.loads(used["importer optitrack"])
    assert importer["importer"] == "optitrack" and len(importer["files_sha256"]) == 64
    assert used["rule table lack"].startswith("sha256:") and used["tracks/1"].startswith("sha256:")
    assert json.loads(used["calibrated contact distances"])["giver.right"]["source"] == "own"
