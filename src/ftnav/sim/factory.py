"""One factory per stage: navigators by their registered name (:mod:`ftnav.control.registry`)
and the diagnoser."""

from __future__ import annotations

from typing import Any

from ftnav.control.registry import make_navigator, navigator_names

__all__ = ["navigator_names", "make_navigator", "make_diagnoser"]  # and NAVIGATORS (module __getattr__)


def __getattr__(name: str) -> Any:
    if name == "NAVIGATORS":  # the registered names at the time of asking
        return navigator_names()
    raise AttributeError(name)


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
