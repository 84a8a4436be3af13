import numpy as np

from ftnav.scenario import load_scenario
from ftnav.viz.trajectory import view_extent
from ftnav.world.grid import Grid
from ftnav.world.world import World


class _Sc:
    def __init__(self, world, start, goal):
        self.world = world
        self.start_pose = np.array([*start, 0.0])
        self.waypoints_xy_m = np.array([goal], dtype=float)


def test_view_of_a_raster_world_is_the_arena_the_robot_starts_in():
    occ = np.ones((200, 200), bool)  # 10 m x 10 m map at 0.05 m, unknown/occupied around
    occ[80:120, 60:100] = False  # a 2 m x 2 m arena
    g = Grid(occ, 0.05, (0.0, 0.0))
    sc = _Sc(World([], [], g, g.extent_m), (4.0, 5.0), (4.5, 5.5))
    x0, x1, y0, y1 = view_extent(sc, margin_m=0.5)
    assert np.allclose([x0, x1, y0, y1], [3.0 - 0.5, 5.0 + 0.5, 4.0 - 0.5, 6.0 + 0.5])


def test_view_keeps_the_bounds_and_grows_only_where_the_path_leaves_them():
    sc = load_scenario("default")
    assert view_extent(sc) == tuple(sc.world.bounds_m)
    x0, x1, y0, y1 = sc.world.bounds_m
    out = view_extent(sc, np.array([[x1 + 1.0, 0.0]]), margin_m=0.5)
    assert out == (x0, x1 + 1.5, y0, y1)
