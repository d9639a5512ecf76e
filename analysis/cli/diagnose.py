"""Verb ``diagnose``: search the residuals of a quadratic fit for a missing effect (analysis.stats.diagnosis).

  python3 -m analysis diagnose --data CSV --json OUT [--response phi] [--exclude 21] [--figures DIR]
"""
from __future__ import annotations

import argparse
import json
import os

from analysis.cli.common import parse_runs
from analysis.report.figures import diagnosis_residuals_figure
from analysis.study.run_files import json_safe
from analysis.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="CSV: run, x1..xk (coded), response, optional order")
    p.add_argument("--json", required=True, help="output JSON report")
    p.add_argument("--response", default="phi", help="response column [deg] (default phi)")
    p.add_argument("--exclude", default="", help="run ids left out, e.g. 21 or 5,21, or * (the inconsistent=1 runs)")
    p.add_argument("--figures", default=None, help="directory for residual plots (PNG)")
    p.add_argument("--alpha", type=float, default=0.05, help="family-wise error rate over all candidates")
    p.add_argument("--mc", type=int, default=4000, help="Monte-Carlo draws calibrating the scan")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte-Carlo calibration")


def run(args: argparse.Namespace) -> int:
    from analysis.stats.diagnosis import run_diagnosis
    from analysis.stats.response_surface import read_runs_csv
    if not 0 < args.alpha < 1:
        raise InputError(f"--alpha {args.alpha}: must be between 0 and 1")
    if args.mc < 99:
        raise InputError(f"--mc {args.mc}: need at least 99 Monte-Carlo draws")
    import pandas as pd
    df = read_runs_csv(args.data, args.response, missing_response=True)
    if "run" not in df.columns:
        raise InputError(f"{args.data}: missing column 'run' (columns: {', '.join(df.columns)})")
    if "order" in df.columns:
        vals = pd.to_numeric(df["order"], errors="coerce")
        if vals.isna().any():
            i = int(vals.isna().to_numpy().nonzero()[0][0])
            raise InputError(f"{args.data}: row {i + 1}, column 'order': {str(df['order'].iloc[i])!r} is not a number")
    report, ctx = run_diagnosis(df, args.response, parse_runs(args.exclude.replace(";", ","), df, "--exclude"), args.alpha, args.mc,
                                args.seed, where=args.data)
    report["data"] = args.data
    if args.figures:
        report["figures"] = diagnosis_residuals_figure(args.figures, report, ctx)
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, "w") as fh:
        json.dump(json_safe(report), fh, indent=1)
    e = report["effect"]
    b, a = report["baseline"], report["augmented"]
    what = e["kind"] + (f" {','.join(e['factors'])}" if e.get("factors") else "") \
        + (f" run {e['runs'][0]}" if e.get("runs") else "") + (f" level {e['level']:.4g}" if e.get("level") is not None else "")
    p = f" (family-wise p = {e['p_value']:.3g})" if e.get("p_value") is not None else ""
    print(f"diagnose: {what}{p}; rmse {b['rmse']:.4g} -> {a['rmse']:.4g}, loo_rmse {b['loo_rmse']:.4g} -> "
          f"{a['loo_rmse']:.4g}, max_abs {b['max_abs']:.4g} -> {a['max_abs']:.4g}; wrote {args.json}")
    return 0
