"""A small hand-written ABox following docs/vocabulary.md: one demonstration of ikea_lack with a
hold + screw pair, a handover, trajectories by reference, and the task's skill library, task graph and
task model. Used until (and beside) the real writer ``ingest.semantic.skill_library``."""

from __future__ import annotations

from rdflib import Graph, Literal, URIRef
from rdflib.namespace import RDF, XSD

from ontology.vocab import TKB, demo_graph, task_graph


def _d(x: float) -> Literal:
    return Literal(x, datatype=XSD.double)


def demo_abox(demo_id: str = "demo01", task: str = "ikea_lack") -> dict[str, Graph]:
    """{graph IRI: triples} for one demonstration and its task."""
    d = demo_graph(demo_id) + "#"
    t = task_graph(task) + "#"
    demo, g = URIRef(d + "demo"), Graph()
    tk = URIRef(t + "task")
    main, asst = URIRef(d + "agent-h1"), URIRef(d + "agent-h2")
    mh, ah = URIRef(d + "hand-h1_right"), URIRef(d + "hand-h2_left")
    leg, top = URIRef(t + "object-table_leg1"), URIRef(t + "object-table_top")
    p_screw, p_hold, p_hand = (URIRef(t + "primitive-" + n) for n in ("screw_table_leg1", "hold_table_top", "handover_table_leg1"))
    g.add((demo, RDF.type, TKB.Demonstration))
    g.add((demo, TKB.name, Literal(demo_id)))
    g.add((demo, TKB.task, tk))
    g.add((demo, TKB.duration, _d(30.0)))
    g.add((demo, TKB.sourceFormat, Literal("segments/1")))
    g.add((demo, TKB.contentHash, Literal("0" * 64)))
    for agent, hand, role, side in ((main, mh, TKB.MainRole, "right"), (asst, ah, TKB.AssistantRole, "left")):
        g.add((demo, TKB.hasAgent, agent))
        g.add((agent, RDF.type, TKB.Human))
        g.add((agent, TKB.name, Literal(str(agent).rsplit("agent-", 1)[-1])))
        g.add((agent, TKB.collaborationRole, role))
        g.add((agent, TKB.hasHand, hand))
        g.add((hand, RDF.type, TKB.Hand))
        g.add((hand, TKB.side, Literal(side)))
    for obj, cls, typ, role in ((leg, TKB.TableLeg, "table_leg", TKB.PartRole), (top, TKB.TableTop, "table_top", TKB.BaseRole)):
        g.add((demo, TKB.hasObject, obj))
        g.add((obj, TKB.name, Literal(str(obj).rsplit("object-", 1)[-1])))
        g.add((obj, RDF.type, cls))
        g.add((obj, TKB.objectType, Literal(typ)))
        g.add((obj, TKB.objectRole, role))
    occ = [  # k, motion, agent, hand, object, role, start, end, primitive
        (1, TKB.handover, asst, ah, leg, TKB.AssistantRole, 2.0, 4.0, p_hand),
        (2, TKB.hold, asst, ah, top, TKB.AssistantRole, 5.0, 20.0, p_hold),
        (3, TKB.screw, main, mh, leg, TKB.MainRole, 6.0, 18.0, p_screw),
    ]
    for k, motion, agent, hand, obj, role, s, e, prim in occ:
        o = URIRef(f"{d}o{k}")
        # Only the motion is asserted for o3: HermiT must classify it (tkb:Screwing, dul:Action).
        if k != 3:
            g.add((o, RDF.type, TKB.ActionOccurrence))
        g.add((demo, TKB.includesAction, o))
        g.add((o, TKB.motion, motion))
        g.add((o, TKB.performedBy, agent))
        g.add((o, TKB.usesHand, hand))
        g.add((o, TKB.actsOn, obj))
        g.add((o, TKB.collaborationRole, role))
        g.add((o, TKB.startTime, _d(s)))
        g.add((o, TKB.endTime, _d(e)))
        g.add((o, TKB.duration, _d(e - s)))
        g.add((o, TKB.instantiates, prim))
        tr = URIRef(f"{d}traj-o{k}")
        g.add((o, TKB.hasTrajectory, tr))
        g.add((tr, RDF.type, TKB.Trajectory))
        g.add((tr, TKB.arrayId, Literal(f"demo/{demo_id}/o{k}")))
        g.add((tr, TKB.frames, Literal(int((e - s) * 30))))
        g.add((tr, TKB.samples, Literal(50)))
        g.add((tr, TKB.rate, _d(30.0)))
        g.add((tr, TKB.keypoint, Literal("wrist")))
        g.add((tr, TKB.referenceFrame, top))
    o3 = URIRef(d + "o3")
    g.add((o3, TKB.target, top))
    pair = URIRef(d + "pair-1")
    g.add((pair, RDF.type, TKB.ObservedPair))
    g.add((pair, TKB.mainAction, o3))
    g.add((pair, TKB.assistiveAction, URIRef(d + "o2")))
    g.add((pair, TKB.constraint, TKB.meantime))
    g.add((pair, TKB.allenRelation, Literal("contains")))

    s = Graph()
    s.add((tk, RDF.type, TKB.AssemblyTask))
    s.add((tk, TKB.name, Literal(task)))
    s.add((tk, TKB.demonstrationCount, Literal(1)))
    for prim, name, motion, role, obj, atype in (
        (p_screw, "screw_table_leg1", TKB.screw, TKB.MainRole, leg, "main action"),
        (p_hold, "hold_table_top", TKB.hold, TKB.AssistantRole, top, "assistive action"),
        (p_hand, "handover_table_leg1", TKB.handover, TKB.AssistantRole, leg, "assistive action"),
    ):
        # Primitive types are left to HermiT (tkb:MainAction / tkb:AssistiveAction are defined classes).
        s.add((prim, RDF.type, TKB.ActionPrimitive))
        s.add((prim, TKB.name, Literal(name)))
        s.add((prim, TKB.task, tk))
        s.add((prim, TKB.motion, motion))
        s.add((prim, TKB.collaborationRole, role))
        s.add((prim, TKB.actsOn, obj))
        s.add((prim, TKB.actionType, Literal(atype)))
        s.add((prim, TKB.occurrenceCount, Literal(1)))
        for p in (TKB.meanDuration, TKB.minDuration, TKB.maxDuration):
            s.add((prim, p, _d(12.0)))
    cp = URIRef(t + "pair-1")
    s.add((cp, RDF.type, TKB.CooperativePair))
    s.add((cp, TKB.task, tk))
    s.add((cp, TKB.mainAction, p_screw))
    s.add((cp, TKB.assistiveAction, p_hold))
    s.add((cp, TKB.assistiveSequence, Literal("hold_table_top")))
    s.add((cp, TKB.constraint, TKB.meantime))
    s.add((cp, TKB.allenRelation, Literal("contains")))
    s.add((cp, TKB.support, Literal(1)))
    s.add((cp, TKB.priorSupport, Literal(0)))
    s.add((cp, TKB.meantimeSupport, Literal(1)))
    graph = URIRef(t + "graph")
    s.add((graph, RDF.type, TKB.TaskGraph))
    s.add((graph, TKB.task, tk))
    s.add((graph, TKB.demonstrationCount, Literal(1)))
    s.add((graph, TKB.graphJson, Literal("{}")))
    s.add((graph, TKB.modelJson, Literal("{}")))
    nodes = []
    for name, prim in (("handover_table_leg1", p_hand), ("hold_table_top@screw_table_leg1", p_hold), ("screw_table_leg1", p_screw)):
        n = URIRef(t + "node-" + name.replace("@", "%40"))
        nodes.append(n)
        s.add((graph, TKB.hasNode, n))
        s.add((n, RDF.type, TKB.TaskGraphNode))
        s.add((n, TKB.name, Literal(name)))
        s.add((n, TKB.nodePrimitive, prim))
        s.add((n, TKB.support, Literal(1)))
    s.add((nodes[1], TKB.pairedWith, nodes[2]))
    edge = URIRef(t + "edge-1")
    s.add((graph, TKB.hasEdge, edge))
    s.add((edge, RDF.type, TKB.PrecedenceEdge))
    s.add((edge, TKB.source, nodes[0]))
    s.add((edge, TKB.targetNode, nodes[2]))
    s.add((edge, TKB.support, Literal(1)))
    root, par = URIRef(t + "htn-0"), URIRef(t + "htn-1")
    s.add((graph, TKB.hasModelRoot, root))
    s.add((root, RDF.type, TKB.SequentialNode))
    s.add((par, RDF.type, TKB.ParallelNode))
    s.add((root, TKB.hasChild, par))
    s.add((par, TKB.childIndex, Literal(1)))
    for i, n in enumerate(nodes):
        leaf = URIRef(t + f"htn-{i + 2}")
        s.add((leaf, RDF.type, TKB.PrimitiveNode))
        s.add((leaf, TKB.name, Literal(str(n).rsplit("-", 1)[-1])))
        s.add((root if i == 0 else par, TKB.hasChild, leaf))
        s.add((leaf, TKB.childIndex, Literal(0 if i == 0 else i - 1)))
    return {demo_graph(demo_id): g, task_graph(task): s}


def merged(graphs: dict[str, Graph]) -> Graph:
    out = Graph()
    for g in graphs.values():
        out += g
    return out
