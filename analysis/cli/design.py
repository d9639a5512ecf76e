"""``design`` verb: the study's CCD (coded and physical) as CSV."""
from __future__ import annotations

import argparse

from analysis.stats.design import write_design


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--out", help="CSV to write (default: stdout)")


def run(args: argparse.Namespace) -> int:
    write_design(args.study, args.out)
    return 0
