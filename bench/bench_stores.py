"""Stores side by side: planner lookup latency (cold/warm), ingest throughput, and ``/primitives`` as the
number of demonstrations grows (issue 16).

Servers are real processes started here on free loopback ports (``oxigraph serve``, Debian's
``virtuoso-t``), the helpers of the tests (``tests/oxiserver.py``, ``tests/virtuososerver.py``).

1. ingest: ``--ingest`` simulated segments/1 demonstrations of one task through a worker pool
   (processes=0, all submitted first) into each store: demonstrations per second;
2. latency: the planner lookups (``find_primitives`` with a task, ``assistive_for``, ``task_model``,
   ``next_nodes``) on that data: the first call on a fresh store handle (cold) and the median of
   ``--repeat`` calls (warm), in ms;
3. scaling: ``find_primitives`` (with its task: the task's graph; without: the server's union) after
   padding the store with copies of a real demonstration graph up to 10, 100, 1,000 and 10,000 graphs
   (embedded and Oxigraph server; bulk-loaded as N-Quads, so generating them costs seconds), cold
   (first call after the write) / warm median in ms, and the warm ratio 10,000 / 10. The Oxigraph
   server's handle has the queue's shared write counter, as under ``taskkb serve``, so the task names
   of a lookup over all tasks are memoised there too (``Store.memo``). ``--old-union`` adds the former union (every graph sent as
   ``default-graph-uri``) up to 100 graphs, for comparison (at 1,000 it passes the 60 s request timeout
   on a loaded machine).

    .venv/bin/python bench/bench_stores.py [--ingest 10] [--repeat 20] [--sizes 10,100,1000,10000] [--no-virtuoso] [--best] [--only-scaling]
    .venv/bin/python bench/bench_stores.py --queue-version [--sizes ...]   (the job queue's write counter only)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import pyoxigraph as ox  # noqa: E402
from oxiserver import OxigraphServer  # noqa: E402

from app.services.skills import assistive_for, find_primitives  # noqa: E402
from app.services.tasks import next_nodes, task_model  # noqa: E402
from ingest.jobs import JobQueue  # noqa: E402
from ingest.parser.simulate import simulate  # noqa: E402
from ingest.pipeline import Ingestor  # noqa: E402
from ingest.worker import WorkerPool  # noqa: E402
from ontology.arrays import ArrayStore  # noqa: E402
from ontology.backends.oxigraph import OxigraphStore  # noqa: E402
from ontology.backends.profiles import open_remote  # noqa: E402
from ontology.backends.remote import RemoteStore  # noqa: E402
from ontology.store import Store  # noqa: E402
from ontology.vocab import TKB, demo_graph  # noqa: E402
from queries import loader  # noqa: E402

TASK = "ikea_lack"


def ms(fn: Callable[[], object], repeat: int, best: bool = False) -> tuple[float, float]:
    """(first call, median of ``repeat`` more) in ms; with ``best`` the fastest of them instead of the
    median (robust when other processes share the cores)."""
    t = time.perf_counter()
    fn()
    cold = (time.perf_counter() - t) * 1000
    xs = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        xs.append((time.perf_counter() - t) * 1000)
    return cold, (min(xs) if best else statistics.median(xs))


def ingest(store: Store, payloads: list[bytes], tmp: str) -> float:
    """Demonstrations per second through a worker pool (processes=0) into ``store``."""
    q = JobQueue(f"{tmp}/jobs.sqlite")
    for p in payloads:
        q.submit(p)
    pool = WorkerPool(q, Ingestor(store, ArrayStore(f"{tmp}/arrays")), processes=0)
    t = time.perf_counter()
    pool.start()
    assert pool.drain(1800), "ingest did not finish"
    dt = time.perf_counter() - t
    pool.stop()
    failed = q.counts()["failed"]
    assert failed == 0, f"{failed} jobs failed"
    return len(payloads) / dt


def lookups(store: Store) -> dict[str, Callable[[], object]]:
    """The planner lookups timed, on a main action of the task."""
    model = task_model(store, TASK)
    assert model is not None
    node = next(n for n in model["nodes"] if n.get("primitive") and n.get("role") == "main")
    assert find_primitives(store, node["motion"], node["object"], TASK), "no primitive found"
    return {
        "/primitives?task=": lambda: find_primitives(store, node["motion"], node["object"], TASK),
        "/primitives (all tasks)": lambda: find_primitives(store, node["motion"], node["object"]),
        "/actions/{a}/assistive": lambda: assistive_for(store, node["primitive"], TASK),
        "/tasks/{t}/graph": lambda: task_model(store, TASK),
        "/tasks/{t}/next": lambda: next_nodes(store, TASK, []),
    }


def pad_nquads(template: str, first: int, last: int) -> bytes:
    """Copies ``first..last-1`` of a demonstration graph's N-Quads, each renamed to a graph of its own."""
    return "".join(template.replace("/demo/bench-0000", f"/demo/pad-{k:05d}") for k in range(first, last)).encode()


