"""The RDF writer: a demonstration's named graph and a task's skill-library graph (``docs/vocabulary.md``).

- :func:`demo_ntriples`: the demonstration, its agents, hands, occurrences (intervals), observed pairs
  and per-occurrence trajectories by reference (``tkb:arrayId``), plus its segments as JSON
  (``tkb:segmentsJson``) so the task can be recomputed from the store alone; written straight to
  N-Triples text (:mod:`ontology.ntriples`), what the writer sends; :func:`demo_triples` is the
  same as an rdflib ``Graph``.
- :func:`task_triples`: the task, its objects, primitives (with ``tkb:instantiates`` links from the
  occurrences: primitive names depend on every demonstration of the task, so the links live in the
  task graph, which is recomputed, not in the demonstration graphs), cooperative pairs with
  constraint and support, the task graph (nodes, Hasse edges) and task model, and the whole task
  model JSON (``tkb:graphJson`` / ``tkb:modelJson``).

Plain functions from plain data to an rdflib ``Graph`` (the demonstration's: N-Triples text); O(size
of the output).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any
from urllib.parse import quote, unquote

import numpy as np
from rdflib import RDF, RDFS, Graph, Literal, Namespace, URIRef
from rdflib.namespace import XSD
from rdflib.plugins.stores.memory import SimpleMemory

from ingest.formats import Segments
from ingest.semantic.occurrences import Occurrence
from ingest.semantic.pairs import Pair
from ingest.semantic.skill_library import SkillLibrary
from ingest.semantic.trajectories import N_SAMPLES, RawTrajectory
from ontology import ntriples as nt
from ontology import vocab
from ontology.ntriples import NTriples, TripleLines
from ontology.vocab import demo_graph, task_graph


class _Terms:
    """A namespace whose terms are made once each: ``rdflib.Namespace`` builds a new URIRef at every
    attribute access, and a demonstration graph looks up some 400 (``TKB.name``, ``TKB[motion]``).

    >>> t = _Terms(Namespace("https://example.org/v#"))
    >>> t.name is t.name, t["name"] is t.name, str(t.name)
    (True, True, 'https://example.org/v#name')
    """

    def __init__(self, ns: Namespace):
        self._ns = ns

    def __getattr__(self, name: str) -> URIRef:
        if name.startswith("__"):  # copy, pickle and friends ask for dunders: not terms
            raise AttributeError(name)
        term = self._ns[name]
        setattr(self, name, term)
        return term

    def __getitem__(self, name: str) -> URIRef:
        return getattr(self, name)


TKB, PROV = _Terms(vocab.TKB), _Terms(vocab.PROV)

MOTION_CLASS = {"idle": "Idling", "grasp": "Grasping", "move": "Moving", "handover": "HandingOver",
                "screw": "Screwing", "hold": "Holding"}
ROLE_INDIVIDUAL = {"main": TKB.MainRole, "assistant": TKB.AssistantRole, "joint": TKB.JointRole}
PRIMITIVE_CLASS = {"main": TKB.MainAction, "assistant": TKB.AssistiveAction, "joint": TKB.JointAction}
OBJECT_CLASS = {"table_leg": TKB.TableLeg, "table_top": TKB.TableTop, "platform": TKB.Platform}
OBJECT_ROLE = {"part": TKB.PartRole, "base": TKB.BaseRole, "support": TKB.SupportRole}
MODEL_CLASS = {"sequential": TKB.SequentialNode, "parallel": TKB.ParallelNode, "partial": TKB.PartialNode,
               "primitive": TKB.PrimitiveNode}


# IRIs --------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=1 << 17)  # a task graph links every occurrence of every demo: 18k at 1000 demos
def demo_iri(demo_id: str, local: str = "demo") -> URIRef:
    """The IRI of something in a demonstration's graph.

    Parameters
    ----------
    demo_id : str
        The demonstration.
    local : str, optional
        The fragment: ``"demo"`` (the demonstration itself), ``"agent-<id>"``, ``"hand-<id>"``,
        an occurrence id, ``"traj-<occurrence>"``, ``"pair-<k>"``.

    Returns
    -------
    URIRef
        ``<demo graph IRI>#<local>``.
    """
    return URIRef(f"{demo_graph(demo_id)}#{local}")


@functools.lru_cache(maxsize=1 << 12)
def task_iri(task: str, local: str = "task") -> URIRef:
    """The IRI of something in a task's graph.

    Parameters
    ----------
    task : str
        The task name.
    local : str, optional
        The fragment: ``"task"`` (the task itself), ``"graph"``, ``"primitive-<name>"``,
        ``"object-<id>"``, ``"node-<id>"``, ``"edge-<k>"``, ``"pair-<k>"``, ``"htn-<k>"``.

    Returns
    -------
    URIRef
        ``<task graph IRI>#<local>``.
    """
    return URIRef(f"{task_graph(task)}#{local}")


def task_name(iri: str) -> str:
    """The task name of a task IRI (inverse of :func:`task_iri`).

    Parameters
    ----------
    iri : str
        A task IRI, with or without fragment.

    Returns
    -------
    str
        The task name.

    Raises
    ------
    ValueError
        ``iri`` is not under the task graph namespace.
    """
    prefix = task_graph("")
    if not iri.startswith(prefix):
        raise ValueError(f"not a task IRI: {iri}")
    return unquote(iri[len(prefix):].split("#", 1)[0])


def primitive_iri(task: str, name: str) -> URIRef:
    """The IRI of a task's action primitive (``name`` percent-encoded)."""
    return task_iri(task, f"primitive-{quote(name, safe='-_.~')}")


