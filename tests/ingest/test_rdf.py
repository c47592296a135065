"""The writer uses only terms the TBox declares (docs/vocabulary.md is the contract)."""

from __future__ import annotations

from rdflib import RDF, Graph
from testdata import ROOT, load

from ontology.vocab import TKB

TBOX = ROOT / "ontology" / "taskkb.ttl"


def test_every_tkb_term_written_is_declared(ingestor, store, tracks_files):
    ingestor.ingest(load(tracks_files[0]))
    declared = {str(s) for s in Graph().parse(TBOX).subjects()}
    used = set()
    for name in store.graphs():
        for _s, p, o in store.get_graph(name):
            used.add(str(p))
            if p == RDF.type or str(o).startswith(str(TKB)):
                used.add(str(o))
    tkb = {u for u in used if u.startswith(str(TKB))}
    assert len(tkb) > 50
    assert sorted(tkb - declared) == []
