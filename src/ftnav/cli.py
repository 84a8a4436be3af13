"""The ``ftnav`` command line.

Every user error (bad file, bad field, impossible query) prints one line
``ftnav: error: <file>: <field>: <reason>`` on stderr and exits with status 2; a traceback is
shown only with ``--debug``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ftnav import __version__
from ftnav.cli_format import ArgumentParser, DefaultsHelpFormatter
from ftnav.control.registry import navigator_names
from ftnav.errors import FtnavError

__all__ = ["main", "build_parser"]


def _navigator_name(s: str) -> str:
    from ftnav.config import did_you_mean

    if s not in navigator_names():
        raise argparse.ArgumentTypeError(f"unknown navigator {s!r}{did_you_mean(s, navigator_names())}")
    return s


def _parse_seed(s: str) -> int:
    try:
        v = int(s) if len(s) <= 20 else -1
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {s[:40]!r}") from None
    if not 0 <= v <= 2**63 - 1:
        raise argparse.ArgumentTypeError("seed must be a whole number in [0, 2**63 - 1]")
    return v


def cmd_scenarios(args: argparse.Namespace) -> int:
    from ftnav.control.registry import navigator_descriptions
    from ftnav.scenario import builtin_descriptions

    desc = builtin_descriptions(short=not args.long)
    width = max(len(n) for n in desc)
    for name, text in desc.items():
        print(f"{name:{width}s}  {text}")
    if not args.long:
        print("(ftnav scenarios --long: the whole descriptions; ftnav run NAME runs one)")
    print("\nnavigators (navigator.name, --navigator):")
    for name, text in navigator_descriptions().items():
        print(f"  {name:{width - 2}s}  {text}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from ftnav.metrics import compute_metrics
    from ftnav.report import print_table, write_run_outputs
    from ftnav.scenario import load_scenario
    from ftnav.sim.loop import run

    sc = load_scenario(args.scenario)
    if args.navigator:
        sc = sc.with_navigator(args.navigator)
    from ftnav.io.live import live_from_args

    with live_from_args(args, scenario=sc) as on_step:
        result = run(sc, seed=args.seed, progress=not args.no_progress, on_step=on_step)
    written: list[str] = []
    if args.mcap:
        from ftnav.io.mcap_log import write_mcap

        write_mcap(result, args.mcap)
        written.append(str(args.mcap))
    if args.animate:
        from ftnav.viz.animate import write_animation

        n_frames = write_animation(result, args.animate, progress=not args.no_progress)
        written.append(f"{args.animate} ({n_frames} frames)")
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
        written.insert(0, f"{args.out}/metrics.json, log.npz, {pngs}")
    if written:
        print("wrote " + "; ".join(written))
    return 0


def cmd_layout(args: argparse.Namespace) -> int:
    from ftnav.fileio import atomic_write_text
    from ftnav.io.live import layout_json

    if args.out:
        atomic_write_text(Path(args.out), layout_json())
        print(f"wrote {args.out} (Foxglove: Layouts > Import from file)")
    else:
        print(layout_json(), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from ftnav.io.live import add_live_arguments

    p = ArgumentParser(prog="ftnav", description="Fault-tolerant navigation for differential-drive robots.")
    p.add_argument("--version", action="version", version=f"ftnav {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scenario and print its metrics", formatter_class=DefaultsHelpFormatter,
                       description="Run one scenario (a built-in name, a YAML file, or barn:N with "
                                   "$FTNAV_BARN_DIR set) to its end and print its metrics; optionally write the "
                                   "run's files. Progress goes to stderr.")
    r.add_argument("scenario", help="built-in scenario name (see `ftnav scenarios`) or a YAML file")
    r.add_argument("--navigator", type=_navigator_name, metavar="NAME",
                   help=f"override the navigator: {', '.join(navigator_names())}")
    r.add_argument("--seed", type=_parse_seed, default=None, help="random seed (default: the scenario's)")
    r.add_argument("--out", help="write metrics.json, log.npz and figures to this folder")
    r.add_argument("--mcap", help="also write the run as an MCAP file (ROS 2 schemas)")
    r.add_argument("--animate", help="also write an animation (.gif or .mp4)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    add_live_arguments(r)
    r.set_defaults(func=cmd_run)

    lay = sub.add_parser("layout", help="write the Foxglove layout for --live and --mcap (Foxglove: Import layout)")
    lay.add_argument("--out", help="layout file to write (default: print it)")
    lay.set_defaults(func=cmd_layout)

    s = sub.add_parser("scenarios", help="list the built-in scenarios",
                       description="List the scenarios shipped with ftnav, one line each.")
    s.add_argument("--long", action="store_true", help="print each scenario's whole description")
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
