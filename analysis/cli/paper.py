"""``paper`` verb: the paper's printed surface (study.toml [paper.surface]) vs a refit of its run table; writes
report/paper/ (Markdown + figures;
analysis.report.paper_comparison)."""
from __future__ import annotations

import argparse

from analysis.report.paper_comparison import paper_comparison


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and the paper's run table)")
    p.add_argument("--out", help="report folder (default STUDY/report/paper)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNGs")
    p.add_argument("--starts", type=int, default=100, help="random starts of the calibration (default 100)")


def run(args: argparse.Namespace) -> int:
    paper_comparison(args.study, args.out, figures=not args.no_figures, n_starts=args.starts)
    return 0
