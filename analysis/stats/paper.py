"""The paper's Eq. 13 side by side with a refit of its Table 2.

Matrix notation of the paper: Phi = b0 + X'b + X'BX (coded X, degrees), B
symmetric with the interaction coefficients halved. The paper's procedure:
least squares, t tests, terms with p > 0.1 neglected, run 21 removed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from analysis.stats.response_surface import (Fit, fit_quadratic, fit_terms, matrix_form, model_matrix,
                                             quadratic_terms, select_runs)

EQ13_B0 = 54.731
EQ13_B = np.array([0.0, -1.066, 0.0, 4.021, 0.0])
EQ13_BB = np.array([
    [1.691, 0.578, 0.794, 0.000, 0.000],
    [0.578, 0.000, 0.000, -0.075, -0.816],
    [0.794, 0.000, -8.502, 0.000, 0.000],
    [0.000, -0.075, 0.000, 0.000, -0.607],
    [0.000, -0.816, 0.000, -0.607, 0.000],
])
EQ13_R2_CLAIMED = 0.915
FACTORS = ["x1", "x2", "x3", "x4", "x5"]
PRINT_TOL = 0.001  # one unit of the 3rd printed decimal (the paper seems to truncate, e.g. -1.0667 -> -1.066)


def eq13_predict(df: pd.DataFrame, b0: float = EQ13_B0, b: np.ndarray = EQ13_B, B: np.ndarray = EQ13_BB,
                 factors: Sequence[str] = FACTORS) -> np.ndarray:
    """Printed Eq. 13 evaluated at the coded rows of ``df`` [deg]."""
    X = df[list(factors)].to_numpy(float)
    return b0 + X @ b + np.einsum("ni,ij,nj->n", X, B, X)


def r2(y: np.ndarray, p: np.ndarray) -> float:
    """Coefficient of determination 1 - SSres/SStot of predictions ``p`` for ``y``."""
    y, p = np.asarray(y, float), np.asarray(p, float)
    return float(1.0 - np.sum((y - p) ** 2) / np.sum((y - y.mean()) ** 2))


def matrix_entries(b0: float, b: np.ndarray, B: np.ndarray, factors: Sequence[str] = FACTORS) -> dict[str, float]:
    """Flatten (b0, b, B) into named entries: Intercept, xi (b), xi^2 (B_ii), xi:xj (B_ij, halved)."""
    k = len(factors)
    out = {"Intercept": float(b0)}
    out.update({factors[i]: float(b[i]) for i in range(k)})
    out.update({f"{factors[i]}^2": float(B[i, i]) for i in range(k)})
    out.update({f"{factors[i]}:{factors[j]}": float(B[i, j]) for i in range(k) for j in range(i + 1, k)})
    return out


def eq13_terms() -> dict[str, float]:
    """The printed Eq. 13 as regression coefficients [deg per coded unit] under the fits' term names (Intercept,
    xi, xi^2, xi:xj = 2 B_ij), its zero entries left out."""
    return {t: (2.0 * v if ":" in t else v) for t, v in matrix_entries(EQ13_B0, EQ13_B, EQ13_BB).items() if v != 0.0}


def orthogonal_terms(df: pd.DataFrame, factors: Sequence[str] = FACTORS, tol: float = 1e-6) -> list[str]:
    """Terms of the full quadratic whose column is orthogonal to every other column on ``df``'s runs.

    Squares are centred (so orthogonality to the intercept is automatic for them); the estimate of such
    a term is the same in every sub-model that contains it: a fixed contrast of the runs.
    """
    M = model_matrix(df, quadratic_terms(list(factors)))
    for f in factors:
        M[f"{f}^2"] -= M[f"{f}^2"].mean()
    G = M.to_numpy(float).T @ M.to_numpy(float)
    names = list(M.columns)
    out = []
    for i, t in enumerate(names):
        if t == "Intercept":
            continue
        others = [j for j in range(len(names)) if j != i]
        if np.all(np.abs(G[i, others]) <= tol * max(G[i, i], 1.0)):
            out.append(t)
    return out


@dataclass
class Comparison:
    """Printed Eq. 13 vs the refit, with R2s on stated run sets."""
    rows: list[dict]              # term, printed, refit, refit_p, reproduced, orthogonal
    refit: Fit                    # backward elimination p > 0.1, run 21 excluded
    full: Fit                     # full quadratic, run 21 excluded (for the Pareto chart)
    r2_rows: list[dict]           # what, runs, n, r2

    def reproduced(self) -> list[str]:
        return [r["term"] for r in self.rows if r["reproduced"] and r["printed"] != 0.0]

    def both_zero(self) -> list[str]:
        return [r["term"] for r in self.rows if r["printed"] == 0.0 and r["refit"] == 0.0]

    def not_reproduced(self) -> list[str]:
        return [r["term"] for r in self.rows if not r["reproduced"]]


def compare(table2: pd.DataFrame, alpha: float = 0.1, exclude: Sequence[int] = (21,)) -> Comparison:
    """Refit Table 2 by the paper's procedure and line it up with Eq. 13, term by term."""
    refit = fit_quadratic(table2, FACTORS, "phi", alpha=alpha, exclude=exclude)
    full = fit_terms(select_runs(table2, exclude), quadratic_terms(FACTORS), factors=FACTORS, excluded=exclude)
    printed = matrix_entries(EQ13_B0, EQ13_B, EQ13_BB)
    fitted = matrix_entries(*matrix_form(refit))
    rows = []
    for term, pv in printed.items():
        fv = fitted[term]
        # p-value of the term in the refit's own model (matrix-form name maps to the same model term)
        p = refit.pvalues.get(term)
        rows.append({"term": term, "printed": pv, "refit": fv, "refit_p": p,
                     "reproduced": bool(abs(fv - pv) <= PRINT_TOL + 1e-12)})
    orth = set(orthogonal_terms(select_runs(table2, exclude)))
    for r in rows:
        r["orthogonal"] = r["term"] in orth
    r2_rows = r2_table(table2, refit)
    return Comparison(rows, refit, full, r2_rows)


