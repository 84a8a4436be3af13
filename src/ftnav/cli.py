"""The ``ftnav`` command line.

Every user error (bad file, bad field, impossible query) prints one line
``ftnav: error: <file>: <field>: <reason>`` on stderr and exits with status 2; a traceback is
shown only with ``--debug``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ftnav import __version__
from ftnav.errors import FtnavError

__all__ = ["main", "build_parser"]


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def print_table(rows: list[dict[str, Any]], keys: list[str], file: Any = None) -> None:
    """A plain aligned text table of ``rows`` over ``keys``."""
    file = file or sys.stdout
    cells = [[k for k in keys]] + [[_fmt(r.get(k, "")) for k in keys] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    for j, c in enumerate(cells):
        print("  ".join(x.rjust(w) if j else x.ljust(w) for x, w in zip(c, widths, strict=True)), file=file)


def _parse_seed(s: str) -> int:
    v = int(s)
    if v < 0:
        raise argparse.ArgumentTypeError("seed must be >= 0")
    return v


def cmd_scenarios(args: argparse.Namespace) -> int:
    from ftnav.scenario import builtin_descriptions

    for name, desc in builtin_descriptions().items():
        print(f"{name:24s} {desc}")
    return 0


def write_run_outputs(result: Any, out: Path, figures: bool = True) -> dict[str, Any]:
    """Write ``metrics.json``, ``log.npz`` and the figures of one run into ``out``."""
    from ftnav.fileio import atomic_write_text
    from ftnav.metrics import compute_metrics

    metrics = compute_metrics(result)
    out.mkdir(parents=True, exist_ok=True)
    result.log.save(out / "log.npz")
    atomic_write_text(out / "metrics.json", json.dumps(_jsonable(metrics), indent=2) + "\n")
    if figures:
        from ftnav.viz.trajectory import save_run_figures

        save_run_figures(result, out)
        if result.navigator_name == "planned" and "maps" in result.log:
            from ftnav.viz.planned import save_planned_figures

            save_planned_figures(result, out)  # the robot's map, the plans, true vs estimated path
    return metrics


def _jsonable(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    if hasattr(d, "item"):
        return _jsonable(d.item())
    return d


def cmd_run(args: argparse.Namespace) -> int:
    from ftnav.metrics import compute_metrics
    from ftnav.scenario import load_scenario
    from ftnav.sim.loop import run

    sc = load_scenario(args.scenario)
    if args.navigator:
        sc = sc.with_navigator(args.navigator)
    result = run(sc, seed=args.seed, progress=not args.no_progress and sys.stderr.isatty())
    if args.mcap:
        from ftnav.io.mcap_log import write_mcap

        write_mcap(result, args.mcap)
    if args.animate:
        from ftnav.viz.animate import write_animation

        write_animation(result, args.animate)
    if args.out:
        metrics = write_run_outputs(result, Path(args.out))
    else:
        metrics = compute_metrics(result)
    keys = ["success", "collided", "outcome", "time_s", "path_length_m", "sm1_m", "sm2_m", "tbe",
            "min_clearance_m", "goal_error_m", "steps"]
    print(f"scenario {sc.name} | navigator {result.navigator_name} | seed {result.seed}")
    print_table([metrics], keys)
    if result.reason and not result.success:
        print(f"reason: {result.reason}")
    if args.out:
        pngs = ", ".join(sorted(p.name for p in Path(args.out).glob("*.png")))
        print(f"wrote {args.out}/metrics.json, log.npz, {pngs}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ftnav", description="Fault-tolerant navigation for differential-drive robots.")
    p.add_argument("--version", action="version", version=f"ftnav {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scenario and print its metrics")
    r.add_argument("scenario", help="built-in scenario name (see `ftnav scenarios`) or a YAML file")
    r.add_argument("--navigator", choices=["goto", "gap", "neural", "dwa", "planned"], help="override the navigator")
    r.add_argument("--seed", type=_parse_seed, default=None, help="random seed (default: the scenario's)")
    r.add_argument("--out", help="write metrics.json, log.npz and figures to this folder")
    r.add_argument("--mcap", help="also write the run as an MCAP file (ROS 2 schemas)")
    r.add_argument("--animate", help="also write an animation (.gif or .mp4)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("scenarios", help="list the built-in scenarios")
    s.set_defaults(func=cmd_scenarios)

    _optional_commands(sub)
    return p


def _optional_commands(sub: Any) -> None:
    """Subcommands that live next to their stage."""
    try:
        from ftnav.planning.plan_cli import add_plan_parser

        add_plan_parser(sub)
    except ImportError:  # pragma: no cover - during development only
        pass
    try:
        from ftnav.experiments.cli import add_experiment_parsers
    except ImportError:  # pragma: no cover - during development only
        return
    add_experiment_parsers(sub)
    from ftnav.logs.cli import add_parser as add_logs_parser  # real robot logs (issue 18)

    add_logs_parser(sub)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FtnavError as e:
        if args.debug:
            raise
        print(f"ftnav: error: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        if args.debug:
            raise
        print(f"ftnav: error: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ftnav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
