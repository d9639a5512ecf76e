"""``python3 -m analysis diagnose``: the residual diagnosis (analysis.stats.diagnosis) of a runs CSV, written as
JSON with its residual figures (analysis.report.figures)."""
from __future__ import annotations

import json
import os

import pandas as pd

from analysis.errors import InputError
from analysis.report.figures import diagnosis_residuals_figure
from analysis.stats.diagnosis import run_diagnosis
from analysis.stats.intervals import parse_runs
from analysis.stats.response_surface import read_runs_csv
from analysis.study.run_files import json_safe


def diagnose_file(data: str, json_path: str, response: str = "phi", exclude: str = "", alpha: float = 0.05,
                  n_mc: int = 4000, seed: int = 0, figures: str | None = None) -> str:
    """Diagnose ``data`` (the runs ``exclude`` names left out), write the report to ``json_path`` and the
    residual plots into ``figures`` (None: none); the one line to print."""
    if not 0 < alpha < 1:
        raise InputError(f"--alpha {alpha}: must be between 0 and 1")
    if n_mc < 99:
        raise InputError(f"--mc {n_mc}: need at least 99 Monte-Carlo draws")
    df = read_runs_csv(data, response, missing_response=True)
    if "run" not in df.columns:
        raise InputError(f"{data}: missing column 'run' (columns: {', '.join(df.columns)})")
    if "order" in df.columns:
        vals = pd.to_numeric(df["order"], errors="coerce")
        if vals.isna().any():
            i = int(vals.isna().to_numpy().nonzero()[0][0])
            raise InputError(f"{data}: row {i + 1}, column 'order': {str(df['order'].iloc[i])!r} is not a number")
    report, ctx = run_diagnosis(df, response, parse_runs(exclude.replace(";", ","), df, "--exclude"), alpha, n_mc,
                                seed, where=data)
    report["data"] = data
    if figures:
        report["figures"] = diagnosis_residuals_figure(figures, report, ctx)
    os.makedirs(os.path.dirname(os.path.abspath(json_path)), exist_ok=True)
    with open(json_path, "w") as fh:
        json.dump(json_safe(report), fh, indent=1)
    e = report["effect"]
    b, a = report["baseline"], report["augmented"]
    what = e["kind"] + (f" {','.join(e['factors'])}" if e.get("factors") else "") \
        + (f" run {e['runs'][0]}" if e.get("runs") else "") + (f" level {e['level']:.4g}" if e.get("level") is not None else "")
    p = f" (family-wise p = {e['p_value']:.3g})" if e.get("p_value") is not None else ""
    return (f"diagnose: {what}{p}; rmse {b['rmse']:.4g} -> {a['rmse']:.4g}, loo_rmse {b['loo_rmse']:.4g} -> "
            f"{a['loo_rmse']:.4g}, max_abs {b['max_abs']:.4g} -> {a['max_abs']:.4g}; wrote {json_path}")
