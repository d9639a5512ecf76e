"""CLI verb ``loop``: YADE's residual against EDEM and the experiment, before and after a model change
(two presets of the same study; see analysis.results.residual_loop). Writes JSON and a figure.

``loop screen``: candidate presets simulated at the decisive design runs and ranked against the baseline
(analysis.runs.screen; the points and the baseline from the study's [screen] section)."""
from __future__ import annotations

import argparse

from analysis.results.residual_loop import write_loop


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", nargs="?", default="compare", choices=("compare", "screen"),
                   help="compare (default): --before against --after on their runs; screen: --candidate presets "
                        "at the decisive points, then ranked")
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--before", default=None, help="compare: preset of the model as it was (required)")
    p.add_argument("--after", default=None, help="compare: preset of the model with the added effect (required)")
    p.add_argument("--factor", default=None, help="coded factor on the figure's residual panel (default: [screen] "
                                                  "pair_factor, else the first factor)")
    p.add_argument("--out", default=None, help="output folder (default <study>/report/model_loop/<after>, "
                                                "screen: <study>/report/model_loop/screen)")
    g = p.add_argument_group("screen")
    g.add_argument("--candidate", action="append", default=[], metavar="PRESET[@RUNS]",
                   help="a candidate preset, optionally at its own runs (PRESET@R,R,...); "
                        "repeat for several")
    g.add_argument("--baseline", default=None, help="preset the candidates are measured against (default: [screen])")
    g.add_argument("--points", default=None, help="design runs to screen at (default: chosen by [screen]'s rules)")
    g.add_argument("--jobs", type=int, default=1, help="simultaneous YADE jobs")
    g.add_argument("--threads", type=int, default=1, help="OpenMP threads per job")
    g.add_argument("--no-run", action="store_true", help="simulate nothing: rank what is finished, list the rest")


def run(args: argparse.Namespace) -> int:
    if args.action == "screen":
        from analysis.stats.intervals import parse_runs
        from analysis.runs.screen import run_screen
        points = parse_runs(args.points, flag="--points") if args.points else None
        cmd = "python3 -m analysis loop screen " + " ".join(f"--candidate {c}" for c in args.candidate)
        return run_screen(args.study, args.candidate, points=points, baseline=args.baseline, jobs=args.jobs,
                          threads=args.threads, simulate=not args.no_run, out_dir=args.out, command=cmd)
    print(write_loop(args.study, args.before, args.after, args.factor, args.out))
    return 0
