"""``design`` verb: the study's CCD (coded and physical) as CSV."""
from __future__ import annotations

import argparse
import sys

from analysis.stats.design import design_from_study
from analysis.study.definition import load_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--out", help="CSV to write (default: stdout)")


def run(args: argparse.Namespace) -> int:
    d = design_from_study(load_study(args.study))
    if args.out:
        d.to_csv(args.out, index=False)
        print(f"wrote {args.out} ({len(d)} runs)", file=sys.stderr)
    else:
        d.to_csv(sys.stdout, index=False)
    return 0
