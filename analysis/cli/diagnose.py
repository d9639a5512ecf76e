"""Verbs ``diagnose`` (residual search of a quadratic fit) and ``generate`` (test data).

Both verbs are registered to this module in analysis/cli/main.py; the verb name (the
sub-parser's prog, and ``args.verb``) selects the options and the action.

  python3 -m analysis diagnose --data CSV --json OUT [--response phi] [--exclude 21] [--figures DIR]
  python3 -m analysis generate --k 5 --kind cubic --factor x3 --size 2 --noise 1 --seed 0 --out CSV
"""
from __future__ import annotations

import argparse
import json
import os

from analysis.cli.common import parse_runs
from analysis.report.figures import diagnosis_residuals_figure
from analysis.study.run_files import json_safe
from analysis.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the verb named at the end of ``parser.prog``."""
    if parser.prog.split()[-1] == "generate":
        _generate_arguments(parser)
    else:
        _diagnose_arguments(parser)


def run(args: argparse.Namespace) -> int:
    return run_generate(args) if args.verb == "generate" else run_diagnose(args)


def _diagnose_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="CSV: run, x1..xk (coded), response, optional order")
    p.add_argument("--json", required=True, help="output JSON report")
    p.add_argument("--response", default="phi", help="response column [deg] (default phi)")
    p.add_argument("--exclude", default="", help="run ids left out, e.g. 21 or 5,21, or * (the inconsistent=1 runs)")
    p.add_argument("--figures", default=None, help="directory for residual plots (PNG)")
    p.add_argument("--alpha", type=float, default=0.05, help="family-wise error rate over all candidates")
    p.add_argument("--mc", type=int, default=4000, help="Monte-Carlo draws calibrating the scan")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte-Carlo calibration")


def run_diagnose(args: argparse.Namespace) -> int:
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


def _generate_arguments(p: argparse.ArgumentParser) -> None:
    from analysis.stats.datagen import KINDS
    p.add_argument("--k", type=int, required=True, help="number of factors, 2..6")
    p.add_argument("--kind", required=True, choices=KINDS, help="injected effect")
    p.add_argument("--factor", default=None, help="factor (x3), or x1:x2:x3 for --kind aliased")
    p.add_argument("--size", type=float, default=0.0, help="effect size [deg] (sign kept; see analysis.stats.datagen)")
    p.add_argument("--noise", type=float, default=1.0, help="noise SD [deg]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output CSV (run, x1..xk, phi, order)")
    p.add_argument("--level", type=float, default=None, help="threshold level (coded, default 0)")
    p.add_argument("--run", type=int, default=None, help="outlier run id (default: drawn with the seed)")
    p.add_argument("--center", type=int, default=None, help="centre points (default 2 for k=5, else 4)")
    p.add_argument("--extra-axial", default="", help="further axial distances, e.g. 0.5")
    p.add_argument("--base", default="random", choices=("random", "paper"), help="base quadratic")
    p.add_argument("--no-shuffle", action="store_true", help="run order = standard order")


def run_generate(args: argparse.Namespace) -> int:
    from analysis.stats.datagen import generate
    try:
        extra = tuple(float(a) for a in args.extra_axial.split(",") if a.strip())
    except ValueError:
        raise InputError(f"--extra-axial {args.extra_axial!r}: expected numbers such as 0.5") from None
    df, inj = generate(args.k, args.kind, args.factor, args.size, args.noise, args.seed, args.level,
                       args.run, not args.no_shuffle, args.center, args.base, extra)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    df.to_csv(args.out, index=False)
    print(f"generate: {len(df)} runs, k={args.k}, injected {inj.kind} {':'.join(inj.factors)} size {inj.size:g}"
          + (f" level {inj.level:g}" if inj.level is not None else "") + (f" run {inj.run}" if inj.run else "")
          + f", noise {args.noise:g}; wrote {args.out}")
    return 0
