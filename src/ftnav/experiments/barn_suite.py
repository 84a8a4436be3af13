"""The BARN suite: the 300 BARN worlds as ftnav scenarios, and the challenge score.

Each world becomes a scenario with the cylinders as circles, the ``jackal`` robot preset (its
collision geometry as a 0.458 x 0.416 m polygon; the simulator's collision test is exact for it,
navigators that plan with a disc use its circumscribed radius, 0.309 m),
a 270-degree 720-beam laser with 30 m range (reduced to 20 sectors of 13.5 degrees for the
gap and neural navigators, whose network takes 20 sector inputs), the challenge's start and goal, 1 m goal
tolerance and 100 s limit. Our clock starts at t = 0 (the challenge starts it once the robot
has moved 0.1 m; the difference is the time to move 0.1 m).
"""

from __future__ import annotations

import math
from typing import Any

from ftnav.world.barn_scenario import barn_scenario_dict

__all__ = ["barn_scenario_dict", "barn_scenario", "barn_record_score", "barn_summary"]


def barn_scenario(index: int, data_dir: Any = None) -> Any:
    from ftnav.scenario import scenario_from_dict

    return scenario_from_dict(barn_scenario_dict(index, data_dir), f"barn:{index}")


def barn_record_score(index: int, metrics: dict[str, Any], data_dir: Any = None) -> dict[str, Any]:
    """The challenge score of one run (``barn_score``), with its optimal time."""
    from ftnav.world.barn import barn_score, barn_world

    bw = barn_world(int(index), data_dir)
    ok = bool(metrics["success"])
    score = barn_score(ok, float(metrics["time_s"]), bw.optimal_time_s, collided=bool(metrics["collided"]))
    return {"barn_score": score, "barn_optimal_time_s": bw.optimal_time_s}


def barn_summary(records: list[dict[str, Any]], rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Add the mean BARN score to each summary row: averaged over a world's runs first, then
    over worlds (as the challenge reports it)."""
    out = []
    for row in rows:
        per_world: dict[str, list[float]] = {}
        for r in records:
            if r["navigator"] == row["navigator"] and r.get("fault", "none") == row["fault"]:
                per_world.setdefault(r["world"], []).append(float(r.get("barn_score") or 0.0))
        means = [sum(v) / len(v) for v in per_world.values()]
        out.append(dict(row, barn_score=sum(means) / len(means) if means else math.nan))
    return out
