"""The angle estimators of a set of runs side by side: each one's error against EDEM, and whether it ranks
the runs as the reported one does (analysis.model.angle_methods gives the per-run readings).

Input: one row per run with ``run``, a column per estimator (mean angle, deg; NaN where not read), ``edem``
(the paper's angle of the same design line, deg) and ``consistent`` (True when neither code flags the run).
Errors are over the consistent runs; ranks over every run all estimators read.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats

REFERENCE = "free_surface"     # the study's reported estimator


def estimator_table(runs: pd.DataFrame, estimators: Sequence[str], reference: str = REFERENCE) -> pd.DataFrame:
    """Per estimator: n consistent runs, bias and RMSE against EDEM [deg], the mean offset from the reference
    estimator on all runs [deg], and Spearman's rank correlation with the reference over all runs (1.0 = the
    same ranking)."""
    read = runs.dropna(subset=list(estimators))
    ok = read[read["consistent"].astype(bool) & np.isfinite(read["edem"].astype(float))]
    out = []
    for name in estimators:
        err = ok[name].astype(float) - ok["edem"].astype(float)
        rho = stats.spearmanr(read[name], read[reference]).correlation if len(read) > 2 else math.nan
        out.append({"estimator": name, "n_consistent": int(len(err)),
                    "bias_deg": float(err.mean()) if len(err) else math.nan,
                    "rmse_deg": float(np.sqrt(np.mean(err ** 2))) if len(err) else math.nan,
                    "offset_from_reference_deg": float((read[name] - read[reference]).mean()) if len(read) else math.nan,
                    "rank_correlation": float(rho), "n_runs": int(len(read))})
    return pd.DataFrame(out)


def spread_per_run(runs: pd.DataFrame, estimators: Sequence[str]) -> pd.Series:
    """Largest minus smallest reading of the estimators, per run [deg] (index: run)."""
    vals = runs.set_index("run")[list(estimators)].astype(float)
    return vals.max(axis=1) - vals.min(axis=1)
