"""The built-in allocators, one module each.

What they share (the problem, builder, formulation, backends, dead-zone search, fallback, the
solution check and the hot path) stays in :mod:`varact.allocation`; the registry makes them
available by name (:func:`varact.allocation.get`). The old module paths
(``varact.allocation.qp`` ...) still import the same classes.
"""