def queue_version(sizes: list[int], tmp: str) -> None:
    """``JobQueue.version()`` (asked on every cached answer and memoised lookup) as the finished jobs
    grow: fastest and median of 30 calls, ms (rows inserted straight into a fresh job table)."""
    q = JobQueue(f"{tmp}/version.sqlite")
    have = 0
    for n in sizes:
        rows = [(f"j{k}", f"d{k}", "t", "h", "done", 0.0, 0.0) for k in range(have, n)]
        with q._lock:
            q._db.executemany("INSERT INTO jobs (job, demo_id, task, content_hash, state, created, updated)"
                              " VALUES (?,?,?,?,?,?,?)", rows)
        have = n
        xs = []
        for _ in range(30):
            t = time.perf_counter()
            q.version()
            xs.append((time.perf_counter() - t) * 1000)
        print(f"{n:6d} finished jobs: JobQueue.version() fastest {min(xs):.3f} ms, median {statistics.median(xs):.3f} ms")
    q.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ingest", type=int, default=10, help="simulated segments/1 demonstrations to ingest (the smallest size)")
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--sizes", default="10,100,1000,10000")
    ap.add_argument("--no-virtuoso", action="store_true")
    ap.add_argument("--best", action="store_true", help="scaling: the fastest warm call instead of the median")
    ap.add_argument("--scaling", choices=["both", "embedded", "oxigraph"], default="both",
                    help="which stores the scaling section grows")
    ap.add_argument("--only-scaling", action="store_true", help="skip the ingest and latency sections")
    ap.add_argument("--old-union", action="store_true", help="also time the former union (every graph listed)")
    ap.add_argument("--optimize", action="store_true", help="scaling: compact the embedded store after each padding "
                    "(bulk-loaded files stay uncompacted until RocksDB's background compaction runs)")
    ap.add_argument("--queue-version", action="store_true", help="only: the job queue's write counter vs finished jobs")
    args = ap.parse_args()
    if args.queue_version:
        with tempfile.TemporaryDirectory(prefix="taskkb-bench-version-") as tmp:
            queue_version([int(x) for x in args.sizes.split(",")], tmp)
        return 0
    payloads = []
    for seed in range(args.ingest):
        _, truth = simulate(seed, legs=2, demo_id=f"bench-{seed:04d}")
        payloads.append(json.dumps(truth).encode())

    with tempfile.TemporaryDirectory(prefix="taskkb-bench-stores-") as tmp:
        oxi = OxigraphServer(Path(tmp) / "oxigraph")
        oxi.start()
        servers: list[object] = [oxi]
        stores: dict[str, Callable[[], Store]] = {
            "embedded (RocksDB)": (lambda p=f"{tmp}/embedded": OxigraphStore(p)),
            "oxigraph server": (lambda: open_remote(f"oxigraph+{oxi.url}")),
        }
        if not args.no_virtuoso:
            from virtuososerver import VirtuosoServer

            virt = VirtuosoServer(Path(tmp) / "virtuoso")
            virt.start()
            servers.append(virt)
            stores["virtuoso"] = lambda: open_remote(virt.store_url)
        try:
            print(f"== ingest: {args.ingest} segments/1 demonstrations of one task (worker pool, processes=0)")
            for name, opener in stores.items():
                s = opener()
                rate = ingest(s, payloads, f"{tmp}/ingest-{name.split()[0]}")
                s.close()
                print(f"{name:22s} {rate:7.2f} demos/s")
            if args.only_scaling:
                stores.pop("virtuoso", None)
            print(f"\n== latency, ms: cold (first call, fresh handle) / warm (median of {args.repeat})")
            names = list(lookups(stores["oxigraph server"]()))
            print(f"{'':22s} " + " ".join(f"{n:>26s}" for n in names))
            for name, opener in ({} if args.only_scaling else stores).items():
                s = opener()
                row = [ms(fn, args.repeat) for fn in lookups(s).values()]
                print(f"{name:22s} " + " ".join(f"{c:12.2f} / {w:10.2f}" for c, w in row))
                s.close()

            sizes = [int(x) for x in args.sizes.split(",")]
            how = "fastest" if args.best else "median"
            print(f"\n== /primitives vs number of demonstration graphs, ms: cold (first call after the padding "
                  f"was written) / warm ({how} of {args.repeat})")
            template_store = stores["oxigraph server"]()
            one = template_store.get_graph(demo_graph("bench-0000"))
            g0 = demo_graph("bench-0000")
            nq = "".join(f"{line.rstrip()[:-1].rstrip()} <{g0}> .\n"
                         for line in one.serialize(format="nt").splitlines() if line.strip())
            print(f"(each padding graph: a copy of one real demonstration graph, {len(one)} triples)")
            for name in [n for n in ("embedded (RocksDB)", "oxigraph server") if args.scaling in ("both", n.split()[0])]:
                s = stores[name]()
                # as `taskkb serve` does: the queue's shared write counter says when memoised lookups
                # (the task names) are stale; the embedded store counts its own writes
                queue = JobQueue(f"{tmp}/scaling-{name.split()[0]}.sqlite")
                if not s.exclusive:
                    s.version_source = queue.version
                fns = lookups(s)
                have = args.ingest
                results = []
                for n in sizes:
                    if n > have:
                        body = pad_nquads(nq, have, n)
                        t = time.perf_counter()
                        if isinstance(s, OxigraphStore):
                            s._s.bulk_load(body, format=ox.RdfFormat.N_QUADS)
                            if args.optimize:  # RocksDB compacted, as its background compaction leaves it
                                s._s.optimize()
                        else:
                            req = urllib.request.Request(f"{oxi.url}/store", data=body, method="POST",
                                                         headers={"Content-Type": "application/n-quads"})
                            with urllib.request.urlopen(req, timeout=600):
                                pass
                        load = time.perf_counter() - t
                        s.writes += 1  # bulk_load / POST bypass the handle's write counter
                        queue.bump_version()
                        have = n
                    else:
                        load = 0.0
                    task = ms(fns["/primitives?task="], args.repeat, best=args.best)
                    union = ms(fns["/primitives (all tasks)"], args.repeat, best=args.best)
                    old = None
                    if args.old_union and name == "oxigraph server" and n <= 100:
                        generic = RemoteStore.from_url(oxi.url)  # the former union: every graph listed
                        motion, obj = _motion_object(generic)
                        old = ms(lambda g=generic, m=motion, o=obj: loader.run(  # the former lookup: the union
                            g, "find_primitives", motion=TKB[m], object=o, task=None), 3, best=args.best)[1]
                    results.append((n, task[1], union[1], old))
                    print(f"{name:22s} {n:6d} graphs: task graph {task[0]:8.2f} / {task[1]:6.2f}   "
                          f"all tasks {union[0]:8.2f} / {union[1]:6.2f}"
                          + (f"   former union (every graph listed) {old:9.2f}" if old is not None else "")
                          + f"   (padding loaded in {load:.1f} s)", flush=True)
                first, last = results[0], results[-1]
                print(f"{name:22s} ratio {last[0]}/{first[0]} graphs (warm): task graph {last[1] / first[1]:.2f}x, "
                      f"all tasks {last[2] / first[2]:.2f}x")
                queue.close()
                s.close()
        finally:
            for srv in servers:
                srv.stop()  # type: ignore[attr-defined]
    return 0


def _motion_object(store: Store) -> tuple[str, str]:
    """(motion, object) of the main action :func:`lookups` times."""
    model = task_model(store, TASK)
    assert model is not None
    node = next(n for n in model["nodes"] if n.get("primitive") and n.get("role") == "main")
    return node["motion"], node["object"]


if __name__ == "__main__":
    sys.exit(main())
