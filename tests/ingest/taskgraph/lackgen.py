"""A small segments/1 generator for task-graph tests: LACK-like demonstrations in a given leg order.

Per leg (10 s): the assistant grasps the leg, moves it and hands it over (a joint handover with the
main operator's right hand), the main operator moves it to the table top and screws it in while the
assistant holds the table top with both hands. After all legs, optionally, the main operator flips
the table (``move table_top`` with both hands), once or several times.
"""

from __future__ import annotations

from typing import Any

LEG_CHAIN = ["grasp_{leg}", "move_{leg}_by_assistant", "handover_{leg}", "move_{leg}",
             "hold_table_top@screw_{leg}", "screw_{leg}"]


def _seg(agent: str, hand: str, motion: str, obj: str | None, a: float, b: float, **kw: Any) -> dict[str, Any]:
    return {"agent": agent, "hand": f"{agent}.{hand}", "motion": motion, "object": obj,
            "start": round(a, 4), "end": round(b, 4), **kw}


def lack_demo(order: list[int], demo_id: str = "d0", flips: int = 0, swap_move_screw: int | None = None) -> dict[str, Any]:
    """segments/1 of legs assembled in ``order`` (leg numbers); ``swap_move_screw=k`` corrupts leg k:
    its screw is labelled before its move (a segmentation error)."""
    segs = [_seg(a, h, "idle", None, 0.0, 0.5) for a in ("h1", "h2") for h in ("left", "right")]
    t = 0.5
    for leg in order:
        obj = f"table_leg{leg}"
        segs += [
            _seg("h2", "right", "grasp", obj, t, t + 0.5),
            _seg("h2", "right", "move", obj, t + 0.5, t + 1.8),
            _seg("h2", "right", "handover", obj, t + 1.8, t + 2.4),
            _seg("h1", "right", "handover", obj, t + 1.8, t + 2.4),
        ]
        move, screw = (t + 2.4, t + 4.4), (t + 4.4, t + 8.4)
        if swap_move_screw == leg:
            move, screw = (t + 6.4, t + 8.4), (t + 2.4, t + 6.4)
        segs += [
            _seg("h1", "right", "move", obj, *move),
            _seg("h1", "right", "screw", obj, *screw, target="table_top"),
            _seg("h2", "left", "hold", "table_top", t + 3.6, t + 8.9),
            _seg("h2", "right", "hold", "table_top", t + 3.6, t + 8.9),
        ]
        t += 10.0
    for _ in range(flips):
        segs += [_seg("h1", h, "move", "table_top", t, t + 2.0) for h in ("left", "right")]
        t += 3.0
    return {"format": "segments/1", "demo_id": demo_id, "task": "ikea_lack",
            "agents": {"h1": {"role": "main"}, "h2": {"role": "assistant"}}, "segments": segs}


def leg_chain(leg: int) -> list[str]:
    return [s.format(leg=f"table_leg{leg}") for s in LEG_CHAIN]


def leg_tree(leg: int) -> list[object]:
    """A leg's chain as the hierarchical model shows it: the hold and its screw as one meantime node."""
    c = leg_chain(leg)
    return [*c[:-2], ("meantime", c[-2:])]
