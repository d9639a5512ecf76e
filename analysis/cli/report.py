"""Verb ``report``: the study report of a preset (YADE against the paper's EDEM and Eq. 13).

  python3 -m analysis report --study DIR --preset NAME [--out FOLDER]   (default DIR/report/NAME/, holds report.md)
"""
from __future__ import annotations

import argparse
import sys

from analysis.errors import InputError
from analysis.report.document import write_report


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and runs/)")
    p.add_argument("--preset", required=True, help="run preset whose runs/<preset>/runNN/ folders are read")
    p.add_argument("--out", help="folder (default STUDY/report/PRESET)")
    p.add_argument("--starts", type=int, default=100, help="random starts of the calibration (default 100)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNGs")


def run(args: argparse.Namespace) -> int:
    if args.starts < 1:
        raise InputError(f"--starts {args.starts}: must be >= 1")
    path = write_report(args.study, args.preset, args.out, n_starts=args.starts, with_figures=not args.no_figures)
    first = path.read_text(encoding="utf-8").splitlines()[2]
    print(f"wrote {path} ({first.replace('**', '')})", file=sys.stdout)
    return 0
