"""Load the canned SPARQL queries (``queries/<name>.rq``) and run them with bound parameters.

Parameters are bound as rdflib terms (``store.query(text, bindings=...)``), never pasted into the
query text. A bound variable must appear in the query's SELECT projection (pyoxigraph substitutes
into the solutions), and a parameter the query does not mention is an error, so a typo cannot
silently widen a query. Queries run over the union of the named graphs, or over the graphs given
as ``dataset`` (a planner lookup reads its task's graph only).
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from rdflib import Literal
from rdflib.namespace import XSD
from rdflib.term import Identifier

from ontology.store import QueryResult, Store

QUERY_DIR = Path(__file__).resolve().parent
COOKBOOK_DIR = QUERY_DIR / "cookbook"


@dataclass(frozen=True)
class Recipe:
    """One research question of the cookbook (``queries/cookbook/<id>.rq``, listed in ``index.json``).

    ``question`` is the query file's leading comment, ``text`` the whole file (runnable as is).
    """

    id: str
    title: str
    source: str
    question: str
    text: str


@functools.cache
def load(name: str) -> str:
    """The text of ``queries/<name>.rq`` (read once, then cached).

    Parameters
    ----------
    name : str
        The query's file stem, ``[a-z0-9_]+`` (so no path can be given).

    Returns
    -------
    str

    Raises
    ------
    KeyError
        If ``name`` is not a valid name or there is no such query.

    Examples
    --------
    >>> load("tasks").splitlines()[0]
    '# Every task with its number of demonstrations and primitives.'
    """
    if not re.fullmatch(r"[a-z0-9_]+", name):
        raise KeyError(f"bad query name {name!r}")
    path = QUERY_DIR / f"{name}.rq"
    if not path.is_file():
        raise KeyError(f"no query {name!r} in {QUERY_DIR}")
    return path.read_text()


def names() -> list[str]:
    """The names of every canned query, sorted.

    Examples
    --------
    >>> "tasks" in names()
    True
    """
    return sorted(p.stem for p in QUERY_DIR.glob("*.rq"))


@functools.cache
def cookbook() -> tuple[Recipe, ...]:
    """The query cookbook (``docs/queries.md``), in the order of ``queries/cookbook/index.json``.

    Each query runs as is over the union of the graphs (no parameters), e.g. in the SPARQL console.

    Returns
    -------
    tuple of Recipe

    Raises
    ------
    KeyError
        If the index names a query file that is missing.

    Examples
    --------
    >>> [r.id for r in cookbook()][:2]
    ['skill_lookup', 'assistive_actions']
    """
    index = json.loads((COOKBOOK_DIR / "index.json").read_text())
    out = []
    for entry in index:
        path = COOKBOOK_DIR / f"{entry['id']}.rq"
        if not path.is_file():
            raise KeyError(f"cookbook index names {entry['id']!r}, but there is no {path}")
        text = path.read_text()
        question = " ".join(line[1:].strip() for line in text.splitlines() if line.startswith("#"))
        out.append(Recipe(entry["id"], entry["title"], entry.get("source", ""), question, text))
    return tuple(out)


def term(value: Identifier | str | int | float | bool) -> Identifier:
    """A Python value as an rdflib term (str -> xsd:string, int -> xsd:integer, float -> xsd:double).

    An rdflib term (IRI, literal, blank node) is returned as is; bool -> xsd:boolean.

    Raises
    ------
    TypeError
        For any other type.

    Examples
    --------
    >>> term(3).n3(), term("leg").n3(), term(True).n3()
    ('"3"^^<http://www.w3.org/2001/XMLSchema#integer>', '"leg"^^<http://www.w3.org/2001/XMLSchema#string>', '"true"^^<http://www.w3.org/2001/XMLSchema#boolean>')
    """
    if isinstance(value, Identifier):
        return value
    if isinstance(value, bool):
        return Literal(value, datatype=XSD.boolean)
    if isinstance(value, int):
        return Literal(value, datatype=XSD.integer)
    if isinstance(value, float):
        return Literal(value, datatype=XSD.double)
    if isinstance(value, str):
        return Literal(value, datatype=XSD.string)
    raise TypeError(f"cannot bind {value!r}")


def run(store: Store, name: str, *, dataset: Iterable[str] | None = None,
        **params: Identifier | str | int | float | None) -> QueryResult:
    """Run ``queries/<name>.rq`` with ``params`` bound (None leaves a variable free).

    Parameters
    ----------
    store : ontology.store.Store
        Queried over the union of its named graphs (the store's native union), or over ``dataset``.
    name : str
        The query (:func:`load`).
    dataset : iterable of str, optional
        Named graphs whose merge is the default graph (a task's graph: a planner lookup whose cost
        does not depend on how many demonstrations the store holds).
    **params
        Variable name (without ``?``) -> value, converted by :func:`term`.

    Returns
    -------
    ontology.store.QueryResult

    Raises
    ------
    KeyError
        If there is no such query, or the query does not mention ``?<param>`` (a typo must not
        silently widen a query).
    TypeError
        If a value cannot be converted to a term.
    """
    text = load(name)
    bindings = {}
    for key, value in params.items():
        if not re.search(rf"\?{re.escape(key)}\b", text):
            raise KeyError(f"query {name!r} has no variable ?{key}")
        if value is not None:
            bindings[key] = term(value)
    if dataset is not None:
        return store.query(text, bindings=bindings or None, default_graph=list(dataset))
    return store.query(text, bindings=bindings or None, union_default_graph=True)
