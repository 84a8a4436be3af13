"""Subcommands that run experiments: ``reproduce``, ``train``, ``batch``, ``suite``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from ftnav.errors import InputError

__all__ = ["add_experiment_parsers"]


def _nav_list(text: str) -> list[str]:
    from ftnav.sim.factory import NAVIGATORS

    navs = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in navs if n not in NAVIGATORS]
    if bad or not navs:
        raise InputError("--navigators", text, f"choose from {', '.join(NAVIGATORS)}")
    return navs


def cmd_batch(args: argparse.Namespace) -> int:
    from ftnav.cli import print_table
    from ftnav.experiments.batch import make_jobs, parse_faults, parse_seeds, run_batch, summarize
    from ftnav.experiments.suites import suite_worlds

    barn_dir = getattr(args, "data", None) or os.environ.get("FTNAV_BARN_DIR")
    worlds = suite_worlds(args.suite, args.limit, barn_dir)
    jobs = make_jobs(worlds, _nav_list(args.navigators), parse_seeds(args.seeds), parse_faults(args.faults), barn_dir)
    from ftnav.io.live import live_from_args

    with live_from_args(args, interrupt=True) as on_step:  # --live: the runs go one by one, in this process
        recs = run_batch(jobs, args.out, workers=args.workers, scheduler=args.scheduler,
                         progress=not args.no_progress and sys.stderr.isatty(),
                         accept_other_builds=args.accept_other_builds, on_step=on_step)
    rows = summarize(recs)
    keys = ["navigator", "fault", "runs", "success", "collision", "timeout", "other", "path_length_m", "sm1_m",
            "sm2_m", "tbe", "time_s"]
    if args.suite == "barn":
        from ftnav.experiments.barn_suite import barn_summary

        rows = barn_summary(recs, rows)
        keys.append("barn_score")
    print_table(rows, keys)
    exc = sum(r["outcome"] == "exception" for r in recs)
    print(f"{len(recs)} runs ({exc} raised); wrote {Path(args.out) / 'results.csv'}, results.parquet, summary.csv")
    return 0


def _add_batch_args(b: argparse.ArgumentParser, default_navs: str) -> None:
    b.add_argument("--navigators", default=default_navs, help="comma list, e.g. gap,neural,dwa,planned,goto")
    b.add_argument("--seeds", default="0:1", help="A:B (B exclusive) or a comma list")
    b.add_argument("--faults", default=None, help="e.g. none,both:0.2@60,left:0.1@30+acc")
    b.add_argument("--limit", type=int, default=None, help="only the first N worlds")
    b.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local worker processes")
    b.add_argument("--scheduler", default=None, help="a Dask scheduler address tcp://HOST:PORT")
    b.add_argument("--out", required=True, help="results folder (resumable)")
    b.add_argument("--no-progress", action="store_true")
    b.add_argument("--accept-other-builds", action="store_true",
                   help="resume with run records made by another ftnav build (default: recompute them)")
    from ftnav.io.live import add_live_arguments

    add_live_arguments(b)
    b.set_defaults(func=cmd_batch)


def cmd_reproduce(args: argparse.Namespace) -> int:
    if args.document == "paper":
        from ftnav.experiments.paper import reproduce_paper

        return reproduce_paper(args.out, quick=args.quick)
    from ftnav.experiments.thesis import reproduce_thesis

    return reproduce_thesis(args.out, quick=args.quick)


def cmd_train(args: argparse.Namespace) -> int:
    from ftnav.experiments.drnn_training import train_drnn_cli

    return train_drnn_cli(args)


def add_experiment_parsers(sub: Any) -> None:
    r = sub.add_parser("reproduce", help="reproduce a source document's experiments")
    r.add_argument("document", choices=["paper", "thesis"])
    r.add_argument("--out", default=None, help="write table.json and the figures here")
    r.add_argument("--quick", action="store_true", help="fewer figures (for tests)")
    r.set_defaults(func=cmd_reproduce)

    t = sub.add_parser("train", help="train a learned navigator")
    t.add_argument("model", choices=["drnn"])
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", default=None, help="weights file (.npz); default: the packaged weights")
    t.add_argument("--episodes", type=int, default=None, help="number of random worlds for the data set")
    t.add_argument("--epochs", type=int, default=None)
    t.add_argument("--dataset", default=None, help="reuse a data set file instead of generating one")
    t.add_argument("--online-worlds", type=int, default=None,
                   help="phase-2 (online learning) training worlds after the offline fit; 0 = none")
    t.set_defaults(func=cmd_train)

    b = sub.add_parser("batch", help="run a suite over navigators x seeds x faults (resumable)")
    b.add_argument("suite", choices=["paper", "thesis", "random", "barn"])
    b.add_argument("--data", default=None, help="BARN data folder (or FTNAV_BARN_DIR)")
    _add_batch_args(b, "gap")

    s = sub.add_parser("suite", help="run a benchmark suite (BARN) and print its score")
    s.add_argument("suite", choices=["barn"])
    s.add_argument("--data", default=None, help="BARN data folder (or FTNAV_BARN_DIR)")
    _add_batch_args(s, "gap")
