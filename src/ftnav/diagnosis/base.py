"""The diagnoser interface: one job, watch commands and measurements, return wheel commands.

The simulation loop calls, once per control period::

    cmd = navigator.step(obs)                                   # Command(v, w)
    u_nom = twist_to_wheels(cmd.v_mps, cmd.w_radps, b)          # (vL, vR)
    u = diagnoser.step(obs.t_s, obs.pose, np.array(u_nom))      # accommodated (vL, vR)
    # u goes to the actuators

``reset`` comes first with the initial measured state. ``step`` never raises on hostile input
(NaN pose, heading jump across +-pi, stalled measurements): it holds its last good state and
says why in ``telemetry["hold_reason"]``. After every ``step`` ``telemetry`` holds the named
signals of that step (floats, bools, strings, small arrays), which the loop logs.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["Diagnoser", "check_diagnoser"]


@runtime_checkable
class Diagnoser(Protocol):
    """Detects, estimates and accommodates actuator faults. See :func:`check_diagnoser`."""

    telemetry: dict[str, Any]

    def reset(self, t0_s: float, measured_state: NDArray[np.float64], wheel_base_m: float,
              control_dt_s: float) -> None:
        """Start a run at ``t0_s`` with ``measured_state`` ``(3,)`` ``[x_m, y_m, psi_rad]``."""
        ...

    def step(self, t_s: float, measured_state: NDArray[np.float64],
             wheel_cmd_mps: NDArray[np.float64]) -> NDArray[np.float64]:
        """Measured state ``(3,)`` and nominal wheel commands ``(2,)`` ``(vL, vR)`` (m/s) of
        this period in; the ``(2,)`` wheel commands to send to the actuators out."""
        ...


def check_diagnoser(diag: Diagnoser, wheel_base_m: float, control_dt_s: float,
                    states: NDArray[np.float64], wheel_cmds: NDArray[np.float64]) -> None:
    """Contract test every diagnoser passes.

    ``states`` ``(N, 3)`` and ``wheel_cmds`` ``(N, 2)`` are fed at ``t = k control_dt_s``.
    Raises ``AssertionError`` when the output is not a finite ``(2,)`` array for finite input,
    when ``telemetry`` is not a dict of str keys to numbers/arrays/strings/bools, when the same
    inputs do not reproduce the same outputs, or when hostile inputs (NaN state, NaN command,
    wrong shapes, a repeated time) raise.

    >>> from ftnav.diagnosis.diagnoser import NullDiagnoser
    >>> check_diagnoser(NullDiagnoser(), 0.3, 0.1, np.zeros((3, 3)), np.ones((3, 2)))
    """
    assert isinstance(diag, Diagnoser), "diagnoser must have reset(), step() and telemetry"
    states = np.asarray(states, dtype=float)
    wheel_cmds = np.asarray(wheel_cmds, dtype=float)
    runs = []
    for _ in range(2):
        diag.reset(0.0, states[0].copy(), wheel_base_m, control_dt_s)
        outs = []
        for k in range(states.shape[0]):
            u = diag.step(k * control_dt_s, states[k].copy(), wheel_cmds[k].copy())
            assert isinstance(u, np.ndarray) and u.shape == (2,), f"step() returned {u!r}"
            assert np.all(np.isfinite(u)), f"non-finite wheel command {u}"
            assert isinstance(diag.telemetry, dict)
            for key, v in diag.telemetry.items():
                assert isinstance(key, str)
                assert isinstance(v, (int, float, str, bool, np.ndarray, np.generic)), (
                    f"telemetry[{key!r}] has type {type(v).__name__}"
                )
            outs.append(u.tolist())
        runs.append(outs)
    assert runs[0] == runs[1], "same inputs gave different wheel commands"
    # hostile inputs must not raise
    n = states.shape[0]
    t = n * control_dt_s
    nan3 = np.full(3, np.nan)
    diag.step(t, nan3, wheel_cmds[-1].copy())
    diag.step(t + control_dt_s, states[-1].copy(), np.full(2, np.nan))
    diag.step(t + control_dt_s, states[-1].copy(), wheel_cmds[-1].copy())
    diag.step(t + 2 * control_dt_s, np.zeros(5), np.zeros(1))
    diag.step(float("nan"), states[-1].copy(), wheel_cmds[-1].copy())