def object_iri(task: str, object_id: str) -> URIRef:
    """The IRI of a task's manipulated object (``object_id`` percent-encoded)."""
    return task_iri(task, f"object-{quote(object_id, safe='-_.~')}")


# Array-store keys: demo/<id>/<hash[:16]>/<occurrence> and task/<task>/<primitive>/trajectory -------

def _key_part(part: str) -> str:
    return quote(part, safe="-_.~@+=,")  # array keys allow no ':'; ids may have one


def demo_array_prefix(demo_id: str) -> str:
    """Array-store prefix of every array of one demonstration (all its contents)."""
    return f"demo/{_key_part(demo_id)}"


def task_array_prefix(task: str) -> str:
    """Array-store prefix of every array of one task (its primitives' trajectories)."""
    return f"task/{_key_part(task)}"


def demo_version_array_prefix(demo_id: str, content_hash: str) -> str:
    """Array-store prefix of one *content* of a demonstration.

    A replace writes its arrays beside the old ones and the old are dropped only after the store
    commit, so a failed write loses nothing.
    """
    return f"{demo_array_prefix(demo_id)}/{content_hash[:16]}"


def demo_array_key(demo_id: str, content_hash: str, occurrence_id: str) -> str:
    """Array-store key of one occurrence's raw trajectory (``frames x (t, x, y, z)``)."""
    return f"{demo_version_array_prefix(demo_id, content_hash)}/{_key_part(occurrence_id)}"


def primitive_array_key(task: str, name: str) -> str:
    """Array-store key of a primitive's representative trajectory (``[mean, std] x samples x 3``)."""
    return f"{task_array_prefix(task)}/{_key_part(name)}/trajectory"


def _s(v: str) -> Literal:  # the typed literals the vocabulary uses: xsd:string, double, integer
    return Literal(v, datatype=XSD.string)


def _d(v: float) -> Literal:
    return Literal(float(v), datatype=XSD.double)


def _i(v: int) -> Literal:
    return Literal(int(v), datatype=XSD.integer)


def _when(v: datetime) -> Literal:  # an instant as xsd:dateTime in UTC
    if v.tzinfo is None:
        raise ValueError("a time written to the store must be timezone-aware")
    return Literal(v.astimezone(UTC).isoformat(), datatype=XSD.dateTime)


