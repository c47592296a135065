"""Pictures of a task model (Figure 5 style): the task graph (left) and the hierarchical model (right).

SVG is written directly (one ``<g class="node">`` per task-graph node, one ``<g class="htn-...">`` per
tree node); PNG is drawn with matplotlib (Agg) from the same layouts. Input is the task model's JSON.
"""

from __future__ import annotations

import io
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from ingest.export.layout import ROW_H, DagLayout, TreeLayout, dag_layout, tree_layout

ROLE_FILL = {"main": "#cfe2ff", "assistant": "#ffe5c2", "joint": "#d3f2d3"}
KIND_FILL = {"sequential": "#4a7bd0", "parallel": "#d08a2a", "partial": "#b03a6a", "meantime": "#2a9d6a"}
BOX_H = 24.0
GAP = 40.0
TITLE_H = 28.0
LEGEND_H = 26.0


def _legend(what: str) -> list[tuple[str, str, str, float]]:
    """The legend's entries (kind, label, colour, x) for a picture: role fills and edge styles for the
    graph, node kinds for the tree; x from the labels' widths."""
    items: list[tuple[str, str, str]] = []
    if what != "tree":
        items += [("box", f"{r} action", c) for r, c in ROLE_FILL.items()]
        items += [("line", "precedence", "#555"), ("dash", "unconfirmed precedence", "#555")]
    if what != "graph":
        items += [("dot", k, c) for k, c in KIND_FILL.items()]
    out, x = [], 12.0
    for kind, label, colour in items:
        out.append((kind, label, colour, x))
        x += 30.0 + len(label) * 6.2 + 18.0
    return out


def _layouts(model: dict[str, Any]) -> tuple[DagLayout, TreeLayout]:
    """The task graph's and the tree's layouts of a model JSON."""
    nodes = [n["id"] for n in model["nodes"]]
    edges = [(e["source"], e["target"]) for e in model["edges"]]
    return dag_layout(nodes, edges), tree_layout(model["htn"])


def _role(model: dict[str, Any]) -> dict[str, str | None]:
    """Node id -> role (None when unknown)."""
    return {n["id"]: n.get("role") for n in model["nodes"]}


def _svg_graph(model: dict[str, Any], lay: DagLayout, ox: float, oy: float) -> list[str]:
    """SVG lines of the task graph, offset by (ox, oy)."""
    role = _role(model)
    out = ['<g class="task-graph">']
    for e in model["edges"]:
        a, b = e["source"], e["target"]
        (x1, y1), (x2, y2) = lay.pos[a], lay.pos[b]
        pts = [(x1 + lay.width[a] / 2, y1), *lay.routes.get((a, b), []), (x2 - lay.width[b] / 2, y2)]
        d = f"M{pts[0][0] + ox:.1f},{pts[0][1] + oy:.1f}"
        for (px, py), (qx, qy) in zip(pts, pts[1:], strict=False):
            mx = (px + qx) / 2
            d += f" C{mx + ox:.1f},{py + oy:.1f} {mx + ox:.1f},{qy + oy:.1f} {qx + ox:.1f},{qy + oy:.1f}"
        dash = "" if e.get("confirmed", True) else ' stroke-dasharray="5,3"'
        out.append(f'<path class="edge" data-source={quoteattr(a)} data-target={quoteattr(b)} d="{d}" '
                   f'fill="none" stroke="#555" stroke-width="1.3"{dash} marker-end="url(#arrow)">'
                   f'<title>{escape(a)} \u2192 {escape(b)} (support {e.get("support")})</title></path>')
    for n in model["nodes"]:
        v = n["id"]
        x, y = lay.pos[v]
        w = lay.width[v]
        fill = ROLE_FILL.get(role[v] or "", "#eeeeee")
        out.append(
            f'<g class="node" id={quoteattr("node-" + v)}><title>{escape(v)} (role {escape(str(role[v]))}, '
            f'support {n.get("support")})</title>'
            f'<rect x="{x - w / 2 + ox:.1f}" y="{y - BOX_H / 2 + oy:.1f}" width="{w:.1f}" height="{BOX_H}" rx="6" '
            f'fill="{fill}" stroke="#333"/>'
            f'<text x="{x + ox:.1f}" y="{y + 4 + oy:.1f}" text-anchor="middle">{escape(v)}</text></g>')
    out.append("</g>")
    return out


