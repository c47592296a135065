"""Task-graph construction speed: m demonstrations x n actions of a random series-parallel task.

Measures, on the same input in one run:
- ``hasse``: our graph construction (positions -> vectorised pairwise counts -> precedence ->
  closure -> transitive reduction), and the whole ``learn_sequences`` (plus PRM, ISA, HTN tree,
  interleaving, suggestion);
- ``paper``: the paper's method in plain Python (generationPRM going through all sequences for
  every pair, with one position map per sequence built first: ``paper_baseline``; the word-for-word
  ``paper_literal`` is O(n) slower and is timed by ``bench_targets.py``), and our vectorised Algorithm 1.
Prints seconds (best of 3) and ratios. Usage: ``python bench/bench_taskgraph.py [--m 1000] [--n 200] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ingest.taskgraph.htn import random_execution  # noqa: E402
from ingest.taskgraph.model import learn_sequences  # noqa: E402
from ingest.taskgraph.paper_algorithm import paper_baseline  # noqa: E402
from ingest.taskgraph.precedence import (  # noqa: E402
    acyclic_order,
    before_counts,
    disambiguate,
    node_order,
    positions,
    primitive_relationship_matrix,
    transitive_reduction,
)


def random_sp_tree(n: int, rng: np.random.Generator) -> dict:
    """A random series-parallel tree over n0..n{n-1}: split the leaves into 2-4 runs, alternate kinds."""
    counter = iter(range(n))

    def rec(size: int, kind: str) -> dict:
        if size == 1:
            return {"type": "primitive", "node": f"n{next(counter)}", "children": []}
        k = int(min(size, rng.integers(2, 5)))
        cuts = np.sort(rng.choice(np.arange(1, size), size=k - 1, replace=False))
        sizes = np.diff(np.concatenate([[0], cuts, [size]]))
        nxt = "parallel" if kind == "sequential" else "sequential"
        return {"type": kind, "children": [rec(int(s), nxt) for s in sizes]}

    return rec(n, "sequential")


def hasse_graph(seqs: list[list[str]]) -> np.ndarray:
    seqs = disambiguate(seqs)
    nodes = node_order(seqs)
    before, both = before_counts(positions(seqs, nodes))
    prm = primitive_relationship_matrix(before, both)
    order, _ = acyclic_order(prm.T == 1, np.zeros(before.shape))
    return transitive_reduction(order)


def timed(f, *a, repeat: int = 3, **kw):  # noqa: ANN001, ANN002, ANN003, ANN201
    """Best of ``repeat`` runs (the machine is shared) and the last result."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        out = f(*a, **kw)
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--m", type=int, default=1000)
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    tree = random_sp_tree(args.n, rng)
    seqs = [random_execution(tree, rng) for _ in range(args.m)]
    print(f"input: m={args.m} demonstrations x n={args.n} actions (random series-parallel order)")

    t_graph, adj = timed(hasse_graph, seqs)
    t_learn, model = timed(learn_sequences, seqs)
    t_vpaper, vpaper = timed(learn_sequences, seqs, method="paper")
    t_paper, paper = timed(paper_baseline, seqs)

    assert int(adj.sum()) == model.graph.number_of_edges()
    assert set(paper.edges) == set(vpaper.graph.edges), "vectorised Algorithm 1 disagrees with the baseline"
    print(f"hasse graph construction (ours, numpy):        {t_graph:8.3f} s   {model.graph.number_of_edges()} edges")
    print(f"learn_sequences, full model (graph+PRM+HTN):    {t_learn:8.3f} s")
    print(f"paper Algorithm 1, vectorised PRM (ours):       {t_vpaper:8.3f} s   {vpaper.graph.number_of_edges()} edges")
    print(f"paper method, plain Python, position maps:      {t_paper:8.3f} s   {paper.number_of_edges()} edges")
    print(f"ratio paper-as-published / hasse graph:         {t_paper / t_graph:8.1f} x")
    print(f"ratio paper-as-published / full learn:          {t_paper / t_learn:8.1f} x")
    orphans = [v for v in paper.nodes if paper.in_degree(v) == 0]
    print(f"nodes without incoming edge: hasse {sum(1 for v in model.graph if model.graph.in_degree(v) == 0)}, "
          f"paper {len(orphans)}")


if __name__ == "__main__":
    main()
