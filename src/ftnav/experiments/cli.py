"""Subcommands that run experiments: ``reproduce``, ``train``, ``batch``, ``suite``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from ftnav.cli_format import DefaultsHelpFormatter
from ftnav.errors import InputError

__all__ = ["add_experiment_parsers"]


def _nav_list(text: str) -> list[str]:
    from ftnav.config import did_you_mean
    from ftnav.control.registry import navigator_names

    names = navigator_names()
    navs = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in navs if n not in names]
    if bad or not navs:
        hint = did_you_mean(bad[0], names) if bad else f"; choose from {', '.join(names)}"
        raise InputError("--navigators", text, f"unknown navigator {bad[0]!r}{hint}" if bad else hint[2:])
    return navs


def cmd_batch(args: argparse.Namespace) -> int:
    from ftnav.experiments.batch import make_jobs, parse_faults, parse_seeds, run_batch, summarize
    from ftnav.experiments.suites import suite_worlds
    from ftnav.report import print_table

    barn_dir = getattr(args, "data", None) or os.environ.get("FTNAV_BARN_DIR")
    worlds = suite_worlds(args.suite, args.limit, barn_dir, select=getattr(args, "worlds", None))
    jobs = make_jobs(worlds, _nav_list(args.navigators), parse_seeds(args.seeds), parse_faults(args.faults), barn_dir)
    from ftnav.io.live import live_from_args

    with live_from_args(args, interrupt=True) as on_step:  # --live: the runs go one by one, in this process
        recs = run_batch(jobs, args.out, workers=args.workers, scheduler=args.scheduler,
                         progress=not args.no_progress,
                         accept_other_builds=args.accept_other_builds, keep_errors=args.keep_errors,
                         on_step=on_step, batched=not args.no_batched)
    rows = summarize(recs)
    keys = ["navigator", "fault", "runs", "success", "collision", "timeout", "other", "path_length_m", "sm1_m",
            "sm2_m", "tbe", "time_s"]
    if args.suite == "barn":
        from ftnav.experiments.barn_suite import barn_summary

        rows = barn_summary(recs, rows)
        keys += ["barn_score", "barn_score_2022"]
    print_table(rows, keys)
    exc = sum(r["outcome"] == "exception" for r in recs)
    print(f"{len(recs)} runs ({exc} raised); wrote {Path(args.out) / 'results.csv'}, results.parquet, summary.csv")
    if exc:
        first = next(r for r in recs if r["outcome"] == "exception")
        print(f"ftnav: error: {exc} of {len(recs)} runs raised (first: {first['world']} {first['navigator']} "
              f"seed {first['seed']}: {first.get('reason', '')}); they are retried on the next run", file=sys.stderr)
        return 1
    return 0


def _add_batch_args(b: argparse.ArgumentParser, default_navs: str) -> None:
    b.add_argument("--navigators", default=default_navs,
                   help="comma list of navigators, e.g. gap,neural,dwa,planned,goto")
    b.add_argument("--seeds", default="0:1", help="noise seeds: A:B (B exclusive) or a comma list")
    b.add_argument("--faults", default=None,
                   help="comma list of WHEEL:BIAS_MPS@ONSET_S[+acc] or none, e.g. none,both:0.2@60,left:0.1@30+acc "
                        "(+acc: accommodation on; default: none)")
    b.add_argument("--limit", type=int, default=None, help="only the first N worlds of the suite (default: all)")
    b.add_argument("--worlds", default=None,
                   help="which worlds of the suite, by position: A:B[:STEP] (B exclusive), a comma list, or "
                        "'public' (BARN's public test set 0, 6, ..., 294); --limit then takes the first N of them")
    b.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="local worker processes (1 runs in this process)")
    b.add_argument("--scheduler", default=None,
                   help="a Dask scheduler address tcp://HOST:PORT instead of local workers (extra dask)")
    b.add_argument("--out", required=True,
                   help="results folder: runs/ (one JSON record per run, resumable), results.csv, "
                        "results.parquet, summary.csv")
    b.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    b.add_argument("--no-batched", action="store_true",
                   help="run every job through the single-robot loop (default: jobs of navigators with a batched "
                        "form, goto and dwa, without a fault run together on the batched simulator, same records)")
    b.add_argument("--accept-other-builds", action="store_true",
                   help="resume with run records made by another ftnav build (default: recompute them)")
    b.add_argument("--keep-errors", action="store_true",
                   help="keep the records of runs that raised instead of retrying them (default: retry)")

    from ftnav.io.live import add_live_arguments

    add_live_arguments(b)
    b.set_defaults(func=cmd_batch)


def cmd_reproduce(args: argparse.Namespace) -> int:
    if args.document == "paper":
        from ftnav.experiments.paper import reproduce_paper

        return reproduce_paper(args.out, quick=args.quick, progress=True)
    from ftnav.experiments.thesis import reproduce_thesis

    return reproduce_thesis(args.out, quick=args.quick, progress=True)


def cmd_train(args: argparse.Namespace) -> int:
    from ftnav.experiments.drnn_batched import training_hooks
    from ftnav.experiments.drnn_training import train_drnn_cli

    return train_drnn_cli(args, **training_hooks(getattr(args, "batched", True), int(getattr(args, "online_batch", 1))))


def add_experiment_parsers(sub: Any) -> None:
    r = sub.add_parser(
        "reproduce", help="reproduce a source document's experiments", formatter_class=DefaultsHelpFormatter,
        description="paper: the five reactive-navigation experiments with the gap and neural navigators "
                    "(Table 1 beside the paper's), then the neural comparison over noise seeds, 30 random "
                    "worlds and online learning curves. thesis: the six chapter-5 scenarios (mapping, A*, "
                    "fault diagnosis) and the equal/unequal bias variants. Stages and progress go to stderr.")
    r.add_argument("document", choices=["paper", "thesis"], help="which source document")
    r.add_argument("--out", default=None,
                   help="write table.json and the figures into this folder (default: print the tables only)")
    r.add_argument("--quick", action="store_true",
                   help="a short check: paper: Table 1 runs as usual, but only the gap navigator's figures, "
                        "and the neural comparison on 1 scenario, 1 seed, 2 random worlds and 2 learning "
                        "episodes instead of 5, 5, 30 and 15; thesis: shortened scenarios, fewer variants "
                        "(the numbers are then not the reproduction's)")
    r.set_defaults(func=cmd_reproduce)

    from ftnav.experiments.drnn_defaults import (
        DEFAULT_EPOCHS,
        DEFAULT_N_WORLDS,
        DEFAULT_ONLINE_WORLDS,
        DEFAULT_WEIGHTS_OUT,
    )

    t = sub.add_parser(
        "train", help="train a learned navigator",
        description="Train the DRNN navigator: phase 1 fits it offline on arcs the geometric navigator "
                    "drives in seeded random worlds; phase 2 lets it learn online (RTRL, eq. 28 bound) while "
                    "driving further worlds. Writes the weights, the phase-1 weights beside them "
                    "(<stem>_phase1.npz) and a training-curve figure (<stem>_training.png).",
        formatter_class=DefaultsHelpFormatter)
    t.add_argument("model", choices=["drnn"], help="the model to train")
    t.add_argument("--seed", type=int, default=0, help="seed of the worlds, the noise and the fit")
    t.add_argument("--out", default=DEFAULT_WEIGHTS_OUT,
                   help="weights file (.npz) to write; the packaged weights change only if you name them")
    t.add_argument("--episodes", type=int, default=DEFAULT_N_WORLDS,
                   help="random worlds the geometric navigator drives for the phase-1 data set")
    t.add_argument("--epochs", type=int, default=DEFAULT_EPOCHS, help="phase-1 training epochs")
    t.add_argument("--dataset", default=None,
                   help="data set file: read it if it exists, else generate the data set and save it there")
    t.add_argument("--online-worlds", type=int, default=DEFAULT_ONLINE_WORLDS,
                   help="phase-2 (online learning) training worlds after the offline fit; 0 = phase 1 only")
    t.add_argument("--no-batched", dest="batched", action="store_false",
                   help="phase 1 one world after another on the single-robot loop, not the static worlds together "
                        "on the batched simulator (the same data set either way)")
    t.add_argument("--online-batch", type=int, default=1,
                   help="phase-2 worlds per round on the batched simulator, their final weights averaged into "
                        "the next round; 1 = the sequential phase (weights carried world to world), larger "
                        "values are faster but train different weights")
    t.set_defaults(func=cmd_train)

    fmt = DefaultsHelpFormatter
    b = sub.add_parser(
        "batch", help="run a suite over navigators x seeds x faults (resumable)", formatter_class=fmt,
        description="Run every world of a suite (paper: the five paper scenarios; thesis: the six chapter-5 "
                    "scenarios; random: 80 seeded random worlds, half with a moving obstacle; barn: the 300 BARN "
                    "worlds) with every navigator, seed and fault, on a process pool or a Dask cluster. Each "
                    "finished run is one record under OUT/runs/, so a rerun resumes; prints a summary table.")
    b.add_argument("suite", choices=["paper", "thesis", "random", "barn"], help="which worlds")
    b.add_argument("--data", default=None, help="BARN data folder (default: $FTNAV_BARN_DIR)")
    _add_batch_args(b, "gap")

    s = sub.add_parser(
        "suite", help="run a benchmark suite (BARN) and print its score", formatter_class=fmt,
        description="barn: the BARN challenge's 300 worlds (Perille et al. 2020) with its start, goal, 1 m "
                    "goal tolerance and 100 s limit; prints success, collisions and the challenge score per "
                    "navigator and writes OUT/summary.csv. Needs the BARN data folder (--data or "
                    "$FTNAV_BARN_DIR, with cylinders/, grids/ and path_files/).")
    s.add_argument("suite", choices=["barn"], help="which benchmark")
    s.add_argument("--data", default=None, help="BARN data folder (default: $FTNAV_BARN_DIR)")
    _add_batch_args(s, "gap")