def r2_table(table2: pd.DataFrame, refit: Fit) -> list[dict]:
    """R2 of the printed Eq. 13 and of the refit on several run sets (named explicitly)."""
    y = table2["phi"].to_numpy(float)
    runs = table2["run"].to_numpy(int)
    p13 = eq13_predict(table2)
    pre = refit.predict(table2)
    sets = {
        "all 28 runs": np.ones(len(y), bool),
        "27 runs (run 21 excluded)": runs != 21,
    }
    if "inconsistent" in table2.columns:
        sets["20 consistent runs (all * runs excluded)"] = table2["inconsistent"].to_numpy(int) == 0
    out = [{"what": "claimed in the paper for Eq. 13", "runs": "not stated (run 21 removed)", "n": None,
            "r2": EQ13_R2_CLAIMED}]
    for name, m in sets.items():
        out.append({"what": "printed Eq. 13", "runs": name, "n": int(m.sum()), "r2": r2(y[m], p13[m])})
    for name, m in sets.items():
        out.append({"what": "refit (backward elim. p>0.1, fitted without run 21)", "runs": name,
                    "n": int(m.sum()), "r2": r2(y[m], pre[m])})
    out.append({"what": "refit, adjusted R2", "runs": "27 runs (run 21 excluded)", "n": refit.n, "r2": refit.r2_adj})
    out.append({"what": "refit, predicted R2 (PRESS)", "runs": "27 runs (run 21 excluded)", "n": refit.n,
                "r2": refit.r2_pred})
    return out


def _verdict(r: dict) -> str:
    if not r["reproduced"]:
        return "NO"
    return "yes (both 0)" if r["printed"] == 0.0 and r["refit"] == 0.0 else "yes"


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) >= 1e-3 or v == 0 else f"{v:.1e}"
    return str(v)


