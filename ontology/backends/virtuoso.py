"""OpenLink Virtuoso (7.2, Debian's ``virtuoso-opensource``) as the remote store, quirks handled.

``TASKKB_STORE=virtuoso+http://user:password@host:8890`` (``ontology.backends.profiles``): queries go
to ``/sparql``, updates to ``/sparql-auth`` and graphs to ``/sparql-graph-crud-auth`` with HTTP
Digest, so the anonymous ``SPARQL`` user needs no write grant. What differs from SPARQL 1.1 and how
it is handled here:

- ``GRAPH ?g { }`` lists no graph: :meth:`VirtuosoStore.graphs` asks for graphs with a triple, less
  Virtuoso's own (``virtrdf#``, ``ldp#``, ``localuriqaserver``, ``/DAV/``), which never reach
  ``graphs`` or ``dump`` either.
- The default graph without ``default-graph-uri`` is the union of every graph (the native union
  default graph taskkb uses); the store's own default graph is the graph :data:`DEFAULT_GRAPH`, sent
  as ``default-graph-uri`` (queries) and ``using-graph-uri`` (updates). Virtuoso then lets
  ``GRAPH ?g`` range over every graph but ``GRAPH <iri>`` match nothing: a query naming a graph
  needs the union (what ``/sparql`` and the canned queries use) or a dataset.
- Plain and ``xsd:string`` literals are different terms: literals are written and bound plain (RDF
  1.1 makes them the same term; Virtuoso then matches them).
- Doubles come back with 6 significant digits: whole-graph reads (``get_graph``, ``dump``) ask for
  ``STR(?o)``, which is exact; query answers keep Virtuoso's rounding.
- Results are cut at ``ResultSetMaxRows`` (``X-SPARQL-MaxRows``): whole-graph reads are split by
  ``MD5(STR(?s))`` prefixes until each part fits (Virtuoso sorts at most that many rows, and its
  unsorted ``OFFSET`` pages overlap), checked against a ``COUNT`` taken first; another query that
  is cut raises StoreError.
- Blank nodes come back as ``nodeID://b1``, which no RDF parser takes: renamed to ``_:b1``.
  ``INSERT DATA`` refuses blank nodes and fails past ~2,000 triples (SQL text limit): graphs are
  written with the Graph Store protocol (N-Triples, no size limit) instead.
- Its cost-based planner needs seconds to plan a planner lookup's star join: bound queries run in
  their written join order (``DEFINE sql:select-option "order"``).
- ``DROP ALL`` would drop Virtuoso's own graphs: ``DROP``/``CLEAR`` ``ALL``/``NAMED``/``DEFAULT`` are
  spelt out as taskkb's graphs.
- One request is not one transaction (operations are applied one by one): ``put_graphs`` checks the
  data first, keeps the old content of every graph it touches and, if a write fails half-way,
  puts it back before raising (detect and repair).
"""

from __future__ import annotations

import urllib.parse
from collections.abc import Iterable, Iterator, Mapping

import pyoxigraph as ox
from rdflib import Dataset, Graph, Literal, URIRef
from rdflib.namespace import XSD
from rdflib.term import Identifier, Node

from ontology.backends.remote import FORM, NO_GRAPH, RemoteStore
from ontology.ntriples import NTriples
from ontology.sparql_text import iri, tokens, top_level_words
from ontology.store import GraphPatch, QuerySyntaxError, ResultStream, StoreError, as_graph

__all__ = ["DEFAULT_GRAPH", "PAGE_ROWS", "SYSTEM_GRAPHS", "VirtuosoStore", "is_system_graph", "plain_strings"]

#: The graph that plays the store's default graph (Virtuoso's own default is the union of all graphs).
DEFAULT_GRAPH = "urn:taskkb:default-graph"
#: Graphs Virtuoso keeps for itself: never listed, dumped or counted as data.
SYSTEM_GRAPHS = ("http://www.openlinksw.com/schemas/virtrdf#", "http://www.w3.org/ns/ldp#",
                 "http://localuriqaserver/", "http://www.openlinksw.com/schemas/", "urn:taskkb:probe")
#: A whole-graph read larger than this is split in parts: below Debian's ``ResultSetMaxRows`` (10,000).
PAGE_ROWS = 5000
#: Virtuoso's pragma for "join in the order written" (planner lookups, see :meth:`VirtuosoStore.stream`).
ORDER_HINT = 'DEFINE sql:select-option "order"\n'
_NODEID = b'"type": "bnode", "value": "nodeID://'
_FIXED = b'"type": "bnode", "value": "'