def _nwhen(v: datetime) -> nt.Lit:  # _when as N-Triples text
    if v.tzinfo is None:
        raise ValueError("a time written to the store must be timezone-aware")
    return nt.typed(v.astimezone(UTC).isoformat(), nt.XSD_DATETIME)


_ns, _nd, _ni = nt.string, nt.double, nt.integer  # _s, _d, _i as N-Triples text


def _points(a: np.ndarray) -> Literal:  # an (n, 3) path as compact JSON, rounded to micrometres
    return _s(json.dumps(np.round(a, 6).tolist(), separators=(",", ":")))


# The demonstration graph ------------------------------------------------------------------------

def demo_ntriples(
    demo: Segments,
    source_format: str,
    content_hash: str,
    occurrences: list[Occurrence],
    pairs: list[Pair],
    trajectories: dict[str, RawTrajectory] | None = None,
    rate: float | None = None,
    written_at: datetime | None = None,
) -> NTriples:
    """The named graph of one demonstration, as N-Triples text (:mod:`ontology.ntriples`: no rdflib
    term or ``Graph`` is made; the writer sends it to the store as it is).

    Parameters
    ----------
    demo : Segments
        The demonstration (kept whole as ``tkb:segmentsJson``).
    source_format : str
        ``"segments/1"`` or ``"tracks/1"``.
    content_hash : str
        The upload's content hash (also names its arrays).
    occurrences : list of Occurrence
        Its action occurrences (``ingest.semantic.occurrences``).
    pairs : list of Pair
        Its observed cooperative pairs (``ingest.semantic.pairs``).
    trajectories : dict of str to RawTrajectory, optional
        Occurrence id -> raw wrist path; each gets a ``tkb:Trajectory`` referencing its array key.
    rate : float, optional
        The tracks' frame rate.
    written_at : datetime, optional
        When the graph is written (timezone-aware): the demonstration's ``prov:generatedAtTime``
        (xsd:dateTime, UTC). The writer passes its commit time; None leaves it out, so the rest of
        the graph stays a function of the upload alone.

    Returns
    -------
    NTriples
        The demonstration's triples. O(segments + occurrences + pairs).
    """
    g = TripleLines()
    did, task = demo.demo_id, demo.task
    d = demo_iri(did)
    g.add((d, RDF.type, TKB.Demonstration))
    g.add((d, TKB.name, _ns(did)))
    g.add((d, TKB.task, task_iri(task)))
    g.add((d, TKB.contentHash, _ns(content_hash)))
    g.add((d, TKB.sourceFormat, _ns(source_format)))
    g.add((d, TKB.duration, _nd(max(s.end for s in demo.segments))))
    g.add((d, TKB.segmentsJson, _ns(demo.model_dump_json(exclude_none=True))))
    if demo.parser:
        _provenance(g, d, did, demo.parser, source_format, content_hash)
    if written_at is not None:
        g.add((d, PROV.generatedAtTime, _nwhen(written_at)))
    hands = demo.hands or {}
    for aid, info in sorted(demo.agents.items()):
        a = demo_iri(did, f"agent-{aid}")
        g.add((d, TKB.hasAgent, a))
        g.add((a, RDF.type, TKB.Robot if info.kind == "robot" else TKB.Human))
        g.add((a, TKB.name, _ns(aid)))
        g.add((a, TKB.collaborationRole, ROLE_INDIVIDUAL[info.role]))
    hand_ids = sorted({s.hand for s in demo.segments} | set(hands))
    for hid in hand_ids:
        h = demo_iri(did, f"hand-{hid}")
        agent = hands[hid].agent if hid in hands else next(s.agent for s in demo.segments if s.hand == hid)
        g.add((demo_iri(did, f"agent-{agent}"), TKB.hasHand, h))
        g.add((h, RDF.type, TKB.Hand))
        g.add((h, TKB.name, _ns(hid)))
        side = hands[hid].side if hid in hands else ("left" if "left" in hid else "right" if "right" in hid else None)
        if side:
            g.add((h, TKB.side, _ns(side)))
    for oid in sorted(demo.object_catalogue()):
        g.add((d, TKB.hasObject, object_iri(task, oid)))
    trajectories = trajectories or {}
    for o in occurrences:
        x = demo_iri(did, o.id)
        g.add((d, TKB.includesAction, x))
        g.add((x, RDF.type, TKB.ActionOccurrence))
        if o.motion in MOTION_CLASS:
            g.add((x, RDF.type, TKB[MOTION_CLASS[o.motion]]))
        g.add((x, TKB.name, _ns(o.id)))
        g.add((x, TKB.motion, TKB[o.motion]))
        g.add((x, TKB.actsOn, object_iri(task, o.object)))
        if o.target:
            g.add((x, TKB.target, object_iri(task, o.target)))
        for aid in o.agents:
            g.add((x, TKB.performedBy, demo_iri(did, f"agent-{aid}")))
        for hid in o.hands:
            g.add((x, TKB.usesHand, demo_iri(did, f"hand-{hid}")))
        g.add((x, TKB.collaborationRole, ROLE_INDIVIDUAL[o.role]))
        g.add((x, TKB.startTime, _nd(o.start)))
        g.add((x, TKB.endTime, _nd(o.end)))
        g.add((x, TKB.duration, _nd(o.duration)))
        tr = trajectories.get(o.id)
        if tr is not None:
            t = demo_iri(did, f"traj-{o.id}")
            g.add((x, TKB.hasTrajectory, t))
            g.add((t, RDF.type, TKB.Trajectory))
            g.add((t, TKB.arrayId, _ns(demo_array_key(did, content_hash, o.id))))
            g.add((t, TKB.frames, _ni(len(tr.t))))
            g.add((t, TKB.keypoint, _ns("wrist")))
            g.add((t, TKB.referenceFrame, object_iri(task, tr.object)))
            if rate:
                g.add((t, TKB.rate, _nd(rate)))
    for k, p in enumerate(pairs):
        x = demo_iri(did, f"pair-{k}")
        g.add((x, RDF.type, TKB.ObservedPair))
        g.add((x, TKB.mainAction, demo_iri(did, p.main.id)))
        for a in p.assistive:
            g.add((x, TKB.assistiveAction, demo_iri(did, a.id)))
        g.add((x, TKB.assistiveSequence, _ns(",".join(f"{a.motion}_{a.object}" for a in p.assistive))))
        g.add((x, TKB.allenRelation, _ns(p.relation)))
        if p.constraint:
            g.add((x, TKB.constraint, TKB[p.constraint]))
    return g.done()


