"""The semantic model of a task: its skill library (paper section III.C).

Input: per demonstration its occurrences (``ingest.semantic.occurrences``), cooperative pairs with Allen
relation and prior/meantime constraint (``ingest.semantic.pairs``) and resampled wrist paths
(``ingest.semantic.trajectories``). Output, aggregated over every demonstration of the task:

- one **primitive** per (role, motion, object), named by ``ingest.semantic.names.primitive_names``, with
  its occurrences, count, mean/min/max duration and representative trajectory (mean and std of the
  occurrences' resampled paths);
- one **cooperative pair** per (main primitive, assistive primitive sequence), with the majority
  constraint, the most common Allen relation and its support: in how many demonstrations the
  constraint held (``prior_support`` / ``meantime_support`` for each).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from ingest.formats import ObjectInfo
from ingest.semantic.names import Key, primitive_names
from ingest.semantic.occurrences import Occurrence
from ingest.semantic.pairs import Pair
from ingest.semantic.trajectories import mean_and_std

ACTION_TYPES = {"main": "main action", "assistant": "assistive action", "joint": "joint action"}


@dataclass
class DemoFacts:
    """What one demonstration contributes to its task's skill library."""

    demo_id: str
    task: str
    occurrences: list[Occurrence]
    pairs: list[Pair]
    objects: dict[str, ObjectInfo]
    paths: dict[str, np.ndarray] = field(default_factory=dict)  # occurrence id -> resampled (n, 3)


@dataclass
class Primitive:
    name: str
    role: str
    motion: str
    object: str
    action_type: str
    occurrences: list[tuple[str, str]]  # (demo id, occurrence id)
    durations: list[float]
    mean_path: np.ndarray | None = None
    std_path: np.ndarray | None = None
    paths: int = 0  # occurrences with a trajectory

    @property
    def count(self) -> int:
        return len(self.occurrences)


@dataclass
class PairStats:
    main: str
    assistive: tuple[str, ...]  # in time order
    constraint: str | None  # the one that held in most demonstrations; meantime wins a tie
    allen: str  # most common relation over observations
    support: int  # demonstrations in which ``constraint`` held
    prior_support: int
    meantime_support: int
    demonstrations: list[str]  # where the pair was observed
    relations: dict[str, int] = field(default_factory=dict)


@dataclass
class SkillLibrary:
    task: str
    demo_ids: list[str]
    names: dict[Key, str]
    primitives: dict[str, Primitive]
    pairs: list[PairStats]
    objects: dict[str, ObjectInfo]


def skill_library(task: str, demos: list[DemoFacts]) -> SkillLibrary:
    """Aggregate the demonstrations of one task. O(n log n + P) for n occurrences and P observed pairs."""
    names = primitive_names(o.key for d in demos for o in d.occurrences)
    prims: dict[str, Primitive] = {}
    paths: dict[str, list[np.ndarray]] = defaultdict(list)
    for d in sorted(demos, key=lambda d: d.demo_id):
        for o in d.occurrences:
            name = names[o.key]
            p = prims.get(name)
            if p is None:
                p = prims[name] = Primitive(name, o.role, o.motion, o.object, ACTION_TYPES[o.role], [], [])
            p.occurrences.append((d.demo_id, o.id))
            p.durations.append(o.duration)
            if o.id in d.paths:
                paths[name].append(d.paths[o.id])
    for name, ps in paths.items():
        ms = mean_and_std(ps)
        if ms is not None:
            prims[name].mean_path, prims[name].std_path = ms
            prims[name].paths = len(ps)

    obs: dict[tuple[str, tuple[str, ...]], list[tuple[str, Pair]]] = defaultdict(list)
    for d in demos:
        for pr in d.pairs:
            key = (names[pr.main.key], tuple(names[a.key] for a in pr.assistive))
            obs[key].append((d.demo_id, pr))
    pairs = [_aggregate(main, assist, items) for (main, assist), items in sorted(obs.items())]

    objects: dict[str, ObjectInfo] = {}
    for d in sorted(demos, key=lambda d: d.demo_id):
        for oid, info in d.objects.items():
            objects.setdefault(oid, info)
    return SkillLibrary(task, sorted(d.demo_id for d in demos), names, dict(sorted(prims.items())), pairs, objects)


def _aggregate(main: str, assist: tuple[str, ...], items: list[tuple[str, Pair]]) -> PairStats:
    held: dict[str, set[str]] = {"prior": set(), "meantime": set()}
    relations: Counter[str] = Counter()
    for demo_id, pr in items:
        relations[pr.relation] += 1
        if pr.constraint in held:
            held[pr.constraint].add(demo_id)
    n_prior, n_meantime = len(held["prior"]), len(held["meantime"])
    constraint = None
    if n_prior or n_meantime:
        constraint = "meantime" if n_meantime >= n_prior else "prior"
    allen = min(relations, key=lambda r: (-relations[r], r))
    return PairStats(
        main, assist, constraint, allen, max(n_prior, n_meantime), n_prior, n_meantime,
        sorted({d for d, _ in items}), dict(sorted(relations.items())),
    )
