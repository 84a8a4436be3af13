"""Real robot logs through the pipeline: mapping, localization, SLAM, metrics, fault injection.

Reading is :mod:`ftnav.io.robotlog`; this package works on a :class:`ftnav.io.robotlog.RobotLog`
(:mod:`.mapping`, :mod:`.localize`, :mod:`.scanmatch`, :mod:`.slam`, :mod:`.trajectory`,
:mod:`.faults`) and draws at the edge (:mod:`.figures`, :mod:`.cli`).
"""