def demo_triples(
    demo: Segments,
    source_format: str,
    content_hash: str,
    occurrences: list[Occurrence],
    pairs: list[Pair],
    trajectories: dict[str, RawTrajectory] | None = None,
    rate: float | None = None,
    written_at: datetime | None = None,
) -> Graph:
    """:func:`demo_ntriples` as an rdflib ``Graph`` (context-free ``SimpleMemory``), for reading it
    in Python; the same parameters. O(segments + occurrences + pairs)."""
    return demo_ntriples(demo, source_format, content_hash, occurrences, pairs, trajectories, rate,
                         written_at=written_at).graph()


# The task graph ----------------------------------------------------------------------------------

# The predicates of the per-occurrence and per-demonstration links, made once (a Namespace
# attribute builds a new URIRef on every access).
_INSTANTIATES, _OBSERVED_IN = TKB.instantiates, TKB.observedIn


class _Triples(set):
    """A set of triples with Graph's ``add``: what the task graph is built into before it is
    compared with the one written last (a set of tuples is cheaper than an rdflib Graph)."""

    def add(self, triple: tuple) -> None:  # type: ignore[override]
        super().add(triple)


def _nonempty(links: dict[Any, frozenset[Any]]) -> dict[Any, frozenset[Any]]:
    return {fam: keys for fam, keys in links.items() if keys}


