"""A paper's printed response surface side by side with a refit of its own run table.

Matrix notation of the paper: Phi = b0 + X'b + X'BX (coded X, degrees), B symmetric with the interaction
coefficients halved. The paper's procedure: least squares, t tests, terms with p > alpha neglected, the runs
it removed left out. The printed surface, the removed runs and their notes are study data (study.toml
``[paper]`` and ``[paper.surface]``); nothing here knows which paper.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from analysis.stats.response_surface import (Fit, fit_quadratic, fit_terms, matrix_form, model_matrix,
                                             quadratic_terms, select_runs)

PRINT_TOL = 0.001  # one unit of the 3rd printed decimal (a paper may truncate, e.g. -1.0667 -> -1.066)


@dataclass(frozen=True)
class PrintedSurface:
    """The quadratic a paper prints, Phi = b0 + X'b + X'BX over coded ``factors``, and the R2 it claims."""
    b0: float
    b: np.ndarray
    B: np.ndarray
    factors: tuple[str, ...]
    r2_claimed: float | None = None

    def predict(self, df: pd.DataFrame) -> np.ndarray:
        """The printed surface evaluated at the coded rows of ``df`` [deg]."""
        X = df[list(self.factors)].to_numpy(float)
        return self.b0 + X @ self.b + np.einsum("ni,ij,nj->n", X, self.B, X)

    def entries(self) -> dict[str, float]:
        """Its matrix entries by name (:func:`matrix_entries`)."""
        return matrix_entries(self.b0, self.b, self.B, self.factors)

    def terms(self) -> dict[str, float]:
        """The printed surface as regression coefficients [deg per coded unit] under the fits' term names
        (Intercept, xi, xi^2, xi:xj = 2 B_ij), its zero entries left out."""
        return {t: (2.0 * v if ":" in t else v) for t, v in self.entries().items() if v != 0.0}


def printed_surface(study) -> PrintedSurface | None:
    """The study's ``[paper.surface]`` as a :class:`PrintedSurface`, None when it gives none."""
    s = study.paper.get("surface") if study.has_paper else None
    if not s:
        return None
    return PrintedSurface(float(s["b0"]), np.array(s["b"], float), np.array(s["B"], float),
                          tuple(study.factor_keys), s.get("r2_claimed"))


def r2(y: np.ndarray, p: np.ndarray) -> float:
    """Coefficient of determination 1 - SSres/SStot of predictions ``p`` for ``y``."""
    y, p = np.asarray(y, float), np.asarray(p, float)
    return float(1.0 - np.sum((y - p) ** 2) / np.sum((y - y.mean()) ** 2))


def matrix_entries(b0: float, b: np.ndarray, B: np.ndarray, factors: Sequence[str]) -> dict[str, float]:
    """Flatten (b0, b, B) into named entries: Intercept, xi (b), xi^2 (B_ii), xi:xj (B_ij, halved)."""
    k = len(factors)
    out = {"Intercept": float(b0)}
    out.update({factors[i]: float(b[i]) for i in range(k)})
    out.update({f"{factors[i]}^2": float(B[i, i]) for i in range(k)})
    out.update({f"{factors[i]}:{factors[j]}": float(B[i, j]) for i in range(k) for j in range(i + 1, k)})
    return out


def runs_text(runs: Sequence[int]) -> str:
    """[21] -> 'run 21', [5, 21] -> 'runs 5, 21'."""
    runs = [int(r) for r in runs]
    return f"run{'s' if len(runs) > 1 else ''} {', '.join(map(str, runs))}"


def orthogonal_terms(df: pd.DataFrame, factors: Sequence[str], tol: float = 1e-6) -> list[str]:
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
    """The printed surface vs the refit of the paper's table, with R2s on stated run sets."""
    rows: list[dict]              # term, printed, refit, refit_p, reproduced, orthogonal
    refit: Fit                    # backward elimination p > alpha, the removed runs excluded
    full: Fit                     # full quadratic, the removed runs excluded (for the Pareto chart)
    r2_rows: list[dict]           # what, runs, n, r2, set ('all', 'kept', 'consistent'; None for the claim)
    printed: PrintedSurface
    exclude: tuple[int, ...] = ()
    alpha: float = 0.1
    n_centre: int = 0             # centre runs of the table (pure error: n_centre - 1 df)
    removed_axial: tuple[str, str] | None = None   # (factor, '-' or '+') when the one removed run is an axial point

    def reproduced(self) -> list[str]:
        return [r["term"] for r in self.rows if r["reproduced"] and r["printed"] != 0.0]

    def both_zero(self) -> list[str]:
        return [r["term"] for r in self.rows if r["printed"] == 0.0 and r["refit"] == 0.0]

    def not_reproduced(self) -> list[str]:
        return [r["term"] for r in self.rows if not r["reproduced"]]


