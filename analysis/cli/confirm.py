"""CLI verb ``confirm``: run the calibrated parameter sets with the drum model (see analysis.runs.confirm)."""
from __future__ import annotations

import argparse

from analysis.runs.confirm import confirm_command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--preset", default=None, help="preset whose finished runs give the surface (required)")
    p.add_argument("--sets", type=int, default=1, help="how many calibrated sets (nearest the centre first)")
    p.add_argument("--replicates", type=int, default=1, help="runs of each set, one seed (fill) each: folders "
                   "confirmKK, confirmKKr02, ... (the report gives their mean and its standard error)")
    p.add_argument("--measure-time", type=float, default=None, help="simulated seconds of each run's measuring "
                   "phase (0: the preset's window; default: the plan's), fixed in the plan at its first call")
    p.add_argument("--jobs", type=int, default=1, help="simultaneous YADE jobs")
    p.add_argument("--threads", type=int, default=1, help="OpenMP threads per job")
    p.add_argument("--new", action="store_true", help="recompute the sets from the current surface")
    p.add_argument("--no-report", action="store_true", help="do not rewrite the report afterwards")
    p.add_argument("--scheduler", default="local", help="local (yade-batch on this machine) or slurm (one job "
                   "array + a collect job, as make ccd SCHEDULER=slurm)")
    p.add_argument("--partition", default=None, help="slurm: partition (default: $SLURM_PARTITION)")
    p.add_argument("--account", default=None, help="slurm: account (default: $SLURM_ACCOUNT)")
    p.add_argument("--dry-run", action="store_true", help="slurm: print the sbatch scripts, submit nothing")
    p.add_argument("--wait", action="store_true", help="slurm: block until the collect job ends; its status")
    p.add_argument("--poll", type=float, default=30.0, help="seconds between progress lines")
    p.add_argument("--collect-only", action="store_true", help="compute nothing: list the sets' runs and write "
                   "the report (what the SLURM collect job runs)")
    p.add_argument("--refine", type=int, default=None, metavar="K", help="run nothing: add to the plan a set "
                   "refined from set K's finished runs (one step along the surface's gradient by their offset from "
                   "the target), to be run with --sets <its number>")
    p.add_argument("--surface", default="preset", help="surface to calibrate on: 'preset' (its own runs, folders "
                   "confirmKK) or 'table2' (refit of the paper's EDEM Table 2, folders transferKK)")


def run(args: argparse.Namespace) -> int:
    return confirm_command(args.study, args.preset, refine=args.refine, source=args.surface, n_sets=args.sets,
                           jobs=args.jobs, threads=args.threads, new=args.new, report=not args.no_report,
                           replicates=args.replicates, scheduler=args.scheduler, partition=args.partition,
                           account=args.account, dry_run=args.dry_run, wait=args.wait, poll_s=args.poll,
                           collect_only=args.collect_only, measure_time=args.measure_time)
