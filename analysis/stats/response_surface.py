"""Second-order response surface by ordinary least squares (statsmodels OLS).

Conventions: coded factors in columns ``x1..xk``; the response (default ``phi``,
degrees) in its own column; run ids in column ``run``. Term names are ``xi``,
``xi^2``, ``xi^3``, ``xi:xj`` (product), or any other column of the data frame
used as-is (custom regressors). The paper's matrix notation is
``Phi = b0 + X'b + X'BX`` with B symmetric and the interactions halved.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd
from statsmodels.regression.linear_model import OLS

from analysis.errors import InputError
from analysis.stats.intervals import contiguous_ranges

FACTOR_RE = re.compile(r"^x(\d+)$")


def factor_columns(df: pd.DataFrame) -> list[str]:
    """The coded-factor columns ``x1, x2, ...`` of ``df``, in numeric order."""
    cols = [c for c in df.columns if FACTOR_RE.match(str(c))]
    return sorted(cols, key=lambda c: int(FACTOR_RE.match(c).group(1)))


def quadratic_terms(factors: list[str]) -> list[str]:
    """Full quadratic model terms in canonical order: linear, squares, interactions i<j."""
    lin = list(factors)
    sq = [f"{f}^2" for f in factors]
    inter = [f"{a}:{b}" for i, a in enumerate(factors) for b in factors[i + 1:]]
    return lin + sq + inter


def term_factors(term: str) -> list[str]:
    """Column names a term is built from: 'x1:x2' -> ['x1','x2'], 'x1^2' -> ['x1']."""
    out: list[str] = []
    for part in term.split(":"):
        base = part.split("^", 1)[0]
        if base not in out:
            out.append(base)
    return out


def _term_column(df: pd.DataFrame, term: str) -> pd.Series:
    """Evaluate one term on ``df`` (columns used as-is take precedence)."""
    if term in df.columns:
        return df[term].astype(float)
    if ":" in term:
        col = pd.Series(1.0, index=df.index)
        for part in term.split(":"):
            col = col * _term_column(df, part)
        return col
    m = re.match(r"^(.+)\^(\d+)$", term)
    if m and m.group(1) in df.columns:
        return df[m.group(1)].astype(float) ** int(m.group(2))
    raise InputError(f"model term '{term}': no such column or product/power of columns "
                     f"(columns: {', '.join(map(str, df.columns))})")


def model_matrix(df: pd.DataFrame, terms: list[str]) -> pd.DataFrame:
    """Design matrix with an 'Intercept' column followed by ``terms`` (in that order)."""
    cols = {"Intercept": pd.Series(1.0, index=df.index)}
    for t in terms:
        if t == "Intercept":
            continue
        cols[t] = _term_column(df, t)
    return pd.DataFrame(cols, index=df.index)


@dataclass
class Fit:
    """An OLS fit of ``response`` on ``terms``; R2s and errors are on the fitted runs only."""
    terms: dict[str, float]
    pvalues: dict[str, float]
    r2: float
    r2_adj: float
    r2_pred: float
    lack_of_fit_p: float | None
    rmse: float
    loo_rmse: float
    max_abs: float
    excluded: list[int]
    factors: list[str]
    response: str
    n: int
    results: Any = field(repr=False)
    data: pd.DataFrame | None = field(default=None, repr=False)

    @property
    def term_names(self) -> list[str]:
        """Model terms without the intercept, in fitted order."""
        return [t for t in self.terms if t != "Intercept"]

    def predict(self, df: pd.DataFrame) -> np.ndarray:
        """Predicted response at the rows of ``df`` (needs the factor columns)."""
        X = model_matrix(df, self.term_names)
        beta = np.array([self.terms[c] for c in X.columns])
        return X.to_numpy(float) @ beta

    def residuals(self) -> np.ndarray:
        """Observed minus fitted, on the fitted runs."""
        return np.asarray(self.results.resid, dtype=float)

    def tvalues(self) -> dict[str, float]:
        """Student t of each coefficient (coef / standard error)."""
        return {k: float(v) for k, v in self.results.tvalues.items()}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "response": self.response, "factors": self.factors, "n": self.n,
            "excluded": self.excluded, "terms": self.terms, "pvalues": self.pvalues,
            "r2": self.r2, "r2_adj": self.r2_adj, "r2_pred": self.r2_pred,
            "lack_of_fit_p": self.lack_of_fit_p, "rmse": self.rmse,
            "loo_rmse": self.loo_rmse, "max_abs": self.max_abs,
        }


def _check_numeric(df: pd.DataFrame, cols: Iterable[str], where: str = "data") -> None:
    for c in cols:
        if c not in df.columns:
            raise InputError(f"{where}: missing column '{c}' (columns: {', '.join(map(str, df.columns))})")
        vals = pd.to_numeric(df[c], errors="coerce")
        bad = vals.isna() | ~np.isfinite(vals.astype(float))
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(f"{where}: row {i + 1}, column '{c}': {df[c].iloc[i]!r} is not a finite number")


def lack_of_fit(results: Any, df: pd.DataFrame, factors: Sequence[str]) -> float | None:
    """p-value of the lack-of-fit F test against pure error from replicated factor settings.

    Pure error SS is the within-group SS of runs with identical ``factors``; None when
    there are no replicates or no lack-of-fit degrees of freedom remain.
    """
    y = np.asarray(results.model.endog, float)
    keys = df[list(factors)].round(9).apply(tuple, axis=1).to_numpy()
    groups = pd.Series(y).groupby(keys)
    ss_pe = float(sum(((g - g.mean()) ** 2).sum() for _, g in groups))
    df_pe = int(sum(len(g) - 1 for _, g in groups))
    ss_res = float(results.ssr)
    df_res = int(round(results.df_resid))
    df_lof = df_res - df_pe
    if df_pe <= 0 or df_lof <= 0:
        return None
    from scipy import stats
    if ss_pe <= 0:
        return 0.0
    F = ((ss_res - ss_pe) / df_lof) / (ss_pe / df_pe)
    return float(stats.f.sf(F, df_lof, df_pe))


def _ols(df: pd.DataFrame, terms: list[str], response: str) -> Any:
    X = model_matrix(df, terms)
    if len(df) <= X.shape[1]:
        raise InputError(f"too few runs for the model: {len(df)} runs, {X.shape[1]} coefficients "
                         f"(need more runs than coefficients)")
    if np.linalg.matrix_rank(X.to_numpy(float)) < X.shape[1]:
        raise InputError(f"model matrix is rank-deficient ({X.shape[1]} terms, rank "
                         f"{np.linalg.matrix_rank(X.to_numpy(float))}): the design cannot separate these terms")
    return OLS(df[response].astype(float), X).fit()


def fit_terms(df: pd.DataFrame, terms: list[str], response: str = "phi",
              factors: list[str] | None = None, excluded: Sequence[int] = ()) -> Fit:
    """Plain OLS of ``response`` on ``terms`` (plus intercept), no elimination."""
    factors = factors if factors is not None else factor_columns(df)
    needed = [response] + [c for t in terms if t not in df.columns for c in term_factors(t)]
    _check_numeric(df, dict.fromkeys(needed))
    df = df.reset_index(drop=True)
    res = _ols(df, [t for t in terms if t != "Intercept"], response)
    y = np.asarray(res.model.endog, float)
    resid = np.asarray(res.resid, float)
    h = res.get_influence().hat_matrix_diag
    with np.errstate(divide="ignore", invalid="ignore"):
        press_res = resid / (1.0 - h)
    press = float(np.sum(press_res ** 2))
    sst = float(np.sum((y - y.mean()) ** 2))
    lof = lack_of_fit(res, df, factors) if factors and all(f in df.columns for f in factors) else None
    return Fit(
        terms={k: float(v) for k, v in res.params.items()},
        pvalues={k: float(v) for k, v in res.pvalues.items()},
        r2=float(res.rsquared), r2_adj=float(res.rsquared_adj),
        r2_pred=float(1.0 - press / sst) if sst > 0 else float("nan"),
        lack_of_fit_p=lof,
        rmse=float(np.sqrt(np.mean(resid ** 2))),
        loo_rmse=float(np.sqrt(press / len(y))),
        max_abs=float(np.max(np.abs(resid))),
        excluded=[int(r) for r in excluded], factors=list(factors), response=response,
        n=len(y), results=res, data=df,
    )


def _protected(term: str, remaining: list[str]) -> bool:
    """Hierarchy: a main effect stays while another remaining term contains it."""
    if ":" in term or "^" in term:
        return False
    return any(t != term and term in term_factors(t) for t in remaining)


def backward_eliminate(df: pd.DataFrame, terms: list[str], response: str = "phi",
                       alpha: float = 0.1, hierarchical: bool = False,
                       keep: Sequence[str] = ()) -> list[str]:
    """Drop the term with the largest p > alpha, one at a time, refitting each time.

    ``hierarchical`` keeps a main effect while any term containing it remains;
    ``keep`` terms are never dropped. Returns the surviving terms, original order.
    """
    needed = [response] + [c for t in terms if t not in df.columns for c in term_factors(t)]
    _check_numeric(df, dict.fromkeys(needed))
    df = df.reset_index(drop=True)
    current = [t for t in terms if t != "Intercept"]
    while current:
        res = _ols(df, current, response)
        cands = [t for t in current if t not in keep and not (hierarchical and _protected(t, current))]
        if not cands:
            break
        worst = max(cands, key=lambda t: float(res.pvalues[t]))
        if not float(res.pvalues[worst]) > alpha:
            break
        current.remove(worst)
    return current


def require_response(df: pd.DataFrame, response: str, where: str = "data") -> None:
    """Every row of ``df`` has a finite ``response``; else one line naming the runs and the fix."""
    vals = pd.to_numeric(df[response], errors="coerce")
    bad = vals.isna() | ~np.isfinite(vals.astype(float))
    if not bad.any():
        return
    if "run" in df.columns:
        spec = ",".join(contiguous_ranges(df.loc[bad, "run"]))
        raise InputError(f"{where}: no {response} for run(s) {spec.replace(',', ', ')}: leave them out with "
                         f"--exclude {spec}")
    i = int(np.flatnonzero(bad.to_numpy())[0])
    raise InputError(f"{where}: row {i + 1}, column '{response}' is not a finite number")


def select_runs(df: pd.DataFrame, exclude: Sequence[int] = ()) -> pd.DataFrame:
    """``df`` without the runs whose 'run' id is in ``exclude`` (unknown ids are an error)."""
    exclude = [int(r) for r in exclude]
    if not exclude:
        return df.reset_index(drop=True)
    if "run" not in df.columns:
        raise InputError("data: cannot exclude runs: no 'run' column")
    runs = set(pd.to_numeric(df["run"], errors="coerce").dropna().astype(int))
    unknown = [r for r in exclude if r not in runs]
    if unknown:
        raise InputError(f"exclude: unknown run id(s) {unknown} (runs present: {min(runs)}..{max(runs)})")
    return df[~df["run"].astype(int).isin(exclude)].reset_index(drop=True)


def fit_quadratic(df: pd.DataFrame, factors: list[str] | None = None, response: str = "phi",
                  alpha: float = 0.1, hierarchical: bool = False, exclude: Sequence[int] = (),
                  keep: Sequence[str] = ()) -> Fit:
    """Full quadratic in ``factors`` (default: the x\\d+ columns), backward-eliminated at ``alpha``."""
    factors = factors if factors is not None else factor_columns(df)
    if not factors:
        raise InputError(f"data: no coded factor columns x1..xk (columns: {', '.join(map(str, df.columns))})")
    sub = select_runs(df, exclude)
    terms = backward_eliminate(sub, quadratic_terms(factors), response, alpha, hierarchical, keep)
    return fit_terms(sub, terms, response, factors=factors, excluded=sorted(int(r) for r in exclude))


def most_significant_factors(fit: Fit, n: int = 2) -> list[str]:
    """Factors ranked by the largest |t| of any model term containing them."""
    t = fit.tvalues()
    score = {f: max([abs(v) for k, v in t.items() if k != "Intercept" and f in term_factors(k)] or [0.0])
             for f in fit.factors}
    return sorted(fit.factors, key=lambda f: -score[f])[:n]


def matrix_form(fit: Fit) -> tuple[float, np.ndarray, np.ndarray]:
    """(b0, b, B) with Phi = b0 + X'b + X'BX; B symmetric, interaction coefficients halved."""
    k = len(fit.factors)
    idx = {f: i for i, f in enumerate(fit.factors)}
    b = np.zeros(k)
    B = np.zeros((k, k))
    for t, c in fit.terms.items():
        if t == "Intercept":
            continue
        if t in idx:
            b[idx[t]] = c
        elif t.endswith("^2") and t[:-2] in idx:
            B[idx[t[:-2]], idx[t[:-2]]] = c
        elif t.count(":") == 1 and all(p in idx for p in t.split(":")):
            i, j = (idx[p] for p in t.split(":"))
            B[i, j] += c / 2.0
            B[j, i] += c / 2.0
        else:
            raise ValueError(f"term '{t}' is not part of a quadratic in {fit.factors}")
    return float(fit.terms.get("Intercept", 0.0)), b, B


def read_runs_csv(path: str, response: str = "phi", missing_response: bool = False) -> pd.DataFrame:
    """Read a runs CSV (columns run?, x1..xk, response); checks the columns are numeric.

    ``missing_response``: rows may lack the response (NaN: runs that failed or never ran, as in a
    collected results.csv); check the rows kept with :func:`require_response`."""
    import os
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        df = pd.read_csv(path, comment="#", skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a readable CSV ({str(exc).splitlines()[0]})") from None
    df.columns = [str(c).strip() for c in df.columns]
    facs = factor_columns(df)
    if not facs:
        raise InputError(f"{path}: no coded factor columns x1..xk (columns: {', '.join(df.columns)})")
    if response not in df.columns:
        raise InputError(f"{path}: missing response column '{response}' (columns: {', '.join(df.columns)})")
    cols = facs + [response] + (["run"] if "run" in df.columns else [])
    for c in cols:
        vals = pd.to_numeric(df[c], errors="coerce")
        bad = vals.isna() | ~np.isfinite(vals.astype(float))
        if c == response and missing_response:
            bad &= df[c].notna() & (df[c].astype(str).str.strip().str.lower() != "nan")
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(f"{path}: row {i + 1}, column '{c}': {str(df[c].iloc[i])!r} is not a finite number")
        df[c] = vals.astype(float)
    if "run" in df.columns:
        if (df["run"] != df["run"].round()).any():
            raise InputError(f"{path}: column 'run' must hold integer run ids")
        df["run"] = df["run"].astype(int)
        dup = df["run"][df["run"].duplicated()]
        if len(dup):
            raise InputError(f"{path}: column 'run': duplicate run id {int(dup.iloc[0])}")
    return df


def parse_terms(text: str | None) -> list[str] | None:
    """'x1,x2,x1^2,x1:x2' -> list of term names (None when not given)."""
    if not text:
        return None
    return [t for t in text.replace(" ", "").split(",") if t]


def fit_csv(data: str, response: str = "phi", exclude: str | None = None, alpha: float = 0.1,
            hierarchical: bool = False, terms: str | None = None, eliminate: bool = True) -> tuple[Fit, pd.DataFrame]:
    """Read a runs CSV and fit it (``python3 -m analysis fit``): the runs ``exclude`` names ('21', '1,2,21', '*'
    for the inconsistent ones) left out, from ``terms`` (default the full quadratic) by backward elimination at
    ``alpha`` unless not ``eliminate``; (fit, the whole table)."""
    from analysis.stats.intervals import parse_runs
    if not 0 < alpha < 1:
        raise InputError(f"--alpha {alpha!r}: must be in (0, 1)")
    df = read_runs_csv(data, response, missing_response=True)
    excluded = parse_runs(exclude, df)
    sub = select_runs(df, excluded)
    require_response(sub, response, data)
    factors = factor_columns(df)
    start = parse_terms(terms) or quadratic_terms(factors)
    try:
        kept = backward_eliminate(sub, start, response, alpha, hierarchical) if eliminate else start
        fit = fit_terms(sub, kept, response, factors=factors, excluded=excluded)
    except InputError as exc:
        raise InputError(f"{data}: {exc} [{len(sub)} runs used]") from None
    return fit, df


def fit_text(fit: Fit) -> str:
    """The fit as ``python3 -m analysis fit`` prints it: the terms with coefficients and p, then the errors."""
    lines = [f"{fit.response} ~ {len(fit.terms) - 1} terms, n = {fit.n} runs"
             + (f" (excluded {','.join(map(str, fit.excluded))})" if fit.excluded else ""),
             f"{'term':<10} {'coef':>10} {'p':>10}"]
    lines += [f"{t:<10} {c:>10.4f} {fit.pvalues[t]:>10.3g}" for t, c in fit.terms.items()]
    lof = "-" if fit.lack_of_fit_p is None else f"{fit.lack_of_fit_p:.3g}"
    lines.append(f"R2 {fit.r2:.4f}  adj R2 {fit.r2_adj:.4f}  pred R2 {fit.r2_pred:.4f}  lack-of-fit p {lof}")
    lines.append(f"RMSE {fit.rmse:.3f}  LOO RMSE {fit.loo_rmse:.3f}  max |resid| {fit.max_abs:.3f}")
    return "\n".join(lines)