def is_system_graph(g: str) -> bool:
    """Whether a graph IRI is one of Virtuoso's own (or taskkb's default-graph stand-in).

    >>> is_system_graph("http://www.openlinksw.com/schemas/virtrdf#"), is_system_graph("https://taskkb.org/data/demo/d1")
    (True, False)
    """
    return g.startswith(SYSTEM_GRAPHS) or "/DAV/" in g or g == DEFAULT_GRAPH


def plain_strings(data: Graph) -> Graph:
    """``data`` with every ``xsd:string`` literal written plain (Virtuoso tells them apart).

    >>> g = Graph(); _ = g.add((URIRef("urn:s"), URIRef("urn:p"), Literal("x", datatype=XSD.string)))
    >>> [o.datatype for o in plain_strings(g).objects()]
    [None]
    """
    out = Graph()
    for s, p, o in data:
        out.add((s, p, _plain(o)))
    return out


def _plain(t: Node) -> Node:
    if isinstance(t, Literal) and t.datatype == XSD.string:
        return Literal(str(t))
    return t


class _NodeIdReader:
    """A response read through, with Virtuoso's ``nodeID://`` blank node labels made plain labels.

    The pattern includes the JSON keys and their quotes, which cannot occur unescaped inside a JSON
    string, so literal values are never touched; a chunk boundary inside the pattern is handled by
    holding back its length.
    """

    def __init__(self, raw: object):
        self._raw = raw
        self._held = b""
        self._eof = False

    def read(self, n: int = -1) -> bytes:
        chunk = self._raw.read(n if n and n > 0 else -1)  # type: ignore[attr-defined]
        if not chunk:
            out, self._held = self._held, b""
            return out
        data = (self._held + chunk).replace(_NODEID, _FIXED)
        keep = len(_NODEID) - 1
        self._held, data = data[-keep:], data[:-keep]
        return data if data or not self._held else self.read(n)


