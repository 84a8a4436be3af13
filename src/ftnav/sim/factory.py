"""One factory per stage: navigator and diagnoser by the names the scenario schema allows."""

from __future__ import annotations

import dataclasses
from typing import Any

from ftnav.errors import InputError, ScenarioError

__all__ = ["NAVIGATORS", "make_navigator", "make_diagnoser"]

NAVIGATORS = ("goto", "gap", "neural", "dwa", "planned", "mppi")


def _config(cls: type, params: dict[str, Any], source: str, where: str) -> Any:
    names = {f.name for f in dataclasses.fields(cls)}
    bad = sorted(set(params) - names)
    if bad:
        raise ScenarioError(source, f"{where}.{bad[0]}", f"unknown parameter; allowed: {', '.join(sorted(names))}")
    try:
        return cls(**params)
    except InputError as e:
        raise ScenarioError(source, f"{where}.{e.field}" if e.field else where, e.reason) from None
    except (TypeError, ValueError) as e:
        raise ScenarioError(source, where, str(e)) from None


def make_navigator(name: str, params: dict[str, Any] | None = None, source: str = "<args>") -> Any:
    """A navigator by name with its parameters (validated against its config dataclass)."""
    params = dict(params or {})
    where = "navigator.params"
    if name == "goto":
        from ftnav.control.goto import GotoConfig, GotoNavigator

        return GotoNavigator(_config(GotoConfig, params, source, where))
    if name == "gap":
        from ftnav.control.gap import GapConfig, GapNavigator

        return GapNavigator(_config(GapConfig, params, source, where))
    if name == "dwa":
        from ftnav.control.dwa import DWAConfig, DWANavigator

        return DWANavigator(_config(DWAConfig, params, source, where))
    if name == "neural":
        from ftnav.control.neural import NeuralConfig, NeuralNavigator

        return NeuralNavigator(_config(NeuralConfig, params, source, where))
    if name == "planned":
        from ftnav.control.planned import PlannedConfig, PlannedNavigator

        return PlannedNavigator(_config(PlannedConfig, params, source, where))
    if name == "mppi":
        from ftnav.control.mppi import MPPIConfig, MPPINavigator

        return MPPINavigator(_config(MPPIConfig, params, source, where))
    raise ScenarioError(source, "navigator.name", f"unknown navigator {name!r}; choose one of {', '.join(NAVIGATORS)}")


def make_diagnoser(enabled: bool, accommodate: bool, params: dict[str, Any] | None,
                   source: str = "<args>", scenario: Any = None) -> Any:
    """The diagnosis layer, or None (commands pass straight to the wheels) when disabled.

    ``params`` is the scenario's ``diagnosis.params`` (flat or nested, see
    :func:`ftnav.diagnosis.config.diagnoser_config`). With ``scenario`` given, the noise model
    behind the threshold (``eta_bar``) and the motor model (acceleration limit, lag) are derived
    from its actuator, encoder, heading and robot settings.
    """
    if not enabled:
        return None
    from ftnav.diagnosis.config import diagnoser_config
    from ftnav.diagnosis.diagnoser import FaultDiagnoser

    return FaultDiagnoser(diagnoser_config(params, accommodate, scenario, source))
