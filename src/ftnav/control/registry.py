"""The navigator registry: one place that knows every navigator, its config and its factory.

The scenario schema (``navigator.name`` and ``navigator.params``), :func:`make_navigator`, the
CLI's ``--navigator`` choices, ``ftnav scenarios`` and the docs all read this registry, so a new
navigator is one file with a config class, a navigator class and one call::

    register_navigator("mine", MineConfig, MineNavigator, description="one line for the docs")

``MineConfig`` is a :func:`ftnav.config.config_dataclass` (or any pydantic model / dataclass);
``load_scenario`` validates ``navigator.params`` against it, so a bad parameter fails when the
file is loaded, as ``FILE: navigator.params.FIELD: REASON``. ``factory(config)`` returns an object
that satisfies :class:`ftnav.control.base.Navigator`.

The built-in navigators are registered here by import path, so that listing them imports none.

>>> navigator_names()[:5]
('goto', 'gap', 'neural', 'dwa', 'planned')
>>> navigator_spec("gpa")
Traceback (most recent call last):
...
ftnav.errors.ScenarioError: <args>: navigator.name: unknown navigator 'gpa'; did you mean 'gap'?
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ftnav.config import build_config, did_you_mean
from ftnav.errors import ScenarioError

__all__ = [
    "NavigatorSpec",
    "register_navigator",
    "unregister_navigator",
    "navigator_names",
    "navigator_spec",
    "navigator_config",
    "navigator_descriptions",
    "make_navigator",
]


def _resolve(ref: Any) -> Any:
    """``"package.module:Name"`` -> the object; anything else is returned as is."""
    if isinstance(ref, str):
        module, _, attr = ref.partition(":")
        return getattr(importlib.import_module(module), attr)
    return ref


@dataclass(frozen=True)
class NavigatorSpec:
    """A registered navigator: ``name``, its ``config`` class and ``factory(config)``.

    ``config`` and ``factory`` may be given as ``"module:attr"`` strings (resolved on first use).
    """

    name: str
    config: Any
    factory: Any
    description: str = ""

    @property
    def config_class(self) -> Any:
        return _resolve(self.config)

    def build_config(self, params: Any = None, source: str = "<args>", where: str = "navigator.params") -> Any:
        """``params`` (a mapping or a config instance) validated into the config class."""
        return build_config(self.config_class, params, source, where)

    def create(self, config: Any) -> Any:
        """A new navigator for a validated ``config``."""
        nav = _resolve(self.factory)(config)
        return nav


_REGISTRY: dict[str, NavigatorSpec] = {}


def register_navigator(
    name: str,
    config: Any,
    factory: Callable[[Any], Any] | str,
    *,
    description: str = "",
    replace: bool = False,
) -> NavigatorSpec:
    """Register navigator ``name`` with its ``config`` class and ``factory(config) -> Navigator``.

    Raises ``ValueError`` when the name is taken (unless ``replace``) or not an identifier.
    """
    if not (isinstance(name, str) and name.replace("_", "a").isalnum() and name[:1].isalpha()):
        raise ValueError(f"navigator name must be an identifier, got {name!r}")
    if name in _REGISTRY and not replace:
        raise ValueError(f"navigator {name!r} is already registered")
    spec = NavigatorSpec(name, config, factory, description)
    _REGISTRY[name] = spec
    return spec


def unregister_navigator(name: str) -> None:
    """Remove a registered navigator (for tests); unknown names are ignored."""
    _REGISTRY.pop(name, None)


def navigator_names() -> tuple[str, ...]:
    """Registered navigator names, built-ins first, in registration order."""
    return tuple(_REGISTRY)


def navigator_descriptions() -> dict[str, str]:
    """``{name: one-line description}`` of every registered navigator."""
    return {n: s.description for n, s in _REGISTRY.items()}


def navigator_spec(name: str, source: str = "<args>") -> NavigatorSpec:
    """The spec registered as ``name``; an unknown name raises ScenarioError with a suggestion."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ScenarioError(source, "navigator.name",
                            f"unknown navigator {name!r}{did_you_mean(str(name), _REGISTRY)}") from None


def navigator_config(name: str, params: Any = None, source: str = "<args>",
                     where: str = "navigator.params") -> Any:
    """``params`` of navigator ``name`` validated into its config (ScenarioError if bad)."""
    return navigator_spec(name, source).build_config(params, source, where)


def make_navigator(name: str, params: Any = None, source: str = "<args>") -> Any:
    """A navigator by registered name, with ``params`` (a mapping or a config instance).

    >>> make_navigator("goto", {"k_rho": 0.4}).config.k_rho
    0.4
    """
    spec = navigator_spec(name, source)
    return spec.create(spec.build_config(params, source))


register_navigator("goto", "ftnav.control.goto:GotoConfig", "ftnav.control.goto:GotoNavigator",
                   description="proportional go-to-goal / waypoint follower (thesis 4.4)")
register_navigator("gap", "ftnav.control.gap:GapConfig", "ftnav.control.gap:GapNavigator",
                   description="the paper's geometric gap navigator over laser sectors")
register_navigator("neural", "ftnav.control.neural:NeuralConfig", "ftnav.control.neural:NeuralNavigator",
                   description="the paper's DRNN navigator (offline + online learning) with a safety shield")
register_navigator("dwa", "ftnav.control.dwa:DWAConfig", "ftnav.control.dwa:DWANavigator",
                   description="Dynamic Window Approach baseline")
register_navigator("planned", "ftnav.control.planned:PlannedConfig", "ftnav.control.planned:PlannedNavigator",
                   description="the thesis' map -> localize -> A* -> follow -> replan navigator")
register_navigator("mppi", "ftnav.control.mppi:MPPIConfig", "ftnav.control.mppi:MPPINavigator",
                   description="MPPI (information-theoretic MPC, Nav2's critics) on a rolling laser cost map")