def _link_triples(node: URIRef, predicate: URIRef, keys: Iterable[Any]) -> Iterable[tuple]:
    """The triples of one link family of :class:`TaskTriples` (see there)."""
    if predicate == _INSTANTIATES:
        return ((demo_iri(demo_id, occ_id), predicate, node) for demo_id, occ_id in keys)
    return ((node, predicate, demo_iri(demo_id)) for demo_id in keys)


@dataclass(frozen=True)
class TriplesDelta:
    """What changed between two :class:`TaskTriples` (see :meth:`TaskTriples.delta`), small enough to
    send between processes: the core triples gone and come, and each changed link family's keys
    gone and come.

    Attributes
    ----------
    core_removed, core_added : frozenset of tuple
        rdflib triples.
    links : dict
        ``(node, predicate)`` -> (frozenset of keys gone, frozenset of keys come).
    """

    core_removed: frozenset[tuple]
    core_added: frozenset[tuple]
    links: dict[tuple[URIRef, URIRef], tuple[frozenset[Any], frozenset[Any]]]


class TaskTriples:
    """A task graph's triples in two parts, so that two of them are compared in time proportional
    to what changed rather than to the task's demonstrations.

    ``core`` holds the triples that do not grow with the demonstrations (objects, primitives, pairs,
    model). ``links`` holds the two families that do, by the node they hang on: ``(primitive,
    tkb:instantiates)`` -> the (demo id, occurrence id) pairs whose occurrence instantiates it, and
    ``(cooperative pair, tkb:observedIn)`` -> the demo ids it was observed in. Their IRIs are made
    only for the links a diff or a full write needs.

    Parameters
    ----------
    core : set of tuple
        rdflib triples.
    links : dict
        ``(node, predicate)`` -> frozenset of keys, as above.

    Examples
    --------
    >>> from rdflib import URIRef
    >>> x = URIRef("https://example.org/p")
    >>> a = TaskTriples({(x, TKB.name, Literal("p"))}, {(x, TKB.instantiates): frozenset({("d1", "o1")})})
    >>> b = TaskTriples(set(a.core), {(x, TKB.instantiates): frozenset({("d1", "o1"), ("d2", "o1")})})
    >>> len(a), len(b), len(a.all())
    (2, 3, 2)
    >>> removed, added = b.diff(a)
    >>> removed, [str(t[0]).rsplit("/", 1)[-1] for t in added]
    ([], ['d2#o1'])
    >>> a.apply(b.delta(a)) == b
    True
    """

    __slots__ = ("core", "links")

    def __init__(self, core: set[tuple], links: dict[tuple[URIRef, URIRef], frozenset[Any]]):
        self.core = core
        self.links = links

    def __len__(self) -> int:
        return len(self.core) + sum(len(keys) for keys in self.links.values())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TaskTriples):
            return NotImplemented
        return self.core == other.core and _nonempty(self.links) == _nonempty(other.links)

    __hash__ = None  # type: ignore[assignment]  # mutable parts

    def delta(self, old: TaskTriples) -> TriplesDelta:
        """What turns ``old`` into ``self`` (:meth:`apply`), without expanding any link family.

        Returns
        -------
        TriplesDelta
            The core triples and link keys gone and come.

        Notes
        -----
        O(core + link families), plus the keys of the families whose key set changed.
        """
        empty: frozenset[Any] = frozenset()
        links = {}
        for fam in dict.fromkeys([*old.links, *self.links]):
            was, now = old.links.get(fam, empty), self.links.get(fam, empty)
            if was is not now and was != now:
                links[fam] = (was - now, now - was)
        return TriplesDelta(frozenset(old.core - self.core), frozenset(self.core - old.core), links)

    def apply(self, delta: TriplesDelta) -> TaskTriples:
        """These triples with ``delta`` applied: equal to the ``self`` that :meth:`delta` was called on
        when these are its ``old``.

        Notes
        -----
        O(core + the keys of the families the delta changes): set operations in C.
        """
        links = dict(self.links)
        empty: frozenset[Any] = frozenset()
        for fam, (gone, came) in delta.links.items():
            keys = (links.get(fam, empty) - gone) | came
            if keys:
                links[fam] = keys
            else:
                links.pop(fam, None)
        return TaskTriples((self.core - delta.core_removed) | delta.core_added, links)

    def all(self) -> set[tuple]:
        """Every triple, as one set. O(size)."""
        out = set(self.core)
        for (node, predicate), keys in self.links.items():
            out.update(_link_triples(node, predicate, keys))
        return out

    def diff(self, old: TaskTriples) -> tuple[list[tuple], list[tuple]]:
        """The triples of ``old`` not in ``self`` and those of ``self`` not in ``old``.

        Returns
        -------
        tuple of (list of tuple, list of tuple)
            Removed, added.

        Notes
        -----
        O(core + link families), plus the keys of the families whose key set changed.
        """
        removed, added = list(old.core - self.core), list(self.core - old.core)
        empty: frozenset[Any] = frozenset()
        for fam in dict.fromkeys([*old.links, *self.links]):
            was, now = old.links.get(fam, empty), self.links.get(fam, empty)
            if was is now or was == now:
                continue
            removed.extend(_link_triples(*fam, was - now))
            added.extend(_link_triples(*fam, now - was))
        return removed, added


