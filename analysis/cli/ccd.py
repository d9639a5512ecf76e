"""CLI verb ``ccd``: run the study's design through yade-batch (analysis.runs.pipeline) or SLURM
(analysis.runs.slurm.submit); ``--status``: analysis.runs.status, analysis.runs.slurm.status."""
from __future__ import annotations

import argparse

from analysis.cli.common import parse_runs
from analysis.errors import InputError
from analysis.runs.pipeline import collect_ccd, run_ccd

SCHEDULERS = ("local", "slurm")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--preset", default="paper", help="preset name in study.toml [presets.NAME]")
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
    if args.scheduler not in SCHEDULERS:
        raise InputError(f"--scheduler {args.scheduler!r}: unknown scheduler (allowed: {', '.join(SCHEDULERS)})")
    slurm_only = [f for f, on in (("--dry-run", args.dry_run), ("--partition", args.partition is not None),
                                  ("--account", args.account is not None), ("--wait", args.wait)) if on]
    if slurm_only and args.scheduler != "slurm":
        raise InputError(f"{slurm_only[0]}: only with --scheduler slurm (the scheduler is {args.scheduler!r})")
    if args.collect_only and (args.status or args.dry_run or args.wait):
        raise InputError("--collect-only: not with --status, --dry-run or --wait")
    runs = parse_runs(args.runs, flag="--runs") if args.runs else None
    if args.collect_only:
        return collect_ccd(args.study, args.preset, runs=runs, threads=args.threads, report=not args.no_report)
    if args.scheduler == "slurm":
        if args.status:
            from analysis.runs.slurm.status import slurm_status
            return slurm_status(args.study, args.preset, runs=runs)
        from analysis.runs.slurm.submit import run_slurm
        return run_slurm(args.study, args.preset, threads=args.threads, runs=runs,
                         partition=args.partition, account=args.account, dry_run=args.dry_run,
                         wait=args.wait, poll_s=args.poll)
    if args.status:
        from analysis.runs.status import local_status
        return local_status(args.study, args.preset, runs=runs)
    return run_ccd(args.study, args.preset, jobs=args.jobs, threads=args.threads, poll_s=args.poll,
                   runs=runs, report=not args.no_report)
