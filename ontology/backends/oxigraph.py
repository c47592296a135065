"""pyoxigraph backend: on disk (RocksDB) when given a path, in memory otherwise."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import pyoxigraph as ox
from rdflib import BNode, Graph, Literal, URIRef
from rdflib.term import Identifier, Node

from ontology.bindings import bind_values
from ontology.store import QueryResult, QuerySyntaxError, Store, StoreError, replace_graphs_update


def to_ox(term: Identifier) -> ox.NamedNode | ox.BlankNode | ox.Literal:
    if isinstance(term, URIRef):
        return ox.NamedNode(str(term))
    if isinstance(term, BNode):
        return ox.BlankNode(str(term))
    if isinstance(term, Literal):
        if term.language:
            return ox.Literal(str(term), language=term.language)
        if term.datatype:
            return ox.Literal(str(term), datatype=ox.NamedNode(str(term.datatype)))
        return ox.Literal(str(term))
    raise TypeError(f"cannot bind {term!r}")


def from_ox(term: object) -> Node:
    if isinstance(term, ox.NamedNode):
        return URIRef(term.value)
    if isinstance(term, ox.BlankNode):
        return BNode(term.value)
    if isinstance(term, ox.Literal):
        if term.language:
            return Literal(term.value, lang=term.language)
        dt = term.datatype.value
        if dt == "http://www.w3.org/2001/XMLSchema#string":
            return Literal(term.value)
        return Literal(term.value, datatype=URIRef(dt))
    raise TypeError(f"unsupported term {term!r}")


def _graph_of(triples: Iterable[ox.Triple]) -> Graph:
    g = Graph()
    for t in triples:
        g.add((from_ox(t.subject), from_ox(t.predicate), from_ox(t.object)))
    return g


class OxigraphStore(Store):
    def __init__(self, path: str | None, read_only: bool = False):
        self.path = path
        self.read_only = read_only
        try:
            if path and read_only:
                self._s = ox.Store.read_only(path)
            else:
                self._s = ox.Store(path) if path else ox.Store()
        except OSError as exc:
            raise StoreError(f"cannot open the store at {path}: {exc}") from exc

    @property
    def native(self) -> ox.Store:
        """The pyoxigraph store, for code that streams results without conversion (the SPARQL endpoint)."""
        return self._s

    def native_query(self, sparql: str, bindings: Mapping[str, Identifier] | None = None, **kw: object):
        subs = {ox.Variable(k): to_ox(v) for k, v in (bindings or {}).items()}
        try:
            try:
                return self._s.query(sparql, substitutions=subs or None, **kw)
            except RuntimeError as exc:
                # pyoxigraph substitutes only projected variables; bind the others by VALUES injection.
                if not subs or "projection" not in str(exc):
                    raise StoreError(str(exc)) from exc
                return self._s.query(bind_values(sparql, bindings), **kw)
        except SyntaxError as exc:
            raise QuerySyntaxError(str(exc)) from exc
        except ValueError as exc:
            raise QuerySyntaxError(str(exc)) from exc
        except OSError as exc:
            raise StoreError(str(exc)) from exc

    def query(self, sparql, bindings=None, *, default_graph=None, named_graphs=None, union_default_graph=False):
        kw: dict[str, object] = {}
        if default_graph is not None:
            kw["default_graph"] = [ox.NamedNode(g) for g in default_graph]
        if named_graphs is not None:
            kw["named_graphs"] = [ox.NamedNode(g) for g in named_graphs]
        if union_default_graph:
            kw["use_default_graph_as_union"] = True
        res = self.native_query(sparql, bindings, **kw)
        if isinstance(res, ox.QueryBoolean):
            return QueryResult("ask", boolean=bool(res))
        if isinstance(res, ox.QuerySolutions):
            names = [v.value for v in res.variables]
            rows = []
            for sol in res:
                row = {}
                for n in names:
                    v = sol[n]
                    if v is not None:
                        row[n] = from_ox(v)
                rows.append(row)
            return QueryResult("select", vars=names, rows=rows)
        return QueryResult("graph", graph=_graph_of(res))

    def update(self, sparql: str) -> None:
        if self.read_only:
            raise StoreError(f"the store at {self.path} is open read-only")
        try:
            self._s.update(sparql)
        except SyntaxError as exc:
            raise QuerySyntaxError(str(exc)) from exc
        except (OSError, RuntimeError) as exc:
            raise StoreError(str(exc)) from exc

    def put_graphs(self, graphs: Mapping[str, Graph], delete: Iterable[str] = ()) -> None:
        # One SPARQL update is one transaction in Oxigraph: all graphs change or none.
        text = replace_graphs_update(graphs, delete)
        if text:
            self.update(text)

    def get_graph(self, graph: str) -> Graph:
        return _graph_of(q.triple for q in self._s.quads_for_pattern(None, None, None, ox.NamedNode(graph)))

    def graphs(self) -> list[str]:
        return sorted(g.value for g in self._s.named_graphs() if isinstance(g, ox.NamedNode))

    def dump(self, fmt: str = "trig") -> bytes:
        if fmt not in ("trig", "nquads"):
            raise ValueError(f"unknown dump format {fmt!r}: trig or nquads")
        rdf_format = {"trig": ox.RdfFormat.TRIG, "nquads": ox.RdfFormat.N_QUADS}[fmt]
        return self._s.dump(format=rdf_format)

    def close(self) -> None:
        if not hasattr(self, "_s"):
            return
        if self.path and not self.read_only:
            self._s.flush()
        del self._s