def comparison_table(c: Comparison) -> str:
    """Plain-text table: term, printed, refit, p (refit), reproduced."""
    lines = [f"{'term':<10} {'printed Eq.13':>14} {'refit':>9} {'p (refit)':>10} {'orthogonal':>10}  reproduced"]
    for r in c.rows:
        lines.append(f"{r['term']:<10} {r['printed']:>14.3f} {r['refit']:>9.3f} {_fmt(r['refit_p']):>10} "
                     f"{'yes' if r['orthogonal'] else 'no':>10}  {_verdict(r)}")
    return "\n".join(lines)


def r2_text(c: Comparison) -> str:
    lines = [f"{'R2':>6}  {'n':>3}  what / on which runs"]
    for r in c.r2_rows:
        lines.append(f"{r['r2']:>6.3f}  {_fmt(r['n']):>3}  {r['what']} / {r['runs']}")
    return "\n".join(lines)


def markdown(c: Comparison, figures: Sequence[str] = (), calibration_md: str = "") -> str:
    """The comparison as a Markdown report (tables + figure links)."""
    f = c.refit
    md = ["# Paper Eq. 13 vs a refit of its Table 2", "",
          "Generated by `python3 -m analysis paper --study studies/acerola_ccd`. Coded factors x1..x5 = shear "
          "modulus, restitution, static friction, rolling friction, interface energy; response phi [deg].",
          "Matrix notation Phi = b0 + X'b + X'BX: `xi` is b_i, `xi^2` is B_ii, `xi:xj` is B_ij = half the "
          "interaction coefficient. Refit: OLS on the full quadratic, backward elimination of the largest "
          f"p > 0.1 one at a time, run 21 excluded (n = {f.n}). 'Reproduced' = within {PRINT_TOL} of the printed "
          "3-decimal value.", "",
          "'Orthogonal' = the term's column is orthogonal to all others of the full quadratic on the 27 runs "
          "(squares centred), so its least-squares estimate is a fixed contrast, the same in any model.", "",
          "| term | printed Eq. 13 | refit | p (refit) | orthogonal | reproduced |",
          "|---|---:|---:|---:|:---:|:---:|"]
    for r in c.rows:
        v = _verdict(r)
        md.append(f"| `{r['term']}` | {r['printed']:.3f} | {r['refit']:.3f} | {_fmt(r['refit_p'])} | "
                  f"{'yes' if r['orthogonal'] else 'no'} | {v if v != 'NO' else '**no**'} |")
    md += ["", "## R2, and on which runs", "", "| R2 | n | model | runs |", "|---:|---:|---|---|"]
    for r in c.r2_rows:
        md.append(f"| {r['r2']:.3f} | {_fmt(r['n'])} | {r['what']} | {r['runs']} |")
    md += ["", f"Refit: RMSE {f.rmse:.2f} deg, leave-one-out RMSE {f.loo_rmse:.2f} deg, max |residual| "
           f"{f.max_abs:.2f} deg, lack-of-fit p = {_fmt(f.lack_of_fit_p)} (pure error from the 2 centre runs, 1 df).",
           "", "## Reading", "",
           "- Reproduced (non-zero printed terms): " + ", ".join(f"`{t}`" for t in c.reproduced()) + ".",
           "- Not reproduced: " + ", ".join(f"`{t}`" for t in c.not_reproduced()) + ".",
           "- Orthogonal, printed non-zero, and not equal to the least-squares contrast of Table 2: "
           + (", ".join(f"`{r['term']}`" for r in c.rows if r["orthogonal"] and not r["reproduced"]
                        and r["printed"] != 0.0) or "none") + ".",
           "- Printed 0 (dropped by the paper) but kept by this elimination at p <= 0.1: "
           + (", ".join(f"`{r['term']}` (p = {r['refit_p']:.3f})" for r in c.rows
                        if r["printed"] == 0.0 and r["refit"] != 0.0) or "none") + ".",
           "- Run 21 is the x3 = -alpha point: without it the x3 and square columns are no longer orthogonal, "
           "so the intercept, x3 and the squares depend on which other terms are kept.", ""]
    if calibration_md:
        md += [calibration_md, ""]
    if figures:
        md += ["## Figures (refit)", ""] + [f"![{p}]({p})" for p in figures] + [""]
    return "\n".join(md)