class VirtuosoStore(RemoteStore):
    """The Store interface over Virtuoso's SPARQL and Graph Store endpoints (see the module docstring)."""

    graph_aware = False
    transaction_aware = False  # repaired on failure, not atomic under a crash
    patch_aware = False  # written graph by graph with a repair on failure: whole graphs only

    # -- reads

    def _results_body(self, resp: object) -> object:
        return _NodeIdReader(resp)

    def stream(self, sparql, bindings=None, *, default_graph=None, named_graphs=None, union_default_graph=False,
               base_iri=None) -> ResultStream:
        """See :meth:`Store.stream`; bound ``xsd:string`` literals go plain (as the data is written).

        A query with bindings (a planner lookup, ``queries/*.rq``: written most selective first) runs
        in its written join order (``sql:select-option "order"``): Virtuoso's cost-based planner took
        1-4 s to plan ``find_primitives``, which then ran in 30 ms.
        """
        if bindings:
            plain = {k: _plain(v) for k, v in bindings.items()}
            sparql = ORDER_HINT + self._text(sparql, plain, base_iri)
            bindings, base_iri = None, None
        return super().stream(sparql, bindings, default_graph=default_graph, named_graphs=named_graphs,
                              union_default_graph=union_default_graph, base_iri=base_iri)

    def _dataset(self, default_graph: Iterable[str] | None, named_graphs: Iterable[str] | None,
                 union_default_graph: bool) -> list[tuple[str, str]]:
        if default_graph is not None or named_graphs is not None:
            defaults, named = list(default_graph or []) or [NO_GRAPH], list(named_graphs or []) or [NO_GRAPH]
            return [("default-graph-uri", g) for g in defaults] + [("named-graph-uri", g) for g in named]
        if union_default_graph:
            return []  # Virtuoso's default graph is the union
        return [("default-graph-uri", DEFAULT_GRAPH)]

    def graphs(self) -> list[str]:
        """See :meth:`Store.graphs`: graphs holding a triple, Virtuoso's own left out."""
        res = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }", union_default_graph=True)
        return sorted(str(g) for g in res.values("g") if isinstance(g, URIRef) and not is_system_graph(str(g)))

    def has_graph(self, graph: str) -> bool:
        """See :meth:`Store.has_graph`: one ASK."""
        q = "ASK { GRAPH ?g { ?s ?p ?o } }"
        return bool(self.query(q, {"g": URIRef(graph)}, union_default_graph=True).boolean)

    def _exact(self, graph: str | None) -> Iterator[tuple[URIRef, Node, Node, Node]]:
        """(graph, s, p, o) of one graph, or of every data graph for None, exactly and page by page."""
        sys_filter = " && ".join(f'!STRSTARTS(STR(?g), "{p}")' for p in SYSTEM_GRAPHS)
        where = "GRAPH ?g { ?s ?p ?o }" + ("" if graph is not None else f' FILTER({sys_filter} && !CONTAINS(STR(?g), "/DAV/"))')
        bind: Mapping[str, Identifier] | None = {"g": URIRef(graph)} if graph is not None else None
        # Virtuoso sorts at most ResultSetMaxRows rows and its unsorted OFFSET pages overlap, so a large
        # read is split by the first hex digits of MD5(STR(?s)) until each part fits in one answer (a
        # cut answer raises StoreError, and that part is split again); a COUNT taken first checks it.
        total = self.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ {where} }}", bind, union_default_graph=True).rows
        expected = int(total[0]["n"]) if total else 0
        seen: set[tuple[Node, Node, Node, Node]] = set()
        parts = [""]
        while parts:
            prefix = parts.pop()
            part = f'{where} FILTER(STRSTARTS(MD5(STR(?s)), "{prefix}"))' if prefix else where
            q = (f"SELECT ?g ?s ?p ?o (STR(?o) AS ?lex) (DATATYPE(?o) AS ?dt) (LANG(?o) AS ?lang) "
                 f"WHERE {{ {part} }}")
            if not prefix and expected > PAGE_ROWS:
                rows = None
            else:
                try:
                    rows = self.query(q, bind, union_default_graph=True).rows
                except StoreError as exc:
                    if "ResultSetMaxRows" not in str(exc) or len(prefix) >= 6:
                        raise
                    rows = None
            if rows is None:
                parts.extend(prefix + h for h in "0123456789abcdef")
                continue
            for r in rows:
                o = r["o"]
                if isinstance(o, Literal):
                    lang = str(r.get("lang", "")) or None
                    dt = r.get("dt")
                    o = Literal(str(r["lex"]), lang=lang) if lang else (
                        Literal(str(r["lex"]), datatype=dt) if dt is not None and dt != XSD.string else Literal(str(r["lex"])))
                seen.add((r["g"], r["s"], r["p"], o))  # type: ignore[arg-type]
        if len(seen) != expected:
            raise StoreError(f"reading {graph or 'every graph'} in parts gave {len(seen)} distinct triples of "
                             f"{expected}: the data changed while it was read, try again")
        yield from seen  # type: ignore[misc]

    def get_graph(self, graph: str | None) -> Graph:
        """See :meth:`Store.get_graph`: exact literals, every triple (paged past ``ResultSetMaxRows``)."""
        name = DEFAULT_GRAPH if graph is None else graph
        iri(name)
        g = Graph()
        for _, s, p, o in self._exact(name):
            g.add((s, p, o))
        return g

    def dump(self, fmt: str = "trig") -> bytes:
        """See :meth:`Store.dump`: the data graphs only (Virtuoso's own left out), exact and whole."""
        if fmt not in ("trig", "nquads"):
            raise ValueError(f"unknown dump format {fmt!r}: trig or nquads")
        ds = Dataset()
        for g, s, p, o in self._exact(None):
            ctx = ds.default_graph if str(g) == DEFAULT_GRAPH else ds.graph(g)
            ctx.add((s, p, o))
        return ds.serialize(format=fmt, encoding="utf-8")

    # -- writes

    def _graph_set_ops(self, sparql: str) -> str:
        """``sparql`` with ``DROP``/``CLEAR`` ``ALL``/``NAMED``/``DEFAULT`` spelt out as the data graphs.

        On Virtuoso those would reach its own graphs (``DROP ALL`` drops ``virtrdf#``, which it needs)
        or fail on the default-graph stand-in; here ALL is every data graph and the default graph,
        NAMED the data graphs, DEFAULT :data:`DEFAULT_GRAPH`.
        """
        words = [t for t in tokens(sparql) if t.kind == "word" and t.depth == 0]
        spans: list[tuple[int, int, str]] = []
        for k, t in enumerate(words):
            if t.text not in ("DROP", "CLEAR"):
                continue
            j = k + 1
            silent = j < len(words) and words[j].text == "SILENT"
            j += silent
            if j < len(words) and words[j].text in ("ALL", "NAMED", "DEFAULT"):
                which = words[j].text
                targets = [DEFAULT_GRAPH] if which == "DEFAULT" else self.graphs() + ([DEFAULT_GRAPH] if which == "ALL" else [])
                ops = " ;\n".join(f"DROP SILENT GRAPH {iri(g)}" for g in targets) or f"DROP SILENT GRAPH {iri(NO_GRAPH)}"
                spans.append((t.pos, words[j].pos + len(which), ops))
        for start, end, ops in reversed(spans):
            sparql = sparql[:start] + ops + sparql[end:]
        return sparql

    def update(self, sparql: str, *, base_iri: str | None = None) -> None:
        """See :meth:`Store.update`: the store's default graph is :data:`DEFAULT_GRAPH` (``using-graph-uri``);
        ``DROP``/``CLEAR ALL|NAMED|DEFAULT`` act on taskkb's graphs only (:meth:`_graph_set_ops`)."""
        try:
            sparql = self._graph_set_ops(sparql)
        except ValueError as exc:  # an unterminated string: the server's parser says it better
            raise QuerySyntaxError(str(exc)) from exc
        params = {"update": self._text(sparql, base_iri=base_iri)}
        if not {w for _, w in top_level_words(sparql)} & {"USING", "WITH"}:  # Virtuoso refuses both at once
            params["using-graph-uri"] = DEFAULT_GRAPH
        body = urllib.parse.urlencode(params).encode()
        status, _, out = self._request(self.update_url, "POST", body, FORM, "application/sparql-results+json")
        if status not in (200, 204):
            self._fail(status, out, "update")

    @staticmethod
    def _ntriples(graph: str, data: Graph) -> bytes:
        """``data`` as N-Triples, checked by a real parser first (bad data is refused before any write)."""
        iri(graph)
        try:
            nt = plain_strings(data).serialize(format="nt", encoding="utf-8")
            for _ in ox.parse(nt, format=ox.RdfFormat.N_TRIPLES):
                pass
        except (SyntaxError, ValueError) as exc:
            raise ValueError(f"graph {graph}: {exc}") from exc
        except Exception as exc:  # noqa: BLE001 - rdflib raises a bare Exception for bad IRIs
            raise ValueError(f"graph {graph}: {exc}") from exc
        return nt

    def _gsp_write(self, method: str, graph: str, nt: bytes) -> None:
        assert self.gsp_url is not None
        status, _, body = self._request(self._gsp(graph), method, nt, "application/n-triples")
        if status not in (200, 201, 204):
            self._fail(status, body, f"{method} graph {graph}")

    def _replace(self, graph: str, nt: bytes | None) -> None:
        """One graph replaced by ``nt`` (None or empty: dropped)."""
        if nt and self.gsp_url is not None:
            self._gsp_write("PUT", graph, nt)
        else:
            self.update(f"DROP SILENT GRAPH {iri(graph)}")
            if nt:
                self.update(f"INSERT DATA {{ GRAPH {iri(graph)} {{\n{nt.decode()}\n}} }}")

    def put_graphs(self, graphs: Mapping[str, Graph | NTriples], delete: Iterable[str] = (),
                   patches: Mapping[str, GraphPatch] | None = None) -> None:
        """See :meth:`Store.put_graphs`: checked, written graph by graph, repaired if a write fails
        (no ``patches``: this store is not ``patch_aware``)."""
        if patches:
            raise ValueError("this store takes whole graphs only (patch_aware is False)")
        new = {g: (self._ntriples(g, as_graph(data)) if len(data) else None) for g, data in graphs.items()}
        for g in delete:
            iri(g)
            new.setdefault(g, None)
        old: dict[str, bytes | None] = {}
        for g in new:
            before = self.get_graph(g)
            old[g] = self._ntriples(g, before) if len(before) else None
        done: list[str] = []
        try:
            for g, nt in new.items():
                done.append(g)
                self._replace(g, nt)
        except (StoreError, QuerySyntaxError) as exc:
            try:
                for g in done:
                    self._replace(g, old[g])
            except (StoreError, QuerySyntaxError) as again:
                raise StoreError(f"writing {len(new)} graph(s) failed ({exc}) and so did putting back the "
                                 f"old content ({again}): graphs {', '.join(done)} may be half-written") from exc
            raise type(exc)(f"{exc} (the graphs written before the failure were put back)") from exc

    def put_graph(self, graph: str | None, data: Graph) -> None:
        """See :meth:`Store.put_graph` (None: :data:`DEFAULT_GRAPH`)."""
        self.put_graphs({DEFAULT_GRAPH if graph is None else graph: data})

    def merge_graph(self, graph: str | None, data: Graph) -> None:
        """See :meth:`Store.merge_graph`: a Graph Store POST (new blank nodes, no size limit)."""
        name = DEFAULT_GRAPH if graph is None else graph
        nt = self._ntriples(name, data)
        if not len(data):
            return
        if self.gsp_url is None:
            self.update(f"INSERT DATA {{ GRAPH {iri(name)} {{\n{nt.decode()}\n}} }}")
            return
        self._gsp_write("POST", name, nt)

    def delete_graph(self, graph: str | None) -> None:
        """See :meth:`Store.delete_graph` (None: empties :data:`DEFAULT_GRAPH`)."""
        self.update(f"DROP SILENT GRAPH {iri(DEFAULT_GRAPH if graph is None else graph)}")

    def create_graph(self, graph: str) -> None:
        """See :meth:`Store.create_graph`: Virtuoso keeps no empty graph, so nothing to do but check."""
        iri(graph)
