"""Typed failures. Every error that reaches a user names where it came from and why.

``ScenarioError`` and ``MapFormatError`` carry ``file``, ``field`` and ``reason`` and print as
one line ``file: field: reason``. ``PlanningError`` subclasses tell the loop what went wrong so
it can act (replan, stop) and record the reason in the outcome.
"""

from __future__ import annotations

__all__ = [
    "FtnavError",
    "InputError",
    "ScenarioError",
    "MapFormatError",
    "PlanningError",
    "StartOccupied",
    "GoalOccupied",
    "OutOfMap",
    "NoPath",
    "GoalUnreachable",
    "SimulationError",
]


class FtnavError(Exception):
    """Base class of every error ftnav raises on purpose."""


class InputError(FtnavError):
    """A file or value given by the user is invalid.

    >>> str(InputError("world.yaml", "resolution", "must be > 0, got -1"))
    'world.yaml: resolution: must be > 0, got -1'
    """

    def __init__(self, file: str, field: str, reason: str) -> None:
        self.file = str(file)
        self.field = str(field)
        self.reason = " ".join(str(reason).split())  # one line, whatever the source said
        super().__init__(f"{self.file}: {self.field}: {self.reason}" if field else f"{self.file}: {self.reason}")


class ScenarioError(InputError):
    """A scenario file (YAML) or built-in scenario name is invalid."""


class MapFormatError(InputError):
    """A map file (ROS map_server, MovingAI, BARN, ...) is malformed."""


class PlanningError(FtnavError):
    """A planning query cannot be answered; subclasses say why."""

    reason = "planning_failed"


class StartOccupied(PlanningError):
    reason = "start_occupied"


class GoalOccupied(PlanningError):
    reason = "goal_occupied"


class OutOfMap(PlanningError):
    reason = "out_of_map"


class NoPath(PlanningError):
    reason = "no_path"


class GoalUnreachable(PlanningError):
    """Raised by a navigator's ``step`` when it gives up on the goal; the loop ends the run
    with outcome ``unreachable`` and the error's message as the reason."""

    reason = "unreachable"


class SimulationError(FtnavError):
    """The simulator's state stopped being physical (a non-finite pose, speed, wheel reading
    or scan): raised by the per-step invariant check, naming the ``cause``, the control step
    ``step`` and the time ``t_s``. The loop ends the run with outcome ``invariant_violation``.

    >>> str(SimulationError("pose is not finite: [nan, 0.0, 0.0]", 12, 1.2))
    'step 12 (t=1.20 s): pose is not finite: [nan, 0.0, 0.0]'
    """

    def __init__(self, cause: str, step: int, t_s: float) -> None:
        self.cause, self.step, self.t_s = cause, int(step), float(t_s)
        super().__init__(f"step {self.step} (t={self.t_s:.2f} s): {cause}")