def _removed_axial(table: pd.DataFrame, factors: Sequence[str], exclude: Sequence[int]) -> tuple[str, str] | None:
    """(factor, sign) when exactly one run is removed and it is an axial point (one coded value beyond 1)."""
    if len(exclude) != 1:
        return None
    row = table[table["run"] == int(exclude[0])]
    if len(row) != 1:
        return None
    x = row[list(factors)].iloc[0].to_numpy(float)
    on = np.flatnonzero(np.abs(x) > 1e-9)
    if len(on) != 1 or abs(x[on[0]]) <= 1.0:
        return None
    return factors[int(on[0])], "-" if x[on[0]] < 0 else "+"


def compare(table: pd.DataFrame, printed: PrintedSurface, exclude: Sequence[int] = (),
            alpha: float = 0.1) -> Comparison:
    """Refit the paper's run table by its procedure (the runs it removed, ``exclude``, left out) and line it up
    with the printed surface, term by term."""
    factors = list(printed.factors)
    exclude = tuple(int(r) for r in exclude)
    refit = fit_quadratic(table, factors, "phi", alpha=alpha, exclude=exclude)
    full = fit_terms(select_runs(table, exclude), quadratic_terms(factors), factors=factors, excluded=exclude)
    fitted = matrix_entries(*matrix_form(refit), factors=factors)
    rows = []
    for term, pv in printed.entries().items():
        fv = fitted[term]
        # p-value of the term in the refit's own model (matrix-form name maps to the same model term)
        p = refit.pvalues.get(term)
        rows.append({"term": term, "printed": pv, "refit": fv, "refit_p": p,
                     "reproduced": bool(abs(fv - pv) <= PRINT_TOL + 1e-12)})
    orth = set(orthogonal_terms(select_runs(table, exclude), factors))
    for r in rows:
        r["orthogonal"] = r["term"] in orth
    r2_rows = r2_table(table, refit, printed, exclude, alpha)
    n_centre = int((np.abs(table[factors].to_numpy(float)).max(axis=1) < 1e-9).sum())
    return Comparison(rows, refit, full, r2_rows, printed, exclude, alpha, n_centre,
                      _removed_axial(table, factors, exclude))


def r2_table(table: pd.DataFrame, refit: Fit, printed: PrintedSurface, exclude: Sequence[int] = (),
             alpha: float = 0.1) -> list[dict]:
    """R2 of the printed surface and of the refit on several run sets (named explicitly)."""
    y = table["phi"].to_numpy(float)
    runs = table["run"].to_numpy(int)
    p13 = printed.predict(table)
    pre = refit.predict(table)
    kept = ~np.isin(runs, list(exclude))
    removed = runs_text(exclude) if len(exclude) else ""
    kept_name = f"{int(kept.sum())} runs ({removed} excluded)"
    sets = {"all": (f"all {len(y)} runs", np.ones(len(y), bool))}
    if len(exclude):
        sets["kept"] = (kept_name, kept)
    if "inconsistent" in table.columns:
        m = table["inconsistent"].to_numpy(int) == 0
        sets["consistent"] = (f"{int(m.sum())} consistent runs (all * runs excluded)", m)
    out = []
    if printed.r2_claimed is not None:
        out.append({"what": "claimed in the paper for Eq. 13",
                    "runs": f"not stated ({removed} removed)" if removed else "not stated", "n": None,
                    "r2": printed.r2_claimed, "set": None})
    for key, (name, m) in sets.items():
        out.append({"what": "printed Eq. 13", "runs": name, "n": int(m.sum()), "r2": r2(y[m], p13[m]), "set": key})
    refit_what = f"refit (backward elim. p>{alpha:g}" + (f", fitted without {removed})" if removed else ")")
    for key, (name, m) in sets.items():
        out.append({"what": refit_what, "runs": name, "n": int(m.sum()), "r2": r2(y[m], pre[m]), "set": key})
    fitted_on = kept_name if removed else sets["all"][0]
    out.append({"what": "refit, adjusted R2", "runs": fitted_on, "n": refit.n, "r2": refit.r2_adj, "set": "fitted"})
    out.append({"what": "refit, predicted R2 (PRESS)", "runs": fitted_on, "n": refit.n, "r2": refit.r2_pred,
                "set": "fitted"})
    return out


def _verdict(r: dict) -> str:
    if not r["reproduced"]:
        return "NO"
    return "yes (both 0)" if r["printed"] == 0.0 and r["refit"] == 0.0 else "yes"


