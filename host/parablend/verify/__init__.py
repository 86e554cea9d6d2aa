"""Judging a per-tick trajectory, whoever made it (the C planner, the numpy
reference, a recording over CAN); one job per module:

* :mod:`.checks`  the invariants of a per-tick CSV (``parablend check``)
* :mod:`.verify`  a recording against the reference and the invariants (``parablend verify``)
* :mod:`.bound`   the lower bound of the total time (``parablend bound``)
* :mod:`.coupled` a tighter one that sees the joints' shared waypoint instants
* :mod:`.dips`    velocity dips at via points (for the bench)

It reads files through :mod:`parablend.io` and plans through
:mod:`parablend.reference`; nothing here imports a CLI module.
"""