def _provenance(g: TripleLines, d: URIRef, did: str, record: dict[str, Any], source_format: str, content_hash: str) -> None:
    """PROV-O: the demonstration was generated by a parse of its recording, with these settings.

    ``d prov:wasGeneratedBy run``; the run (a ``prov:Activity``) ``prov:used`` the recording (its
    content hash; the importer and the files when it was converted), the settings (as JSON) and the
    rule table (its name and sha256), and ``prov:wasAssociatedWith`` the parser (its version). Each
    used entity has an ``rdfs:label`` saying what it is and its content as ``prov:value``.
    """
    run = demo_iri(did, "parse")
    g.add((d, PROV.wasGeneratedBy, run))
    g.add((run, RDF.type, PROV.Activity))
    agent = demo_iri(did, "parser")
    g.add((run, PROV.wasAssociatedWith, agent))
    g.add((agent, RDF.type, PROV.SoftwareAgent))
    g.add((agent, RDFS.label, _ns(str(record.get("version", "taskkb-parser")))))
    rules = record.get("rules") or {}
    source = record.get("source") or {}
    used = [
        ("recording", source_format, f"sha256:{content_hash}"),
        ("settings", "parser settings", json.dumps({**(record.get("settings") or {}),
                                                    "speed_half_window_used": record.get("speed_half_window")},
                                                   sort_keys=True)),
        ("rules", f"rule table {rules.get('name', '')}".strip(), f"sha256:{rules.get('sha256', '')}"),
        ("contact", "calibrated contact distances", json.dumps(record.get("contact") or {}, sort_keys=True)),
    ]
    if source:
        used.append(("importer", f"importer {source.get('importer', '')}".strip(), json.dumps(source, sort_keys=True)))
    for local, label, value in used:
        e = demo_iri(did, f"parse-{local}")
        g.add((run, PROV.used, e))
        g.add((e, RDF.type, PROV.Entity))
        g.add((e, RDFS.label, _ns(label)))
        g.add((e, PROV.value, _ns(value)))


def graph_of_triples(triples: Iterable[tuple]) -> Graph:
    """An rdflib Graph of ``triples``.

    Parameters
    ----------
    triples : iterable of (subject, predicate, object)
        rdflib terms.

    Returns
    -------
    Graph
        In rdflib's context-free store (see :func:`demo_triples`).
    """
    g = Graph(store=SimpleMemory())
    g.addN((s, p, o, g) for s, p, o in triples)
    return g


