"""``taskkb query 'SPARQL' [--format table|json|csv|turtle]``: run a SPARQL query on the knowledge base."""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from typing import TYPE_CHECKING

from app.commands import CliError, add_store_arguments, open_for_reading

if TYPE_CHECKING:  # the RDF stack is imported by run(), not by ``taskkb --help``
    from rdflib.term import Node

    from ontology.store import QueryResult

HELP = "run a SPARQL query (SELECT, ASK, CONSTRUCT, DESCRIBE) and print the results"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The query, the output format and the store to read."""
    p.add_argument("sparql", help="the query text, @FILE to read it from a file, or - for stdin")
    p.add_argument("--format", choices=["table", "json", "csv", "turtle"], default="table",
                   help="table (default), SPARQL JSON results, SPARQL CSV, or Turtle for CONSTRUCT/DESCRIBE")
    p.add_argument("--no-union", action="store_true",
                   help="query the real default graph instead of the union of all named graphs")
    add_store_arguments(p)


def _text(args: argparse.Namespace) -> str:
    if args.sparql == "-":
        return sys.stdin.read()
    if args.sparql.startswith("@"):
        try:
            with open(args.sparql[1:], encoding="utf-8") as f:
                return f.read()
        except OSError as exc:
            raise CliError(f"cannot read {args.sparql[1:]}: {exc.strerror}") from exc
    return args.sparql


def _short(t: Node) -> str:
    from rdflib import BNode, Literal, URIRef

    from ontology.vocab import PREFIXES

    if isinstance(t, URIRef):
        s = str(t)
        for prefix, ns in sorted(PREFIXES.items(), key=lambda kv: -len(kv[1])):
            if s.startswith(ns) and all(c.isalnum() or c in "_-" for c in s[len(ns):]):
                return f"{prefix}:{s[len(ns):]}"
        return f"<{s}>"
    if isinstance(t, Literal):
        return str(t)
    if isinstance(t, BNode):
        return f"_:{t}"
    return str(t)


def _json_term(t: Node) -> dict[str, str]:
    from rdflib import BNode, Literal, URIRef

    if isinstance(t, URIRef):
        return {"type": "uri", "value": str(t)}
    if isinstance(t, BNode):
        return {"type": "bnode", "value": str(t)}
    assert isinstance(t, Literal)
    out = {"type": "literal", "value": str(t)}
    if t.language:
        out["xml:lang"] = t.language
    elif t.datatype:
        out["datatype"] = str(t.datatype)
    return out


def render(res: QueryResult, fmt: str) -> str:
    """The result as text in ``fmt``; ValueError when the format does not fit the result kind."""
    from ontology.vocab import PREFIXES

    if res.kind == "graph":
        assert res.graph is not None
        if fmt in ("table", "turtle"):
            for p, ns in PREFIXES.items():
                res.graph.bind(p, ns)
            return res.graph.serialize(format="turtle")
        if fmt == "json":
            return res.graph.serialize(format="json-ld")
        raise ValueError("a CONSTRUCT/DESCRIBE result prints as turtle, table (turtle) or json (JSON-LD)")
    if fmt == "turtle":
        raise ValueError("--format turtle needs a CONSTRUCT or DESCRIBE query")
    if res.kind == "ask":
        if fmt == "json":
            return json.dumps({"head": {}, "boolean": bool(res.boolean)}) + "\n"
        return ("true" if res.boolean else "false") + "\n"
    if fmt == "json":
        doc = {"head": {"vars": res.vars},
               "results": {"bindings": [{k: _json_term(v) for k, v in r.items()} for r in res.rows]}}
        return json.dumps(doc, indent=1) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\r\n")  # SPARQL 1.1 CSV results use CRLF
        w.writerow(res.vars)
        for r in res.rows:
            w.writerow([str(r[v]) if v in r else "" for v in res.vars])
        return buf.getvalue()
    cells = [[_short(r[v]) if v in r else "" for v in res.vars] for r in res.rows]
    widths = [max([len(v)] + [len(c[i]) for c in cells]) for i, v in enumerate(res.vars)]
    lines = ["  ".join(v.ljust(w) for v, w in zip(res.vars, widths, strict=True)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in cells]
    lines.append(f"({len(cells)} row{'s' if len(cells) != 1 else ''})")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Run the query on the store and print its results."""
    from ontology.store import QuerySyntaxError, StoreError

    text = _text(args)
    store = open_for_reading(args)
    try:
        res = store.query(text, union_default_graph=not args.no_union)
        sys.stdout.write(render(res, args.format))
    except QuerySyntaxError as exc:
        raise CliError(f"syntax error: {exc}") from exc
    except StoreError as exc:
        raise CliError(str(exc)) from exc
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    finally:
        store.close()
    return 0
