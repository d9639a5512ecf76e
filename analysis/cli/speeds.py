"""CLI verb ``speeds``: the calibration's confirmed family at the study's other drum speeds (``make speeds``;
analysis.runs.speeds): which speed tells the sets apart."""
from __future__ import annotations

import argparse

from analysis.errors import InputError

from analysis.runs.speeds import run_speeds


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", default=None, help="study folder (its [speeds] section; make speeds: STUDY)")
    p.add_argument("--jobs", type=int, default=2, help="simultaneous YADE jobs (default 2: one per core)")
    p.add_argument("--threads", type=int, default=1, help="OpenMP threads per job")
    p.add_argument("--poll", type=float, default=30.0, help="seconds between progress lines")
    p.add_argument("--no-run", action="store_true", help="run nothing: the report from the runs that exist")


def run(args: argparse.Namespace) -> int:
    if not args.study:
        raise InputError("speeds: needs --study DIR (a study with a [speeds] section)")
    return run_speeds(args.study, jobs=args.jobs, threads=args.threads, poll_s=args.poll, no_run=args.no_run)