def task_triples(lib: SkillLibrary, model: dict[str, Any] | None) -> Graph:
    """The named graph of one task: :func:`task_triple_set` as an rdflib Graph.

    Parameters
    ----------
    lib : SkillLibrary
        The task's skill library.
    model : dict or None
        The task model JSON; None for none.

    Returns
    -------
    Graph
        The task's triples.
    """
    return graph_of_triples(task_triple_set(lib, model))


def task_triple_set(lib: SkillLibrary, model: dict[str, Any] | None) -> set[tuple]:
    """The triples of one task's named graph: :func:`task_triple_parts`, as one set.

    Parameters
    ----------
    lib : SkillLibrary
        The task's skill library.
    model : dict or None
        The task model JSON; None for none.

    Returns
    -------
    set of tuple
        The task's triples (rdflib terms, no blank nodes).
    """
    return task_triple_parts(lib, model).all()


def task_triple_parts(lib: SkillLibrary, model: dict[str, Any] | None) -> TaskTriples:
    """The triples of one task's named graph: skill library, task graph and model.

    Parameters
    ----------
    lib : SkillLibrary
        The task's skill library (objects, primitives with their ``tkb:instantiates`` links,
        cooperative pairs).
    model : dict or None
        The task model JSON (``TaskModel.to_json()``): nodes, edges, HTN; None for none.

    Returns
    -------
    TaskTriples
        The task's triples (rdflib terms, no blank nodes), the ``tkb:instantiates`` and
        ``tkb:observedIn`` links as key sets. O(occurrences + primitives + pairs + model size),
        with no IRI made per occurrence.
    """
    g = _Triples()
    links: dict[tuple[URIRef, URIRef], frozenset[Any]] = {}
    task = lib.task
    t = task_iri(task)
    g.add((t, RDF.type, TKB.AssemblyTask))
    g.add((t, TKB.name, _s(task)))
    g.add((t, TKB.demonstrationCount, _i(len(lib.demo_ids))))
    for oid, info in sorted(lib.objects.items()):
        o = object_iri(task, oid)
        g.add((o, RDF.type, TKB.ManipulatedObject))
        if info.type in OBJECT_CLASS:
            g.add((o, RDF.type, OBJECT_CLASS[info.type]))
        g.add((o, TKB.name, _s(oid)))
        g.add((o, TKB.objectType, _s(info.type)))
        g.add((o, TKB.objectRole, OBJECT_ROLE[info.role]))
    for p in lib.primitives.values():
        x = primitive_iri(task, p.name)
        g.add((x, RDF.type, TKB.ActionPrimitive))
        g.add((x, RDF.type, PRIMITIVE_CLASS[p.role]))
        g.add((x, TKB.name, _s(p.name)))
        g.add((x, TKB.task, t))
        g.add((x, TKB.actionType, _s(p.action_type)))
        g.add((x, TKB.collaborationRole, ROLE_INDIVIDUAL[p.role]))
        g.add((x, TKB.motion, TKB[p.motion]))
        g.add((x, TKB.actsOn, object_iri(task, p.object)))
        g.add((x, TKB.occurrenceCount, _i(p.count)))
        g.add((x, TKB.meanDuration, _d(p.mean_duration)))
        g.add((x, TKB.minDuration, _d(p.min_duration)))
        g.add((x, TKB.maxDuration, _d(p.max_duration)))
        if p.occurrences:
            links[(x, _INSTANTIATES)] = p.occurrences
        if p.mean_path is not None and p.std_path is not None:
            tr = task_iri(task, f"traj-{quote(p.name, safe='-_.~')}")
            g.add((x, TKB.hasTrajectory, tr))
            g.add((tr, RDF.type, TKB.Trajectory))
            g.add((tr, TKB.arrayId, _s(primitive_array_key(task, p.name))))
            g.add((tr, TKB.samples, _i(N_SAMPLES)))
            g.add((tr, TKB.keypoint, _s("wrist")))
            g.add((tr, TKB.referenceFrame, object_iri(task, p.object)))
            g.add((tr, TKB.support, _i(p.paths)))
            g.add((tr, TKB.points, _points(p.mean_path)))
            g.add((tr, TKB.spread, _points(p.std_path)))
    for k, pr in enumerate(lib.pairs):
        x = task_iri(task, f"pair-{k}")
        g.add((x, RDF.type, TKB.CooperativePair))
        g.add((x, TKB.task, t))
        g.add((x, TKB.mainAction, primitive_iri(task, pr.main)))
        for a in pr.assistive:
            g.add((x, TKB.assistiveAction, primitive_iri(task, a)))
        g.add((x, TKB.assistiveSequence, _s(",".join(pr.assistive))))
        if pr.constraint:
            g.add((x, TKB.constraint, TKB[pr.constraint]))
        g.add((x, TKB.allenRelation, _s(pr.allen)))
        g.add((x, TKB.support, _i(pr.support)))
        g.add((x, TKB.priorSupport, _i(pr.prior_support)))
        g.add((x, TKB.meantimeSupport, _i(pr.meantime_support)))
        if pr.demonstrations:
            links[(x, _OBSERVED_IN)] = frozenset(pr.demonstrations)
    if model is not None:
        _model_triples(g, task, lib, model)
    return TaskTriples(g, links)


