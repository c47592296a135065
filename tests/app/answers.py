"""What the planner API answers, collected endpoint by endpoint, and compared item by item
(shared by the per-store end-to-end test and the cluster test)."""

from __future__ import annotations

import math
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from live_server import Live

TASK = "ikea_lack"


def upload_all(live: Live, files: list[Path] | list[bytes]) -> None:
    """Upload each file (or body) with ``wait=true``: 201 for each."""
    with live.client() as c:
        for item in files:
            body = item.read_bytes() if isinstance(item, Path) else item
            r = c.post("/demonstrations", params={"wait": "true"}, content=body,
                       headers={**live.auth, "content-type": "application/json"})
            assert r.status_code == 201, r.text


def answers(live: Live) -> dict[str, Any]:
    """Every planner answer a client can ask for, keyed by URL."""
    out: dict[str, Any] = {}
    with live.client() as c:

        def get(url: str, **params: str) -> Any:
            r = c.get(url, params=params)
            assert r.status_code == 200, (url, params, r.status_code, r.text[:500])
            key = url + ("?" + "&".join(f"{k}={v}" for k, v in sorted(params.items())) if params else "")
            out[key] = r.json()
            return out[key]

        tasks = get("/tasks")
        assert [t["task"] for t in tasks] == [TASK]
        model = get(f"/tasks/{TASK}/graph")
        get(f"/tasks/{TASK}/htn")
        get(f"/tasks/{TASK}/prm")
        for d in get("/demonstrations")["items"]:  # when each was written differs from run to run, not that it was
            assert datetime.fromisoformat(d.pop("ingested")).utcoffset() == timedelta(0), d
        nodes = model["nodes"]
        assert nodes
        for n in nodes:
            if n.get("primitive"):
                get("/primitives", motion=n["motion"], object=n["object"], task=TASK)
                get("/primitives", motion=n["motion"], object=n["object"])
                if n.get("role") == "main":
                    get(f"/actions/{n['primitive']}/assistive", task=TASK)
        get(f"/tasks/{TASK}/next")
        get(f"/tasks/{TASK}/next", done=nodes[0]["id"])
    return out


def same(a: Any, b: Any, where: str) -> None:
    """``a == b`` item by item, floats to 1e-5 (Virtuoso returns doubles with 6 significant digits)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (where, sorted(a), sorted(b) if isinstance(b, dict) else b)
        for k in a:
            same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), (where, len(a), b)
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{where}[{k}]")
    elif isinstance(a, float) and not isinstance(b, bool) and isinstance(b, int | float):
        assert math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-9), (where, a, b)
    else:
        assert a == b, (where, a, b)
