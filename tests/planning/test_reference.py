"""The reference shortest path used to judge navigators' path lengths."""

from __future__ import annotations

import math

import pytest

from ftnav.errors import InputError
from ftnav.planning.reference import reference_path_length
from ftnav.world.shapes import Circle, Rect
from ftnav.world.world import World


def test_free_world_gives_the_straight_line():
    w = World([], bounds_m=(0.0, 3.0, 0.0, 2.0))
    assert reference_path_length(w, (0.3, 0.4), (2.6, 1.7), 0.175) == pytest.approx(math.hypot(2.3, 1.3), abs=1e-9)


@pytest.mark.parametrize("rho", [0.1, 0.3])
def test_disc_on_the_line_is_within_two_percent_above_the_tangent_path(rho):
    # the shortest path of a disc robot of radius R around a disc obstacle: tangents + arc of
    # the grown disc (radius c = rho + R), start and goal at distance a on both sides
    R, a, c = 0.175, 1.0, rho + 0.175
    w = World([Circle((2.0, 1.5), rho)], bounds_m=(0.0, 4.0, 0.0, 3.0))
    exact = 2.0 * math.sqrt(a * a - c * c) + c * (math.pi - 2.0 * math.acos(c / a))
    L = reference_path_length(w, (1.0, 1.5), (3.0, 1.5), R)
    assert exact - 1e-6 <= L <= 1.02 * exact


def test_unreachable_goal_is_inf_and_bad_input_is_an_error():
    wall = World([Rect((2.0, 1.5), (0.1, 3.2))], bounds_m=(0.0, 4.0, 0.0, 3.0))
    assert reference_path_length(wall, (1.0, 1.5), (3.0, 1.5), 0.175) == math.inf
    with pytest.raises(InputError, match="robot_radius_m"):
        reference_path_length(wall, (1.0, 1.5), (3.0, 1.5), -1.0)
    with pytest.raises(InputError, match="resolution_m"):
        reference_path_length(wall, (1.0, 1.5), (3.0, 1.5), 0.1, resolution_m=0.0)