def _model_triples(g: _Triples, task: str, lib: SkillLibrary, model: dict[str, Any]) -> None:
    """Add the task graph (nodes, Hasse edges), the HTN tree and the model JSON to ``g``."""
    gr = task_iri(task, "graph")
    g.add((gr, RDF.type, TKB.TaskGraph))
    g.add((gr, TKB.task, task_iri(task)))
    g.add((gr, TKB.demonstrationCount, _i(len(lib.demo_ids))))
    graph_json = {k: model[k] for k in ("task", "nodes", "edges") if k in model}
    g.add((gr, TKB.graphJson, _s(json.dumps(graph_json, sort_keys=True))))
    g.add((gr, TKB.modelJson, _s(json.dumps(model, sort_keys=True))))

    def node(v: str) -> URIRef:
        return task_iri(task, f"node-{quote(v, safe='')}")

    for n in model.get("nodes", []):
        x = node(n["id"])
        g.add((gr, TKB.hasNode, x))
        g.add((x, RDF.type, TKB.TaskGraphNode))
        g.add((x, TKB.name, _s(n["id"])))
        if n.get("primitive") in lib.primitives:
            g.add((x, TKB.nodePrimitive, primitive_iri(task, n["primitive"])))
        if n.get("paired_with"):
            g.add((x, TKB.pairedWith, node(n["paired_with"])))
        if n.get("support") is not None:
            g.add((x, TKB.support, _i(n["support"])))
    for k, e in enumerate(model.get("edges", [])):
        x = task_iri(task, f"edge-{k}")
        g.add((gr, TKB.hasEdge, x))
        g.add((x, RDF.type, TKB.PrecedenceEdge))
        g.add((x, TKB.source, node(e["source"])))
        g.add((x, TKB.targetNode, node(e["target"])))
        g.add((x, TKB.support, _i(e.get("count", 0))))
    htn = model.get("htn")
    if isinstance(htn, dict):
        counter = [0]

        def add(tree: dict[str, Any]) -> URIRef:
            x = task_iri(task, f"htn-{counter[0]}")
            counter[0] += 1
            kind = str(tree.get("type", tree.get("kind", "primitive"))).lower()
            g.add((x, RDF.type, MODEL_CLASS.get(kind, TKB.TaskModelNode)))
            label = tree.get("node", tree.get("id", tree.get("name")))
            if isinstance(label, str):
                g.add((x, TKB.name, _s(label)))
            for i, child in enumerate(tree.get("children", []) or []):
                if isinstance(child, dict):
                    c = add(child)
                    g.add((x, TKB.hasChild, c))
                    g.add((c, TKB.childIndex, _i(i)))
            return x

        g.add((gr, TKB.hasModelRoot, add(htn)))
