"""``jobtable`` verb: the study's CCD as a yade-batch parameter table."""
from __future__ import annotations

import argparse

from analysis.runs.request import write_request_jobtable


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--out", required=True, help="table file to write")
    p.add_argument("--preset", default=None, help="preset name written in column 'preset' (required)")
    p.add_argument("--threads", type=int, default=1, help="OMP_NUM_THREADS per job (default 1)")


def run(args: argparse.Namespace) -> int:
    write_request_jobtable(args.study, args.out, args.preset, args.threads)
    return 0
