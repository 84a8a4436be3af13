"""Named suites of worlds for batch evaluation: ``paper``, ``thesis``, ``random``, ``barn``.

A suite yields :class:`WorldSpec` entries; a spec is small, picklable and rebuilds its
scenario in whichever process runs it (a process pool worker or a Dask worker).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ftnav.errors import InputError

PAPER_SCENARIOS = tuple(f"paper_exp{i}" for i in range(1, 6))
"""The paper's five experiments, as built-in scenario names."""


def gap_params(sc: Any) -> dict[str, Any]:
    """The scenario's own gap-navigator parameters (``{}`` when it runs another navigator), which
    the neural navigator's wrapped geometric layer takes too."""
    return dict(sc.model.navigator.params) if sc.model.navigator.name == "gap" else {}

__all__ = ["WorldSpec", "suite_worlds", "build_scenario", "SUITES", "parse_world_selection", "BARN_PUBLIC_WORLDS"]

BARN_PUBLIC_WORLDS = tuple(range(0, 300, 6))
"""BARN's public test set: worlds 0, 6, ..., 294 (50 worlds)."""


def parse_world_selection(text: str) -> list[int] | None:
    """World positions from ``public`` or ``test50`` (BARN's public test set 0, 6, ..., 294),
    ``all`` (None: every world), ``A:B[:STEP]`` (B exclusive) or a comma list of numbers and
    inclusive ranges ``a-b`` (as ``ftnav barn --worlds``).

    >>> parse_world_selection("0:20:6"), parse_world_selection("3,0-1"), len(parse_world_selection("public"))
    ([0, 6, 12, 18], [3, 0, 1], 50)
    """
    t = text.strip().lower()
    if t in ("public", "test50"):
        return list(BARN_PUBLIC_WORLDS)
    if t == "all":
        return None
    sel: list[int] = []
    try:
        if ":" in t:
            parts = [int(x) for x in t.split(":")]
            if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] <= 0):
                raise ValueError
            sel = list(range(*parts))
        else:
            for part in t.split(","):
                lo, dash, hi = part.strip().partition("-")
                sel.extend(range(int(lo), int(hi) + 1) if dash else [int(lo)])
    except ValueError:
        raise InputError("--worlds", text, "expected public, all, A:B[:STEP] with STEP > 0, or a comma "
                         "list of numbers and ranges a-b") from None
    if not sel or min(sel) < 0:
        raise InputError("--worlds", text, "needs at least one world, all >= 0")
    return sel


SUITES = ("paper", "thesis", "random", "barn")


@dataclass(frozen=True, slots=True)
class WorldSpec:
    """One world of a suite: ``kind`` is ``builtin``, ``random`` or ``barn``."""

    suite: str
    world_id: str
    kind: str
    arg: Any = None

    def build(self, barn_dir: str | None = None, navigator: str | None = None) -> Any:
        return build_scenario(self, barn_dir, navigator)


def suite_worlds(suite: str, n: int | None = None, barn_dir: str | None = None,
                 densities: tuple[float, ...] = (0.05, 0.1, 0.15), dynamic: bool = True,
                 select: str | None = None) -> list[WorldSpec]:
    """The worlds of ``suite``: those at the positions ``select`` names
    (:func:`parse_world_selection`, e.g. ``public`` or ``0:300:6``) when given, then the first
    ``n`` of them when given."""
    if select is not None:
        idx = parse_world_selection(select)
        if idx is None:
            return suite_worlds(suite, n, barn_dir, densities, dynamic)
        base = suite_worlds(suite, max(idx) + 1 if suite == "random" else None, barn_dir, densities, dynamic)
        bad = [i for i in idx if i >= len(base)]
        if bad:
            raise InputError("--worlds", select, f"suite {suite!r} has {len(base)} worlds; no world {bad[0]}")
        out = [base[i] for i in idx]
        return out[:n] if n else out
    from ftnav.scenario import builtin_names

    if suite == "paper":
        out = [WorldSpec("paper", n_, "builtin", n_) for n_ in builtin_names() if n_.startswith("paper_exp")]
    elif suite == "thesis":
        # the two navigation worlds; the fault variants come from --faults, not from the built-ins
        out = [WorldSpec("thesis", n_, "builtin", n_) for n_ in ("thesis_static", "thesis_dynamic")]
    elif suite == "random":
        count = n or 30
        out = []
        for i in range(count):
            d = densities[i % len(densities)]
            dyn = 1 if (dynamic and i % 2 == 1) else 0
            out.append(WorldSpec("random", f"random-{i:03d}", "random", (1000 + i, d, dyn)))
        return out
    elif suite == "barn":
        from ftnav.world.barn import find_barn_dir

        find_barn_dir(barn_dir)  # clear error when the data set is not there
        out = [WorldSpec("barn", f"barn-{i:03d}", "barn", i) for i in range(300)]
    else:
        raise InputError("--suite", "suite", f"unknown suite {suite!r}; choose one of {', '.join(SUITES)}")
    if not out:
        raise InputError("--suite", "suite", f"suite {suite!r} has no worlds")
    return out[:n] if n else out


def build_scenario(spec: WorldSpec, barn_dir: str | None = None, navigator: str | None = None) -> Any:
    """The scenario of ``spec``; a BARN world runs ``navigator`` (when given) with the suite's
    parameters for it (:data:`ftnav.experiments.barn_suite.BARN_NAVIGATOR_PARAMS`)."""
    from ftnav.scenario import load_scenario, scenario_from_dict

    if spec.kind == "builtin":
        return load_scenario(spec.arg)
    if spec.kind == "random":
        from ftnav.experiments.random_worlds import random_world_dict

        seed, density, dyn = spec.arg
        return scenario_from_dict(random_world_dict(seed, density, dyn), f"random:{seed}")
    if spec.kind == "random_noise":  # a random world with the sensor and actuator noise scaled
        from ftnav.experiments.random_worlds import random_world_dict

        seed, density, dyn, factor = spec.arg
        d = random_world_dict(seed, density, dyn)
        d["sensors"] = {"laser": {"noise_std_m": 0.005 * factor}, "heading": {"noise_std_deg": 0.3 * factor},
                        "encoders": {"slip_std": 0.002 * factor}}
        d["actuator"] = {"noise_std_mps": 0.002 * factor}
        return scenario_from_dict(d, f"random:{seed}:noise-x{factor}")
    if spec.kind == "barn":
        from ftnav.experiments.barn_suite import barn_scenario

        return barn_scenario(int(spec.arg), barn_dir or os.environ.get("FTNAV_BARN_DIR"), navigator)
    raise InputError("suite", "kind", f"unknown world kind {spec.kind!r}")
