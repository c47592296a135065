"""`taskkb query` and `taskkb export` on an on-disk store and on the remote store."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from abox import demo_abox
from rdflib import BNode, Dataset, Graph, URIRef
from rdflib.graph import DATASET_DEFAULT_GRAPH_ID
from rdflib.namespace import OWL, RDF

from app.cli import main as cli
from ontology.backends.remote import RemoteStore
from ontology.store import open_store
from ontology.vocab import BASE, TBOX_GRAPH, TKB, demo_graph, task_graph

Q = "PREFIX tkb: <https://taskkb.org/ont/taskkb#> SELECT ?o ?m ?s WHERE { ?o tkb:motion ?m ; tkb:startTime ?s } ORDER BY ?s"


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.delenv("TASKKB_STORE", raising=False)
    s = open_store(None, str(tmp_path))
    s.put_graphs(demo_abox())
    s.close()
    return tmp_path


def test_query_table_json_csv(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli(["query", Q, "--data", str(data_dir)]) == 0
    out = capsys.readouterr().out
    assert "tkb:screw" in out and "(3 rows)" in out
    assert cli(["query", Q, "--data", str(data_dir), "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["head"]["vars"] == ["o", "m", "s"]
    assert [b["m"]["value"] for b in doc["results"]["bindings"]] == [str(TKB.handover), str(TKB.hold), str(TKB.screw)]
    assert cli(["query", Q, "--data", str(data_dir), "--format", "csv"]) == 0
    rows = list(csv.reader(io.StringIO(capsys.readouterr().out)))
    assert rows[0] == ["o", "m", "s"] and [float(r[2]) for r in rows[1:]] == [2.0, 5.0, 6.0]


def test_query_select_star_columns_in_order_of_appearance(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    star = "PREFIX tkb: <https://taskkb.org/ont/taskkb#> SELECT * WHERE { ?o tkb:startTime ?s ; tkb:motion ?m }"
    for fmt in ("csv", "json", "table"):
        assert cli(["query", star, "--data", str(data_dir), "--format", fmt]) == 0
        out = capsys.readouterr().out
        head = json.loads(out)["head"]["vars"] if fmt == "json" else out.splitlines()[0].replace(",", " ").split()
        assert head == ["o", "s", "m"], fmt


def test_query_construct_as_turtle_and_ask(data_dir: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    f = tmp_path / "q.rq"
    f.write_text("PREFIX tkb: <https://taskkb.org/ont/taskkb#> CONSTRUCT { ?o a tkb:Screwing } WHERE { ?o tkb:motion tkb:screw ; tkb:startTime ?s }")
    assert cli(["query", f"@{f}", "--data", str(data_dir), "--format", "turtle"]) == 0
    g = Graph().parse(data=capsys.readouterr().out, format="turtle")
    assert len(g) == 1
    assert cli(["query", "ASK { GRAPH ?g { ?s ?p ?o } }", "--data", str(data_dir)]) == 0
    assert capsys.readouterr().out.strip() == "true"


@pytest.mark.parametrize("argv, needle", [
    (["query", "SELECT ?x WHERE {"], "syntax error"),
    (["query", Q, "--format", "turtle"], "CONSTRUCT"),
    (["query", "@/nonexistent.rq"], "cannot read"),
])
def test_query_errors_exit_2(data_dir: Path, capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    assert cli([*argv, "--data", str(data_dir)]) == 2
    assert needle in capsys.readouterr().err


def test_missing_store_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("TASKKB_STORE", raising=False)
    assert cli(["export", "--data", str(tmp_path / "none")]) == 2
    assert "no knowledge base" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["trig", "nquads"])
def test_export(data_dir: Path, capsysbinary: pytest.CaptureFixture[bytes], fmt: str) -> None:
    assert cli(["export", "--data", str(data_dir), "--format", fmt]) == 0
    out = capsysbinary.readouterr().out
    ds = Dataset()
    ds.parse(data=out, format=fmt)
    names = {str(g.identifier) for g in ds.graphs() if len(g) and str(g.identifier) != str(DATASET_DEFAULT_GRAPH_ID)}
    assert names == {demo_graph("demo01"), task_graph("ikea_lack")}
    for name, g in demo_abox().items():  # every graph whole
        assert len(ds.graph(URIRef(name))) == len(g)
    assert (URIRef(BASE), RDF.type, OWL.Ontology) in ds.default_graph  # the export's header
    if fmt == "trig":
        assert b"@prefix tkb: <https://taskkb.org/ont/taskkb#>" in out


def test_export_to_file_and_help(data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "kb.nq"
    assert cli(["export", "--data", str(data_dir), "--format", "nquads", "-o", str(out)]) == 0
    header = 4  # a owl:Ontology, label, comment, versionInfo in the default graph
    assert out.read_text().count("\n") == sum(len(g) for g in demo_abox().values()) + header
    for cmd in ("query", "export"):
        with pytest.raises(SystemExit) as exc:
            cli([cmd, "--help"])
        assert exc.value.code == 0
        assert "--data" in capsys.readouterr().out


@pytest.mark.parametrize("fmt, parse_as", [("ttl", "turtle"), ("owl", "xml")])
def test_export_as_one_ontology_with_or_without_the_tbox(data_dir: Path, tmp_path: Path, fmt: str, parse_as: str) -> None:
    from ontology.tbox import tbox_content

    plain, full = tmp_path / f"plain.{fmt}", tmp_path / f"full.{fmt}"
    assert cli(["export", "--data", str(data_dir), "--format", fmt, "-o", str(plain)]) == 0
    assert cli(["export", "--data", str(data_dir), "--format", fmt, "--tbox", "-o", str(full)]) == 0
    g, f = Graph().parse(plain, format=parse_as), Graph().parse(full, format=parse_as)
    for x in (g, f):
        assert set(x.subjects(RDF.type, OWL.Ontology)) == {URIRef(BASE)}
        assert not list(x.triples((None, OWL.imports, None)))
    data = sum(len(x) for x in demo_abox().values())
    assert len(g) == data + 4
    assert (TKB.Screwing, RDF.type, OWL.Class) in f and (TKB.Screwing, RDF.type, OWL.Class) not in g
    tbox = tbox_content()
    headers = set(tbox.subjects(RDF.type, OWL.Ontology))
    named = {t for t in tbox if t[0] not in headers and not any(isinstance(x, BNode) for x in t)}
    assert named <= set(f)  # the whole TBox closure but its own headers


def test_export_one_demonstration_or_task(data_dir: Path, capsysbinary: pytest.CaptureFixture[bytes]) -> None:
    assert cli(["export", "--data", str(data_dir), "--demo", "demo01"]) == 0
    ds = Dataset()
    ds.parse(data=capsysbinary.readouterr().out, format="trig")
    names = {str(g.identifier) for g in ds.graphs() if len(g) and str(g.identifier) != str(DATASET_DEFAULT_GRAPH_ID)}
    assert names == {demo_graph("demo01")}
    assert cli(["export", "--data", str(data_dir), "--task", "ikea_lack", "--tbox"]) == 0
    ds = Dataset()
    ds.parse(data=capsysbinary.readouterr().out, format="trig")
    names = {str(g.identifier) for g in ds.graphs() if len(g) and str(g.identifier) != str(DATASET_DEFAULT_GRAPH_ID)}
    assert names == {task_graph("ikea_lack"), TBOX_GRAPH}
    assert cli(["export", "--data", str(data_dir), "--demo", "nope"]) == 2
    assert b"not in the knowledge base" in capsysbinary.readouterr().err


def test_query_remote_store_via_env(oxigraph_server, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    remote = RemoteStore.from_url(oxigraph_server.url)
    remote.update("DROP ALL")
    remote.put_graphs(demo_abox())
    monkeypatch.setenv("TASKKB_STORE", oxigraph_server.url)
    assert cli(["query", Q, "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["results"]["bindings"]) == 3
    assert cli(["query", "SELECT ?x WHERE {"]) == 2


@pytest.mark.slow
def test_hermit_finds_the_export_of_the_bundled_knowledge_base_consistent(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``taskkb ingest`` the bundled demonstrations, ``taskkb export --format owl --tbox``, and open the
    file as a tool would (owlready2, nothing else loaded): HermiT finds it consistent (about 20 s)."""
    import owlready2

    from app.services.demonstrations import bundled_files
    from ontology.reasoning import check_document

    monkeypatch.delenv("TASKKB_STORE", raising=False)
    data, out = tmp_path / "kb", tmp_path / "kb.owl"
    assert cli(["ingest", *bundled_files(), "--data", str(data), "--processes", "1"]) == 0
    assert cli(["export", "--data", str(data), "--format", "owl", "--tbox", "-o", str(out)]) == 0
    world = owlready2.World()
    world.get_ontology(out.as_uri()).load()
    screws = [x for x in world[str(TKB.ActionOccurrence)].instances() if x.motion == world[str(TKB.screw)]]
    assert screws  # the instance data is in the document, typed by the writer
    res = check_document(out)
    assert res.consistent, res.message
    assert res.unsatisfiable == []


def test_ingest_writes_the_tbox_so_cookbook_class_questions_work_offline(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from testdata import BUNDLED

    from queries.loader import COOKBOOK_DIR

    monkeypatch.delenv("TASKKB_STORE", raising=False)
    data = tmp_path / "kb"
    assert cli(["ingest", *map(str, sorted(BUNDLED.glob("*.truth.json"))), "--data", str(data), "--processes", "1"]) == 0
    capsys.readouterr()
    assert cli(["query", f"@{COOKBOOK_DIR / 'action_classes.rq'}", "--data", str(data), "--format", "csv"]) == 0
    rows = list(csv.reader(io.StringIO(capsys.readouterr().out)))
    assert rows[0] == ["class", "label", "instances"]
    assert {r[0].rsplit("#", 1)[-1] for r in rows[1:]} == {
        "ActionOccurrence", "Idling", "Grasping", "Moving", "HandingOver", "Screwing", "Holding"}
