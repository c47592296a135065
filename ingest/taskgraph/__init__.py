"""Paper section III.B: the task structure learned from several demonstrations.

The flow inside: ``sequences`` (demonstrations -> node sequences), ``precedence`` (positions, the
primitive relationship matrix, the precedence order and its Hasse diagram), ``paper_algorithm``
(the paper's Algorithm 1, kept as a baseline), ``htn`` (the hierarchical task model: modular
decomposition into sequential / parallel nodes), ``suggestion`` (unconfirmed precedences and the
next demonstration to ask for) and ``model`` (``learn``: all of it as one :class:`TaskModel`).
"""
