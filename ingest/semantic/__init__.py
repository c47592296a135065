"""Paper section III.C: the semantic model of a task.

The flow inside: ``occurrences`` (segments -> per-agent action occurrences), ``names`` (primitive
names, ``motion_object``), ``pairs`` (cooperative pairs, Allen relation, prior / meantime),
``trajectories`` (wrist paths in object frames, resampled) and ``skill_library`` (the primitives
and pair statistics over every demonstration of a task).
"""
