"""The stored demonstrations: the list, one demonstration with its occurrences, its segments (what
the timeline and relearning are drawn from), and the bundled LACK demonstrations a first start loads.
"""

from __future__ import annotations

import glob
import json
import logging
import os

from app.models.demonstrations import DemoDetail, DemoPage, DemoSummary, OccurrenceOut
from app.services import instant, integer, local_name, number, role_name, text
from ingest.export.timeline import timeline_png, timeline_svg
from ingest.formats import Segments
from ingest.input_limits import InputLimits
from ingest.jobs import JobQueue
from ingest.worker import WorkerPool
from ontology.store import Store
from ontology.vocab import demo_graph
from queries import loader

log = logging.getLogger("taskkb.demonstrations")


def importers() -> list[str]:
    """The recording formats an upload may come in besides tracks/1 and segments/1."""
    from ingest.parser.importers import IMPORTERS

    return list(IMPORTERS)


def import_payload(fmt: str, mapping: bytes, mapping_name: str, files: list[tuple[str, bytes]]) -> tuple[bytes, str]:
    """One job payload of a recording in an importer's format and its mapping (checked; converted by
    the worker): :func:`ingest.parser.importers.import_bundle.pack`."""
    from ingest.parser.importers.import_bundle import pack

    return pack(fmt, mapping, mapping_name, files)


def input_caps(settings: object) -> InputLimits:
    """What one upload may hold, from the settings (``max_frames``, ``max_hands``, ...)."""
    return InputLimits.from_settings(settings)


def list_demonstrations(store: Store, offset: int = 0, limit: int = 50, task: str | None = None) -> DemoPage:
    """A page of the stored demonstrations (of one task, or of all), in id order."""
    if offset < 0 or limit < 0:
        raise ValueError("offset and limit must be >= 0")
    rows = loader.run(store, "demonstrations", task=task).rows
    items = [DemoSummary(demo_id=str(r["demo_id"]), task=str(r["task"]), format=str(r["format"]),
                         content_hash=str(r["hash"]), duration=number(r, "duration"),
                         occurrences=integer(r, "occurrences"), ingested=instant(r, "ingested"))
             for r in rows[offset:offset + limit]]
    return DemoPage(total=len(rows), offset=offset, limit=limit, items=items)


def get_demonstration(store: Store, demo_id: str) -> DemoDetail | None:
    """A stored demonstration with its segments and occurrences; None if unknown."""
    rows = loader.run(store, "demonstration", demo_id=demo_id).rows
    if not rows:
        return None
    r = rows[0]
    seg = json.loads(str(r["segments"]))
    occs = [OccurrenceOut(
        id=str(o["id"]), primitive=text(o, "primitive"), role=role_name(o["role"]),
        motion=local_name(o["motion"]) or "", object=str(o["object"]), target=text(o, "target"),
        start=number(o, "start"), end=number(o, "end"),
        agents=sorted(filter(None, str(o.get("agents", "")).split(","))),
        hands=sorted(filter(None, str(o.get("hands", "")).split(","))),
        trajectory_id=text(o, "array_id"),
    ) for o in loader.run(store, "demo_occurrences", demo_id=demo_id).rows]
    return DemoDetail(demo_id=demo_id, task=str(r["task"]), format=str(r["format"]), content_hash=str(r["hash"]),
                      duration=number(r, "duration"), ingested=instant(r, "ingested"), agents=seg.get("agents", {}), segments=seg.get("segments", []),
                      occurrences=occs)


def stored_segments(segments_json: str) -> Segments:
    """A demonstration's stored segments document (its ``tkb:segmentsJson``, the whole segments/1
    document the writer kept, as ``ingest.pipeline`` reads it back too)."""
    return Segments.model_validate_json(segments_json)


def demonstration_segments(store: Store, demo_id: str) -> Segments | None:
    """A stored demonstration as a segments/1 document (what its timeline is drawn from); None if unknown."""
    rows = loader.run(store, "demonstration", demo_id=demo_id).rows
    if not rows:
        return None
    r = rows[0]
    return stored_segments(str(r["segments"]))


def demonstration_timeline(store: Store, demo_id: str, fmt: str = "svg") -> str | bytes | None:
    """A stored demonstration's timeline (the Gantt chart of Figure 4) as SVG text or PNG bytes
    (``fmt`` "svg" or "png"); None if unknown."""
    seg = demonstration_segments(store, demo_id)
    if seg is None:
        return None
    return timeline_svg(seg) if fmt == "svg" else timeline_png(seg)


def bundled_files() -> list[str]:
    """The bundled LACK demonstrations (``ingest/bundled/*.tracks.json``), in name order."""
    import ingest

    return sorted(glob.glob(os.path.join(os.path.dirname(ingest.__file__), "bundled", "*.tracks.json")))


def load_bundled(store: Store, jobs: JobQueue, workers: WorkerPool | None) -> int:
    """Queue the bundled demonstrations when the store holds none, and wait for them (when there are
    workers); returns how many were queued."""
    if any(g.startswith(demo_graph("")) for g in store.graphs()):
        return 0
    queued = []
    for path in bundled_files():
        with open(path, "rb") as f:
            queued.append(jobs.submit(f.read(), filename=os.path.basename(path)))
    if workers is not None:
        workers.notify()
        for job in queued:
            workers.wait(job.job, timeout=600)
    log.info("bundled demonstrations loaded", extra={"fields": {"count": len(queued)}})
    return len(queued)
