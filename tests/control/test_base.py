"""The shared navigator helpers of ``ftnav.control.base``: the progress watch that ``planned``
and ``dwa`` use to end a run that no longer gets closer to its goal."""

import math

import numpy as np

from ftnav.control.base import NavContext, Observation, ProgressWatch
from ftnav.control.dwa import DWAConfig, DWANavigator
from ftnav.robot.diffdrive import preset
from ftnav.sensors.types import LaserConfig, LaserScan


def test_progress_watch_clock_restarts_on_each_new_best_only():
    w = ProgressWatch(timeout_s=2.0, distance_m=0.3)
    assert not w.stalled(0.0, 5.0) and (w.best_m, w.best_t_s) == (5.0, 0.0)
    # 0.29 m closer is not progress (below distance_m): the clock keeps running
    assert not w.stalled(1.0, 4.71) and w.best_t_s == 0.0
    assert w.stalled(2.0, 4.71)
    # moving away never restarts it either
    assert w.stalled(2.5, 6.0) and w.best_m == 5.0
    # 0.3 m below the best is progress: a new best and a new clock
    assert not w.stalled(3.0, 4.7) and (w.best_m, w.best_t_s) == (4.7, 3.0)
    assert not w.stalled(4.9, 4.7) and w.stalled(5.0, 4.7)


def test_progress_watch_reset_starts_a_new_goal():
    w = ProgressWatch(timeout_s=1.0, distance_m=0.1)
    w.stalled(0.0, 1.0)
    assert w.stalled(5.0, 1.0)
    w.reset()
    assert math.isinf(w.best_m)
    assert not w.stalled(5.0, 9.0) and (w.best_m, w.best_t_s) == (9.0, 5.0)
    assert not w.stalled(5.9, 9.0) and w.stalled(6.0, 9.0)


def _dwa_ctx():
    laser = LaserConfig()
    return NavContext(preset("paper"), laser, None, 0.1, np.array([[3.0, 0.0]]), 0.1, np.zeros(3), 0.2), laser


def _scan(laser, t):
    n = laser.n_beams
    ang = np.linspace(-0.5 * laser.fov_rad, 0.5 * laser.fov_rad, n)
    # open space: every beam without a return
    return LaserScan(np.full(n, laser.range_max_m), ang, np.ones(n, bool), laser.range_min_m, laser.range_max_m)


def test_dwa_no_progress_ends_as_stuck_after_its_timeout():
    ctx, laser = _dwa_ctx()
    nav = DWANavigator(DWAConfig(no_progress_timeout_s=1.0))
    nav.reset(ctx, np.random.default_rng(0))
    modes = []
    for k in range(15):  # the pose estimate never moves: 1.4 s without progress
        t = 0.1 * k
        obs = Observation(t, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, laser=_scan(laser, t))
        modes.append(nav.step(obs).mode)
    assert not any(m.startswith("abort") for m in modes[:10])
    assert all(m.startswith("abort:stuck") for m in modes[10:])
    assert "did not fall by 0.3 m in 1 s (best 3.00 m)" in modes[-1]
