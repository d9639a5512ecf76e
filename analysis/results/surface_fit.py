"""The response surface of a preset's collected runs, by the paper's procedure (backward elimination at
alpha = 0.1 on the non-failed runs; the paper-removed run left out when it is inconsistent here too), and the
factors ranked by it. Angles in degrees, coded factors x1..xk."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.stats.response_surface import Fit, fit_quadratic, fit_terms, quadratic_terms, select_runs, term_factors
from analysis.results import runs_table as results

ALPHA = 0.1                           # paper: terms with p > 0.1 neglected


@dataclass
class SurfaceResult:
    """The quadratic fitted to this project's runs (None with ``why`` when it cannot be fitted).

    ``kept``: the same procedure with the paper-removed runs put back (None when none was removed
    or it cannot be fitted), so the report can show what leaving them out changed; ``removed``: those runs."""
    fit: Fit | None
    full: Fit | None
    excluded: dict[int, str]
    why: str = ""
    n_terms_full: int = 0
    kept: Fit | None = None
    removed: tuple[int, ...] = ()


def removed_why(run: int, note: str = "") -> str:
    """Why run ``run`` is out of the fit: the paper removed it (``note``: the paper's words, study.toml [paper]
    removed_note) and it is inconsistent here too."""
    return (f"inconsistent here, and the paper removed its run {int(run)} from the statistics"
            + (f" ('{note}')" if note else ""))


def paper_removed_exclusions(df: pd.DataFrame, runs: tuple[int, ...] = (), note: str = "") -> dict[int, str]:
    """Runs the paper left out of its fit that are flagged inconsistent here too (same treatment).

    A run the paper removed but that is consistent here stays in the fit."""
    bad = df[df["run"].isin(list(runs)) & (df["status"] == "inconsistent") & np.isfinite(df["phi"])]
    return {int(r): removed_why(r, note) for r in bad["run"]}


def fit_surface(df: pd.DataFrame, factors: list[str], alpha: float = ALPHA,
                paper_removed: tuple[int, ...] = (), removed_note: str = "") -> SurfaceResult:
    """Backward-eliminated quadratic on the non-failed runs with an angle (paper procedure).

    Inconsistent runs stay in, as the paper kept its * runs, except a run the paper removed from its statistics
    (``paper_removed``: the study's [paper] removed_runs, ``removed_note`` its reason) when it is inconsistent here
    too."""
    base = results.fit_exclusions(df)
    excl = {**base, **paper_removed_exclusions(df, paper_removed, removed_note)}     # disjoint: those have an angle
    n_coef = 1 + len(quadratic_terms(factors))
    n = len(df) - len(excl)
    if n <= n_coef:
        return SurfaceResult(None, None, excl, f"The response surface is not fitted: {n} usable runs, and the full "
                             f"quadratic in {len(factors)} factors has {n_coef} coefficients (it needs at least "
                             f"{n_coef + 1} runs).", n_coef)
    data = df[["run"] + factors + ["phi"]].copy()
    try:
        fit = fit_quadratic(data, factors, "phi", alpha=alpha, exclude=sorted(excl))
        full = fit_terms(select_runs(data, sorted(excl)), quadratic_terms(factors), factors=factors,
                         excluded=sorted(excl))
    except InputError as exc:
        return SurfaceResult(None, None, excl, f"The response surface is not fitted: {exc}.", n_coef)
    kept = None
    if len(excl) > len(base):
        try:
            kept = fit_quadratic(data, factors, "phi", alpha=alpha, exclude=sorted(base))
        except InputError:
            pass
    return SurfaceResult(fit, full, excl, "", n_coef, kept, tuple(sorted(set(excl) - set(base))))


def factor_ranking(fit: Fit) -> list[tuple[str, float, str]]:
    """(factor, largest |t| of a term containing it, that term), most significant first."""
    t = {k: abs(v) for k, v in fit.tvalues().items() if k != "Intercept"}
    out = []
    for f in fit.factors:
        cand = [(v, k) for k, v in t.items() if f in term_factors(k)]
        v, k = max(cand) if cand else (0.0, "-")
        out.append((f, v, k))
    return sorted(out, key=lambda r: -r[1])