def _svg_tree(lay: TreeLayout, ox: float, oy: float) -> list[str]:
    """SVG lines of the tree, offset by (ox, oy)."""
    out = ['<g class="htn">']
    by_id = {it["id"]: it for it in lay.items}
    for it in lay.items:
        if it["parent"] is None:
            continue
        p = by_id[it["parent"]]
        x1, y1, x2, y2 = p["x"] + ox, p["y"] + oy, it["x"] + ox, it["y"] + oy
        out.append(f'<path class="tree-edge" d="M{x1:.1f},{y1:.1f} H{(x1 + x2) / 2:.1f} V{y2:.1f} H{x2:.1f}" '
                   'fill="none" stroke="#777"/>')
    for it in lay.items:
        x, y = it["x"] + ox, it["y"] + oy
        if it["kind"] == "primitive":
            w = len(it["label"]) * 6.8 + 16
            out.append(f'<g class="htn-primitive" data-node={quoteattr(it["node"])}>'
                       f'<rect x="{x:.1f}" y="{y - BOX_H / 2:.1f}" width="{w:.1f}" height="{BOX_H}" rx="4" '
                       f'fill="#f6f6f6" stroke="#444"/><text x="{x + 8:.1f}" y="{y + 4:.1f}">{escape(it["label"])}</text></g>')
        else:
            extra = ""
            if it.get("ordering"):
                extra = "<title>ordering (child indices): " + escape(", ".join(f"{a}<{b}" for a, b in it["ordering"])) + "</title>"
            out.append(f'<g class="htn-{it["kind"]}">{extra}<circle cx="{x:.1f}" cy="{y:.1f}" r="7" '
                       f'fill="{KIND_FILL[it["kind"]]}"/><text x="{x - 9:.1f}" y="{y - 10:.1f}" '
                       f'font-size="11" fill="{KIND_FILL[it["kind"]]}">{escape(it["label"])}</text></g>')
    out.append("</g>")
    return out


def _svg_legend(legend: list[tuple[str, str, str, float]], y: float) -> list[str]:
    """SVG lines of the legend, centred on height ``y``."""
    out = ['<g class="legend">']
    for kind, label, colour, x in legend:
        if kind == "box":
            out.append(f'<rect x="{x:.1f}" y="{y - 7:.1f}" width="24" height="14" rx="4" fill="{colour}" stroke="#333"/>')
        elif kind == "dot":
            out.append(f'<circle cx="{x + 12:.1f}" cy="{y:.1f}" r="5" fill="{colour}"/>')
        else:
            dash = ' stroke-dasharray="5,3"' if kind == "dash" else ""
            out.append(f'<path d="M{x:.1f},{y:.1f} H{x + 24:.1f}" stroke="{colour}" stroke-width="1.3"{dash} '
                       'marker-end="url(#arrow)"/>')
        out.append(f'<text x="{x + 30:.1f}" y="{y + 4:.1f}" font-size="11">{escape(label)}</text>')
    out.append("</g>")
    return out


