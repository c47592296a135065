"""Paper section III.A: 3D tracks of hands and objects -> per-hand segments (idle, grasp, move,
handover, screw, hold).

The flow inside: ``importers/`` (other recording formats -> tracks/1), ``geometry`` (distances to
segments and rectangles), ``state_variables`` (Table I, per frame), ``rules`` with its tables in
``tables/*.json`` (Table II), ``segmentation`` (offline and online parser), ``metrics`` (scores
against ground truth) and ``simulate`` (synthetic LACK demonstrations for tests and benches).
"""
