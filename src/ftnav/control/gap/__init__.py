"""The paper's geometric gap-based reactive navigator (section 2.1), navigator ``gap``.

One control step, each a pure function below (equation numbers are the paper's):

1. :func:`reference_angle` -- ``gamma_ref``, the heading error to the goal (eq. 3).
2. :func:`ftnav.sensors.sectors.sectorize` then :func:`obstacle_points` -- the sector readings
   ``(d_j, beta_j)`` (eq. 5) with ``d_j <= R_safe`` (eq. 6), as points in the reference frame.
3. :func:`cspace_circles` -- the C-obstacle of each point: a circle of radius ``R`` (+ margin)
   centred on it, in polar form ``(rho_j, phi_j)`` about the reference point (eq. 7).
4. :func:`sector_clearance` -- ``L_i``, the distance along each sector direction ``beta_i`` to
   the nearest C-obstacle boundary (eq. 8, near root).
5. :func:`occupied_sectors` and :func:`find_gaps` -- ``L_i <= R_safe`` is occupied; runs of free
   sectors are gaps, classed wide / medium / narrow by their physical opening.
6. :func:`candidates_and_costs` and :func:`select_direction` -- gap edges (and the goal direction
   when it lies in a gap) scored by eq. 9 with absolute values; wide gaps first.
7. :func:`turning_radius` -- eq. 11 through ``(L_min - d_safe2, gamma_desired)``, saturated.
8. :class:`GapNavigator` -- drives the arc ``w = v / r_c``; rotates in place (escape) when no
   sector is free or the goal is behind; flags "no progress".

Frames and signs: the local frame has ``x`` forward and ``y`` to the left, angles are positive
counter-clockwise (to the left), a positive turning radius turns left (centre on ``+y``), as in
:func:`ftnav.robot.diffdrive.turning_radius`. The reference point is the robot's footprint
centre, which is also the midpoint of the wheel axle. Every interpretation of the paper's text
is listed with its reason in ``docs/gap_navigator.md``.

:func:`safe_curvature_interval` gives, from the same sector data, the set of arc curvatures
whose swept path stays clear of the C-obstacles over a look-ahead distance (for a safety
shield around another navigator).

Changes to the paper's method (all off with ``brake_to_stop=False``, as in the paper scenarios
``paper_exp1..5`` and the DRNN's ``DATA_GAP_PARAMS``; on by default, hence in BARN and the scale
suite; see ``docs/gap_navigator.md``, "Footprint shield"):

* the C-obstacle radius ``R`` is the footprint's circumscribed radius (``RobotParams.radius_m``);
* ``brake_mode="shield"``: every command is checked by :class:`ftnav.control.shield.Shield`
  (one held control period plus full braking under the wheel acceleration limit, the whole
  footprint against every laser return and the remembered blind-sector returns); in the arc
  modes the speed is the largest safe fraction on the chosen arc, a turn in place when none is,
  a straight back-out when even that is blocked; ``brake_mode="straight"`` is the earlier cap
  (:func:`braking_speed_cap` of the straight-ahead corridor);
* ``speed_from_range``: the drive speed lets the robot stop within ``R_safe``.

Package layout, one stage a module, in the order of a step: :mod:`~ftnav.control.gap.config`
(:class:`GapConfig`), :mod:`~ftnav.control.gap.cspace` (steps 1-4),
:mod:`~ftnav.control.gap.gaps` (step 5), :mod:`~ftnav.control.gap.selection` (steps 6-7),
:mod:`~ftnav.control.gap.frame` (the per-run :class:`GapGeometry`, the fused steps 2-5
:class:`GapFront`, the per-step :class:`GapFrame`), :mod:`~ftnav.control.gap.safety` (safe arcs,
braking caps) and :mod:`~ftnav.control.gap.navigator` (:class:`GapNavigator`). Every name is
importable from ``ftnav.control.gap``.
"""

from __future__ import annotations

# the kernels and the test oracles (``*_reference``) stay importable from here, outside __all__
from ftnav.control.gap.config import _INVALID_RULES as _INVALID_RULES
from ftnav.control.gap.config import _TRAP_STRATEGIES as _TRAP_STRATEGIES
from ftnav.control.gap.config import GapConfig
from ftnav.control.gap.cspace import _clearance_kernel as _clearance_kernel
from ftnav.control.gap.cspace import _points_kernel as _points_kernel
from ftnav.control.gap.cspace import (
    cspace_circles,
    obstacle_points,
    reference_angle,
    sector_clearance,
)
from ftnav.control.gap.cspace import sector_clearance_reference as sector_clearance_reference
from ftnav.control.gap.frame import GapFrame, GapFront, GapGeometry, front_stage
from ftnav.control.gap.frame import _front_kernel as _front_kernel
from ftnav.control.gap.gaps import (
    MEDIUM,
    NARROW,
    WIDE,
    Gaps,
    find_gaps,
    occupied_sectors,
)
from ftnav.control.gap.gaps import _blocker_points as _blocker_points
from ftnav.control.gap.gaps import _gaps_kernel as _gaps_kernel
from ftnav.control.gap.gaps import find_gaps_reference as find_gaps_reference
from ftnav.control.gap.navigator import GapNavigator
from ftnav.control.gap.safety import (
    CurvatureInterval,
    arc_clearance,
    braking_speed_cap,
    free_distance_ahead,
    safe_curvature_interval,
)
from ftnav.control.gap.selection import (
    Candidates,
    candidates_and_costs,
    select_direction,
    turning_radius,
)
from ftnav.control.gap.selection import _candidates_kernel as _candidates_kernel
from ftnav.control.gap.selection import _l_min_kernel as _l_min_kernel
from ftnav.control.gap.selection import candidates_and_costs_reference as candidates_and_costs_reference

__all__ = [
    "GapConfig",
    "Gaps",
    "Candidates",
    "CurvatureInterval",
    "WIDE",
    "MEDIUM",
    "NARROW",
    "reference_angle",
    "obstacle_points",
    "cspace_circles",
    "sector_clearance",
    "occupied_sectors",
    "find_gaps",
    "candidates_and_costs",
    "select_direction",
    "turning_radius",
    "free_distance_ahead",
    "braking_speed_cap",
    "arc_clearance",
    "safe_curvature_interval",
    "GapNavigator",
    "GapFrame",
    "GapFront",
    "GapGeometry",
    "front_stage",
]
