"""CLI verb ``ccd``: run the study's design through yade-batch or SLURM, collect it, or show where each run
stands (analysis.runs.ccd)."""
from __future__ import annotations

import argparse

from analysis.runs.ccd import ccd


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--preset", default=None, help="preset name in study.toml [presets.NAME] (required)")
    p.add_argument("--jobs", type=int, default=2, help="simultaneous YADE jobs (local scheduler)")
    p.add_argument("--threads", type=int, default=1, help="OpenMP threads per job (SLURM: --cpus-per-task)")
    p.add_argument("--runs", default=None, help="only these run ids, e.g. 1,5,27")
    p.add_argument("--poll", type=float, default=15.0, help="seconds between progress lines")
    p.add_argument("--no-report", action="store_true", help="skip collecting results and the report")
    p.add_argument("--scheduler", default="local",
                   help="local (yade-batch on this machine, default) or slurm (one job array + a collect job)")
    p.add_argument("--dry-run", action="store_true", help="slurm: print the sbatch scripts, submit nothing")
    p.add_argument("--partition", default=None, help="slurm: partition (default: $SLURM_PARTITION, else the "
                                                     "cluster's default)")
    p.add_argument("--account", default=None, help="slurm: account (default: $SLURM_ACCOUNT, else none)")
    p.add_argument("--wait", action="store_true", help="slurm: block until the collect job ends; its status")
    p.add_argument("--status", action="store_true", help="print where each run stands (slurm: with its task), "
                                                         "start nothing")
    p.add_argument("--collect-only", action="store_true",
                   help="check the summaries, list failed runs, write results and report; compute nothing "
                        "(what the SLURM collect job runs)")


def run(args: argparse.Namespace) -> int:
    return ccd(args.study, args.preset, scheduler=args.scheduler, jobs=args.jobs, threads=args.threads,
               runs=args.runs, poll_s=args.poll,
               report=not args.no_report, status=args.status, collect_only=args.collect_only, dry_run=args.dry_run,
               partition=args.partition, account=args.account, wait=args.wait)
