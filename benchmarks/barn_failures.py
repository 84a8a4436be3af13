"""Pictures of the BARN worlds where ``planned`` did not succeed: rerun each (seed 0, the suite's
BARN parameters, deterministic) and draw the robot's Nav2 cost map (grey), the true cylinders
(red), the true path (blue), the last plan (green) and the final footprint (orange).

    FTNAV_BARN_DIR=/work/shared/data/barn PYTHONPATH=src python benchmarks/barn_failures.py \
        [--from benchmarks/results/barn300.json] [--worlds 0,48] [--max 12] \
        [--out benchmarks/results/barn300_failures.png]

Without ``--worlds`` the worlds are the ``not_succeeded`` list of ``planned`` in the JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA = os.environ.get("FTNAV_BARN_DIR") or str(ROOT / ".." / "shared" / "data" / "barn")


def _one(ax, world: int) -> str:
    from matplotlib.patches import Circle, Polygon

    from ftnav.experiments.barn_suite import barn_scenario
    from ftnav.sim.factory import make_navigator
    from ftnav.sim.loop import run
    from ftnav.world.barn import barn_world

    sc = barn_scenario(world, DATA, "planned")
    nav = make_navigator("planned", sc.model.navigator.params)
    res = run(sc, nav, seed=0)
    g = nav.nav2_costmap()
    data = np.asarray(g.data, dtype=float)
    img = np.where(data == 255, 40.0, data)  # unknown drawn light
    h, w = data.shape
    x0, y0 = g.origin_xy_m
    ax.imshow(img, origin="lower", cmap="Greys", vmin=0, vmax=300,
              extent=(x0, x0 + w * g.resolution_m, y0, y0 + h * g.resolution_m))
    for cx, cy, r in barn_world(world, DATA).cylinders:
        ax.add_patch(Circle((cx, cy), r, fill=False, color="red", lw=0.8))
    xy = res.log["pose_true"][:, :2]
    ax.plot(xy[:, 0], xy[:, 1], "b-", lw=1.2, label="true path")
    plans = nav.plan_history()
    if plans:
        p = plans[-1][1]
        ax.plot(p[:, 0], p[:, 1], "g--", lw=1.0, label="last plan")
    x, y, th = (float(v) for v in res.log["pose_true"][-1])
    fp = np.asarray(sc.robot.footprint.points_m, dtype=float)
    c, s = math.cos(th), math.sin(th)
    ax.add_patch(Polygon(np.column_stack([x + c * fp[:, 0] - s * fp[:, 1], y + s * fp[:, 0] + c * fp[:, 1]]),
                         closed=True, color="orange", alpha=0.7, label="final footprint"))
    ax.set_xlim(x - 1.6, x + 1.6)
    ax.set_ylim(y - 1.6, y + 1.6)
    ax.set_aspect("equal")
    t_end = float(res.log["t_s"][-1])
    ax.set_title(f"BARN {world}: {res.outcome} at {t_end:.1f} s", fontsize=8)
    ax.legend(loc="lower left", fontsize=6)
    return f"{world}: {res.outcome} at {t_end:.1f} s, {res.reason}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="src", default=str(ROOT / "benchmarks" / "results" / "barn300.json"))
    ap.add_argument("--worlds", default="")
    ap.add_argument("--max", type=int, default=12)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "barn300_failures.png"))
    a = ap.parse_args()
    if a.worlds:
        worlds = [int(v) for v in a.worlds.split(",")]
    else:
        d = json.loads(Path(a.src).read_text())
        worlds = [int(w) for w, _ in d["per_navigator"]["planned"]["not_succeeded"]]
    worlds = worlds[: a.max]
    if not worlds:
        print("no failures to draw")
        return 0
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(worlds)
    cols = min(4, n)
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows), squeeze=False)
    for ax, wi in zip(axes.ravel(), worlds, strict=False):
        print(_one(ax, wi), flush=True)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle("planned (se2 + rpp): robot cost map (grey), true cylinders (red)", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
