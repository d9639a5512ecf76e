"""Verb ``diagnose``: search the residuals of a quadratic fit for a missing effect (analysis.stats.diagnosis,
written by analysis.report.diagnosis_files).

  python3 -m analysis diagnose --data CSV --json OUT [--response phi] [--exclude 21] [--figures DIR]
"""
from __future__ import annotations

import argparse

from analysis.report.diagnosis_files import diagnose_file


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="CSV: run, x1..xk (coded), response, optional order")
    p.add_argument("--json", required=True, help="output JSON report")
    p.add_argument("--response", default="phi", help="response column [deg] (default phi)")
    p.add_argument("--exclude", default="", help="run ids left out, e.g. 5 or 1,2,5, or * (the inconsistent=1 runs)")
    p.add_argument("--figures", default=None, help="directory for residual plots (PNG)")
    p.add_argument("--alpha", type=float, default=0.05, help="family-wise error rate over all candidates")
    p.add_argument("--mc", type=int, default=4000, help="Monte-Carlo draws calibrating the scan")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte-Carlo calibration")


def run(args: argparse.Namespace) -> int:
    print(diagnose_file(args.data, args.json, args.response, args.exclude, args.alpha, args.mc, args.seed,
                        args.figures))
    return 0
