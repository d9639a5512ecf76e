"""``jobtable`` verb: the study's CCD as a yade-batch parameter table."""
from __future__ import annotations

import argparse
import os
import sys

from analysis.stats.design import design_from_study
from analysis.study.jobtable import jobtable_rows, read_jobtable, write_jobtable
from analysis.study.definition import load_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--out", required=True, help="table file to write")
    p.add_argument("--preset", default="paper", help="preset name written in column 'preset' (default paper)")
    p.add_argument("--threads", type=int, default=1, help="OMP_NUM_THREADS per job (default 1)")


def run(args: argparse.Namespace) -> int:
    study = load_study(args.study)
    rows = jobtable_rows(study, design_from_study(study), preset=args.preset, threads=args.threads,
                         study_ref=os.path.relpath(study.directory))
    write_jobtable(args.out, rows)
    read_jobtable(args.out)  # the written table must pass the strict reader
    print(f"wrote {args.out} ({len(rows)} jobs, preset {args.preset!r})", file=sys.stderr)
    return 0