def svg(model: dict[str, Any], what: str = "both") -> str:
    """An SVG drawing of a task model: the task graph, the hierarchical model, or both.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.
    what : {"both", "graph", "tree"}, default "both"
        ``both`` puts (a) the task graph and (b) the tree side by side, like the paper's Figure 5.

    Returns
    -------
    str
        An SVG document: one ``<g class="node">`` per task-graph node (filled by role,
        unconfirmed edges dashed), one ``<g class="htn-<type>">`` per tree node, and a
        ``<g class="legend">`` naming the fills, edge styles and node kinds.

    Raises
    ------
    ValueError
        For any other ``what``.

    See Also
    --------
    ingest.export.layout.dag_layout, ingest.export.layout.tree_layout : the layouts.

    Notes
    -----
    O(layout + n + e); written as text, no Graphviz or matplotlib.

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> doc = svg(learn_sequences([["a", "b", "c"], ["a", "c", "b"]]).to_json())
    >>> doc.splitlines()[0], doc.count('<g class="node"'), doc.count('<g class="htn-')
    ('<?xml version="1.0" encoding="UTF-8"?>', 3, 5)
    """
    if what not in ("graph", "tree", "both"):
        raise ValueError(f"what must be graph, tree or both, got {what!r}")
    glay, tlay = _layouts(model)
    gw, gh = glay.size if what != "tree" else (0.0, 0.0)
    tw, th = tlay.size if what != "graph" else (0.0, 0.0)
    legend = _legend(what)
    width = max(gw + tw + (GAP if what == "both" else 0.0), legend[-1][3] + 30.0 + len(legend[-1][1]) * 6.2 + 12.0)
    height = max(gh, th) + TITLE_H + LEGEND_H
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.1f} {height:.1f}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">',
        '<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" '
        'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#555"/></marker></defs>',
        f'<rect width="{width:.1f}" height="{height:.1f}" fill="white"/>',
        f'<title>{escape(str(model.get("task", "task")))}: task graph and hierarchical task model</title>',
    ]
    if what != "tree":
        parts.append(f'<text x="12" y="18" font-weight="bold">(a) task graph of {escape(str(model.get("task")))} '
                     f'({len(model["nodes"])} actions, {model.get("demonstrations", "?")} demonstrations)</text>')
        parts += _svg_graph(model, glay, 0.0, TITLE_H)
    if what != "graph":
        ox = gw + GAP if what == "both" else 0.0
        parts.append(f'<text x="{ox + 12:.1f}" y="18" font-weight="bold">(b) hierarchical task model</text>')
        parts += _svg_tree(tlay, ox, TITLE_H)
    parts += _svg_legend(legend, height - LEGEND_H / 2)
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def png(model: dict[str, Any], what: str = "both", dpi: int = 100) -> bytes:
    """A PNG drawing of a task model (matplotlib, Agg) with the same layout as :func:`svg`.

    Parameters
    ----------
    model : dict
        ``TaskModel.to_json()``.
    what : {"both", "graph", "tree"}, default "both"
        As for :func:`svg`.
    dpi : int, default 100
        Pixels per inch; the canvas is capped at 12000 px a side (everything scaled down).

    Returns
    -------
    bytes
        A PNG file.

    Raises
    ------
    ValueError
        For an unknown ``what``.

    Notes
    -----
    O(layout + n + e) patches, dominated by matplotlib's rendering.

    Examples
    --------
    >>> from ingest.taskgraph.model import learn_sequences
    >>> png(learn_sequences([["a", "b"]]).to_json(), "graph")[1:4]  # the PNG signature
    b'PNG'
    """
    if what not in ("graph", "tree", "both"):
        raise ValueError(f"what must be graph, tree or both, got {what!r}")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    glay, tlay = _layouts(model)
    gw, gh = glay.size if what != "tree" else (0.0, 0.0)
    tw, th = tlay.size if what != "graph" else (0.0, 0.0)
    legend = _legend(what)
    width = max(gw + tw + (GAP if what == "both" else 0.0), legend[-1][3] + 30.0 + len(legend[-1][1]) * 6.2 + 12.0)
    height = max(gh, th) + TITLE_H + LEGEND_H
    # Cap the canvas (a huge task still gives a sane file); fonts are in pixels at the given dpi.
    scale = min(1.0, 12000.0 / width, 12000.0 / height)
    fig = Figure(figsize=(width * scale / dpi, height * scale / dpi), dpi=dpi)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.axis("off")
    fs = 9 * scale
    role = _role(model)
    if what != "tree":
        ax.text(12, 18, f"(a) task graph of {model.get('task')}", fontsize=fs + 1, weight="bold")
        for e in model["edges"]:
            a, b = e["source"], e["target"]
            (x1, y1), (x2, y2) = glay.pos[a], glay.pos[b]
            pts = [(x1 + glay.width[a] / 2, y1), *glay.routes.get((a, b), []), (x2 - glay.width[b] / 2, y2)]
            for k, (p, q) in enumerate(zip(pts, pts[1:], strict=False)):
                last = k == len(pts) - 2
                ax.add_patch(FancyArrowPatch((p[0], p[1] + TITLE_H), (q[0], q[1] + TITLE_H),
                                             arrowstyle="-|>" if last else "-", mutation_scale=10 * scale,
                                             color="#555", lw=1.0 * scale,
                                             linestyle="-" if e.get("confirmed", True) else "--"))
        for n in model["nodes"]:
            v = n["id"]
            x, y = glay.pos[v]
            w = glay.width[v]
            ax.add_patch(FancyBboxPatch((x - w / 2, y - BOX_H / 2 + TITLE_H), w, BOX_H, boxstyle="round,pad=0,rounding_size=5",
                                        fc=ROLE_FILL.get(role[v] or "", "#eeeeee"), ec="#333", lw=0.8 * scale))
            ax.text(x, y + TITLE_H, v, ha="center", va="center", fontsize=fs)
    if what != "graph":
        ox = gw + GAP if what == "both" else 0.0
        ax.text(ox + 12, 18, "(b) hierarchical task model", fontsize=fs + 1, weight="bold")
        by_id = {it["id"]: it for it in tlay.items}
        for it in tlay.items:
            if it["parent"] is not None:
                p = by_id[it["parent"]]
                xm = (p["x"] + it["x"]) / 2 + ox
                ax.plot([p["x"] + ox, xm, xm, it["x"] + ox], [p["y"] + TITLE_H, p["y"] + TITLE_H, it["y"] + TITLE_H,
                        it["y"] + TITLE_H], color="#777", lw=0.8 * scale)
        for it in tlay.items:
            x, y = it["x"] + ox, it["y"] + TITLE_H
            if it["kind"] == "primitive":
                ax.text(x + 8, y, it["label"], va="center", fontsize=fs,
                        bbox={"boxstyle": "round,pad=0.3", "fc": "#f6f6f6", "ec": "#444", "lw": 0.6 * scale})
            else:
                ax.plot([x], [y], "o", color=KIND_FILL[it["kind"]], ms=8 * scale)
                ax.text(x - 9, y - 10, it["label"], fontsize=fs * 0.9, color=KIND_FILL[it["kind"]])
    ly = height - LEGEND_H / 2
    for kind, label, colour, x in legend:
        if kind == "box":
            ax.add_patch(FancyBboxPatch((x, ly - 7), 24, 14, boxstyle="round,pad=0,rounding_size=4", fc=colour,
                                        ec="#333", lw=0.8 * scale))
        elif kind == "dot":
            ax.plot([x + 12], [ly], "o", color=colour, ms=8 * scale)
        else:
            ax.add_patch(FancyArrowPatch((x, ly), (x + 24, ly), arrowstyle="-|>", mutation_scale=10 * scale, color=colour,
                                         lw=1.0 * scale, linestyle="--" if kind == "dash" else "-"))
        ax.text(x + 30, ly, label, va="center", fontsize=fs * 0.95)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, facecolor="white")
    return buf.getvalue()


__all__ = ["svg", "png", "ROW_H"]