def _value_text(v) -> str:
    """A table cell: a float to 3 decimals (scientific below 1e-3), '-' for None, else str."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) >= 1e-3 or v == 0 else f"{v:.1e}"
    return str(v)


def comparison_table(c: Comparison) -> str:
    """Plain-text table: term, printed, refit, p (refit), reproduced."""
    lines = [f"{'term':<10} {'printed Eq.13':>14} {'refit':>9} {'p (refit)':>10} {'orthogonal':>10}  reproduced"]
    for r in c.rows:
        lines.append(f"{r['term']:<10} {r['printed']:>14.3f} {r['refit']:>9.3f} {_value_text(r['refit_p']):>10} "
                     f"{'yes' if r['orthogonal'] else 'no':>10}  {_verdict(r)}")
    return "\n".join(lines)


def r2_text(c: Comparison) -> str:
    lines = [f"{'R2':>6}  {'n':>3}  what / on which runs"]
    for r in c.r2_rows:
        lines.append(f"{r['r2']:>6.3f}  {_value_text(r['n']):>3}  {r['what']} / {r['runs']}")
    return "\n".join(lines)


def markdown(c: Comparison, figures: Sequence[str] = (), calibration_md: str = "", study_ref: str = "STUDY",
             factor_names: Sequence[str] = ()) -> str:
    """The comparison as a Markdown report (tables + figure links); ``study_ref``: the study folder as the command
    that wrote it names it, ``factor_names``: the parameters of x1..xk."""
    f = c.refit
    k = len(c.printed.factors)
    removed = runs_text(c.exclude) if c.exclude else ""
    names = ", ".join(n.replace("_", " ") for n in factor_names)
    pe = f"pure error from the {c.n_centre} centre runs, {c.n_centre - 1} df"
    md = ["# Paper Eq. 13 vs a refit of its Table 2", "",
          f"Generated by `python3 -m analysis paper --study {study_ref}`. Coded factors x1..x{k}"
          + (f" = {names}" if names else "") + "; response phi [deg].",
          "Matrix notation Phi = b0 + X'b + X'BX: `xi` is b_i, `xi^2` is B_ii, `xi:xj` is B_ij = half the "
          "interaction coefficient. Refit: OLS on the full quadratic, backward elimination of the largest "
          f"p > {c.alpha:g} one at a time{', ' + removed + ' excluded' if removed else ''} (n = {f.n}). 'Reproduced' = "
          f"within {PRINT_TOL} of the printed 3-decimal value.", "",
          f"'Orthogonal' = the term's column is orthogonal to all others of the full quadratic on the {f.n} runs "
          "(squares centred), so its least-squares estimate is a fixed contrast, the same in any model.", "",
          "| term | printed Eq. 13 | refit | p (refit) | orthogonal | reproduced |",
          "|---|---:|---:|---:|:---:|:---:|"]
    for r in c.rows:
        v = _verdict(r)
        md.append(f"| `{r['term']}` | {r['printed']:.3f} | {r['refit']:.3f} | {_value_text(r['refit_p'])} | "
                  f"{'yes' if r['orthogonal'] else 'no'} | {v if v != 'NO' else '**no**'} |")
    md += ["", "## R2, and on which runs", "", "| R2 | n | model | runs |", "|---:|---:|---|---|"]
    for r in c.r2_rows:
        md.append(f"| {r['r2']:.3f} | {_value_text(r['n'])} | {r['what']} | {r['runs']} |")
    md += ["", f"Refit: RMSE {f.rmse:.2f} deg, leave-one-out RMSE {f.loo_rmse:.2f} deg, max |residual| "
           f"{f.max_abs:.2f} deg, lack-of-fit p = {_value_text(f.lack_of_fit_p)} ({pe}).",
           "", "## Reading", "",
           "- Reproduced (non-zero printed terms): " + ", ".join(f"`{t}`" for t in c.reproduced()) + ".",
           "- Not reproduced: " + ", ".join(f"`{t}`" for t in c.not_reproduced()) + ".",
           "- Orthogonal, printed non-zero, and not equal to the least-squares contrast of Table 2: "
           + (", ".join(f"`{r['term']}`" for r in c.rows if r["orthogonal"] and not r["reproduced"]
                        and r["printed"] != 0.0) or "none") + ".",
           f"- Printed 0 (dropped by the paper) but kept by this elimination at p <= {c.alpha:g}: "
           + (", ".join(f"`{r['term']}` (p = {r['refit_p']:.3f})" for r in c.rows
                        if r["printed"] == 0.0 and r["refit"] != 0.0) or "none") + "."]
    if c.removed_axial is not None:
        fx, sign = c.removed_axial
        md += [f"- {removed[0].upper() + removed[1:]} is the {fx} = {sign}alpha point: without it the {fx} and "
               f"square columns are no longer orthogonal, so the intercept, {fx} and the squares depend on which "
               "other terms are kept."]
    md += [""]
    if calibration_md:
        md += [calibration_md, ""]
    if figures:
        md += ["## Figures (refit)", ""] + [f"![{p}]({p})" for p in figures] + [""]
    return "\n".join(md)
