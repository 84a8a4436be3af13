"""Path followers: drive along a plan. The planned navigator holds one, chosen by name.

A follower is a :class:`PathFollower`: ``reset(context, rng)`` once per run, ``set_plan(path)``
whenever a new plan ``(K, 2)`` (m, the last point the goal of this leg) arrives, ``step(obs)``
every control period, and ``progress()`` tells how much of the plan is left (the planned
navigator checks that part against its map). Followers are registered like navigators::

    register_follower("mine", MineConfig, lambda cfg, planned_cfg: MineFollower(cfg))

and chosen in a scenario with ``navigator: {name: planned, params: {follower: mine,
follower_params: {...}}}``; ``follower_params`` are validated against ``MineConfig`` when the
scenario loads. Built in: ``p`` (the thesis' proportional way-point controller,
:class:`~ftnav.control.goto.GotoNavigator`, with the gains of the planned config: the default)
``dwa`` (the Dynamic Window Approach over the plan's way points, with
:class:`~ftnav.control.dwa.DWAConfig` as ``follower_params``) and ``mppi``
(:class:`~ftnav.control.mppi.MPPIFollower`, with
:class:`~ftnav.control.mppi.MPPIFollowerConfig`) and ``rpp`` (Nav2's Regulated Pure Pursuit,
:class:`~ftnav.control.rpp.RPPFollower` with :class:`~ftnav.control.rpp.RPPConfig`). A follower
that scores on a cost map has a ``bind_costmap(costmap_fn, inflation_radius_m,
cost_scaling_factor)`` method: the planned navigator calls it before ``reset`` with a function
returning its own Nav2 cost map.

>>> follower_names()[:3]
('p', 'dwa', 'mppi')
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftnav.config import build_config, config_dataclass, did_you_mean
from ftnav.control.base import Command, NavContext, Observation, PathFollower, PathProgress
from ftnav.errors import ScenarioError

__all__ = [
    "PathProgress",
    "PathFollower",
    "FollowerSpec",
    "register_follower",
    "follower_names",
    "follower_spec",
    "make_follower",
    "follower_config",
    "NoFollowerParams",
    "WaypointFollower",
]


class WaypointFollower:
    """A :class:`PathFollower` over a way-point navigator (one with ``set_waypoints``,
    ``waypoints_`` and ``index_``, e.g. :class:`~ftnav.control.dwa.DWANavigator`)."""

    def __init__(self, navigator: Any) -> None:
        self.navigator = navigator

    @property
    def telemetry(self) -> dict[str, Any]:
        return self.navigator.telemetry  # type: ignore[no-any-return]

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        self.navigator.reset(context, rng)

    def set_plan(self, path_xy_m: ArrayLike) -> None:
        self.navigator.set_waypoints(path_xy_m)

    def step(self, obs: Observation) -> Command:
        return self.navigator.step(obs)  # type: ignore[no-any-return]

    def progress(self) -> PathProgress:
        wp = self.navigator.waypoints_
        k = min(int(self.navigator.index_), len(wp) - 1)
        return PathProgress(k, wp[k:])


@config_dataclass
class NoFollowerParams:
    """A follower that takes no ``follower_params`` of its own."""


@dataclass(frozen=True)
class FollowerSpec:
    """A registered follower: ``config`` class of its ``follower_params`` (or a ``"module:attr"``
    string) and ``factory(config, planned_config) -> PathFollower``."""

    name: str
    config: Any
    factory: Callable[[Any, Any], PathFollower]
    description: str = ""


_FOLLOWERS: dict[str, FollowerSpec] = {}


def register_follower(name: str, config: Any, factory: Callable[[Any, Any], PathFollower], *,
                      description: str = "", replace: bool = False) -> FollowerSpec:
    """Register follower ``name``; ``ValueError`` when taken (unless ``replace``)."""
    if name in _FOLLOWERS and not replace:
        raise ValueError(f"follower {name!r} is already registered")
    spec = FollowerSpec(name, config, factory, description)
    _FOLLOWERS[name] = spec
    return spec


def follower_names() -> tuple[str, ...]:
    """Registered follower names, in registration order."""
    return tuple(_FOLLOWERS)


def follower_spec(name: str, source: str = "<args>", where: str = "follower") -> FollowerSpec:
    """The follower registered as ``name``; unknown names raise ScenarioError with a suggestion."""
    try:
        return _FOLLOWERS[name]
    except KeyError:
        raise ScenarioError(source, where, f"unknown follower {name!r}{did_you_mean(name, _FOLLOWERS)}") from None


def follower_config(name: str, params: Any, source: str = "<args>", where: str = "follower_params") -> Any:
    """``params`` validated into the config class of follower ``name``."""
    config = follower_spec(name, source).config
    if isinstance(config, str):  # "module:attr", imported on first use
        module, _, attr = config.partition(":")
        config = getattr(importlib.import_module(module), attr)
    return build_config(config, params, source, where)


def make_follower(planned_config: Any) -> PathFollower:
    """The follower a planned navigator's config asks for (``follower``, ``follower_params``)."""
    name = planned_config.follower
    spec = follower_spec(name)
    return spec.factory(follower_config(name, planned_config.follower_params), planned_config)


def _p_follower(_: Any, cfg: Any) -> PathFollower:
    from ftnav.control.goto import GotoConfig, GotoNavigator

    return GotoNavigator(GotoConfig(k_rho=cfg.k_rho, k_alpha=cfg.k_alpha, v_max_mps=cfg.v_max_mps,
                                    w_max_radps=cfg.w_max_radps,
                                    waypoint_tolerance_m=cfg.waypoint_tolerance_m,
                                    rotate_threshold_rad=cfg.rotate_threshold_rad))


def _dwa_follower(dwa_cfg: Any, _: Any) -> PathFollower:
    from ftnav.control.dwa import DWANavigator

    return WaypointFollower(DWANavigator(dwa_cfg))


register_follower("p", NoFollowerParams, _p_follower,
                  description="the thesis' proportional way-point controller (gains from the planned config)")
register_follower("dwa", "ftnav.control.dwa:DWAConfig", _dwa_follower,
                  description="Dynamic Window Approach over the plan's way points (follower_params: DWAConfig)")


def _mppi_follower(mppi_cfg: Any, _: Any) -> PathFollower:
    from ftnav.control.mppi import MPPIFollower

    return MPPIFollower(mppi_cfg)


register_follower("mppi", "ftnav.control.mppi:MPPIFollowerConfig", _mppi_follower,
                  description="MPPI on the planned navigator's Nav2 cost map, with laser-tracked "
                              "moving obstacles (follower_params: MPPIFollowerConfig)")


def _rpp_follower(rpp_cfg: Any, _: Any) -> PathFollower:
    from ftnav.control.rpp import RPPFollower

    return RPPFollower(rpp_cfg)


register_follower("rpp", "ftnav.control.rpp:RPPConfig", _rpp_follower,
                  description="Nav2's Regulated Pure Pursuit with an exact-footprint collision check on the "
                              "planned navigator's cost map (follower_params: RPPConfig)")
