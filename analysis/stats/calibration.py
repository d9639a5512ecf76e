"""Invert a fitted response surface at the experimental angle.

Finds coded parameter sets inside the design region (box |x_i| <= alpha, or the
cube |x_i| <= 1) whose predicted angle equals ``target`` [deg]: the ones
closest to the design centre (local minima of |x| subject to prediction =
target, from many starts) and a spread of points on the target level set
(each random start projected onto it). Ranked by distance to centre and by
the width of the prediction interval from the OLS covariance.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd
from scipy.optimize import minimize

from analysis.errors import InputError
from analysis.stats.response_surface import Fit, model_matrix


def prediction_interval(fit: Fit, df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Columns pred, pi_low, pi_high, pi_width [deg] for new observations at the rows of ``df``."""
    X = model_matrix(df, fit.term_names)
    sf = fit.results.get_prediction(X.to_numpy(float)).summary_frame(alpha=1.0 - level)
    return pd.DataFrame({"pred": sf["mean"].to_numpy(), "pi_low": sf["obs_ci_lower"].to_numpy(),
                         "pi_high": sf["obs_ci_upper"].to_numpy(),
                         "pi_width": (sf["obs_ci_upper"] - sf["obs_ci_lower"]).to_numpy()}, index=df.index)


def region_bound(fit: Fit, region: str | float) -> float:
    """Half-width of the search box in coded units: 'alpha' (largest |coded| in the data), 'cube' (1)."""
    if region == "cube":
        return 1.0
    if region == "alpha":
        return float(np.abs(fit.data[fit.factors].to_numpy(float)).max())
    try:
        b = float(region)
    except (TypeError, ValueError):
        raise InputError(f"calibrate region {region!r}: expected 'alpha', 'cube' or a number") from None
    if not b > 0:
        raise InputError(f"calibrate region {region!r}: must be > 0")
    return b


@dataclass
class Calibration:
    """Candidates (coded x.., pred, distance, PI) and a check of chosen runs."""
    target: float
    bound: float
    level: float
    nearest: pd.DataFrame      # local minima of |x| on the level set, by distance
    level_set: pd.DataFrame    # projections of random starts, sorted by distance
    narrowest: pd.DataFrame    # level_set sorted by prediction-interval width
    checks: pd.DataFrame       # given runs: observed, pred, PI
    reachable: bool


def polynomial(fit: Fit) -> tuple:
    """Fast f(x) and grad f(x) of the fitted polynomial in the coded factors (x a 1-D array)."""
    idx = {f: i for i, f in enumerate(fit.factors)}
    mono: list[tuple[float, list[tuple[int, int]]]] = []
    for term, coef in fit.terms.items():
        if term == "Intercept":
            mono.append((coef, []))
            continue
        parts = []
        for part in term.split(":"):
            base, _, pw = part.partition("^")
            if base not in idx or (pw and not pw.isdigit()):
                raise InputError(f"calibrate: term '{term}' is not a polynomial in {fit.factors}")
            parts.append((idx[base], int(pw or 1)))
        mono.append((coef, parts))

    k = len(fit.factors)
    coef = np.array([c for c, _ in mono])
    P = np.zeros((len(mono), k))
    for m, (_, parts) in enumerate(mono):
        for i, p in parts:
            P[m, i] += p

    def f(x: np.ndarray) -> float:
        return float(coef @ np.prod(np.asarray(x, float)[None, :] ** P, axis=1))

    def grad(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, float)
        g = np.zeros(k)
        for i in range(k):
            Pi = P.copy()
            Pi[:, i] = np.maximum(P[:, i] - 1, 0)
            g[i] = float((coef * P[:, i]) @ np.prod(x[None, :] ** Pi, axis=1))
        return g

    return f, grad


def _solve(poly: tuple, x0: np.ndarray, anchor: np.ndarray, target: float, bound: float) -> np.ndarray | None:
    f, grad = poly
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = minimize(lambda x: float(np.sum((x - anchor) ** 2)), x0, jac=lambda x: 2 * (x - anchor),
                       method="SLSQP", bounds=[(-bound, bound)] * len(x0),
                       constraints=[{"type": "eq", "fun": lambda x: f(x) - target, "jac": grad}],
                       options={"maxiter": 100, "ftol": 1e-10})
    x = np.clip(res.x, -bound, bound)
    return x if abs(f(x) - target) < 1e-6 else None


def _frame(fit: Fit, pts: list[np.ndarray], level: float, study=None) -> pd.DataFrame:
    if not pts:
        return pd.DataFrame(columns=fit.factors + ["distance", "pred", "pi_low", "pi_high", "pi_width"])
    df = pd.DataFrame(np.round(np.array(pts), 4), columns=fit.factors).drop_duplicates().reset_index(drop=True)
    df["distance"] = np.sqrt((df[fit.factors] ** 2).sum(axis=1))
    df = pd.concat([df, prediction_interval(fit, df, level)], axis=1)
    if study is not None:
        df = study.to_physical(df)
    return df


def calibrate(fit: Fit, target: float, region: str | float = "alpha", n_starts: int = 100,
              seed: int = 0, level: float = 0.95, check_runs: Sequence[int] = (),
              study=None) -> Calibration:
    """Parameter sets predicted to give ``target`` deg (the study's experiment) inside the region, and the surface
    at the runs ``check_runs`` (e.g. the study's [paper] best_runs); see module doc."""
    bound = region_bound(fit, region)
    rng = np.random.default_rng(seed)
    k = len(fit.factors)
    starts = rng.uniform(-bound, bound, size=(n_starts, k))
    zero = np.zeros(k)
    poly = polynomial(fit)
    nearest = [x for x in (_solve(poly, s, zero, target, bound) for s in starts[: max(20, n_starts // 5)])
               if x is not None]
    level_pts = [x for x in (_solve(poly, s, s, target, bound) for s in starts) if x is not None]
    near = _frame(fit, nearest, level, study)
    if len(near):  # merge local minima found more than once (to 1e-3 coded)
        near = near.loc[~np.round(near[fit.factors], 3).duplicated()].sort_values("distance").reset_index(drop=True)
    ls = _frame(fit, level_pts, level, study).sort_values("distance").reset_index(drop=True)
    narrow = ls.sort_values("pi_width").reset_index(drop=True)
    checks = pd.DataFrame()
    data = fit.data
    if check_runs and "run" in data.columns:
        rows = data[data["run"].isin(list(check_runs))].reset_index(drop=True)
        if len(rows):
            checks = pd.concat([rows[["run"] + fit.factors + [fit.response]],
                                prediction_interval(fit, rows, level)], axis=1)
            checks["target_in_pi"] = (checks.pi_low <= target) & (target <= checks.pi_high)
    return Calibration(target, bound, level, near, ls, narrow, checks, bool(len(ls)))


def summary_text(cal: Calibration, top: int = 5, names: dict[str, str] | None = None) -> str:
    """Human-readable summary: nearest solutions, narrowest PIs, checks."""
    lines = [f"target {cal.target:g} deg, search box |x_i| <= {cal.bound:.3f} (coded), "
             f"{int(cal.level * 100)} % prediction intervals"]
    if not cal.reachable:
        return lines[0] + "\nno parameter set in the region is predicted to reach the target"
    facs = [c for c in cal.level_set.columns if c.startswith("x") and c[1:].isdigit()]
    phys = [names[f] for f in facs] if names else []

    def block(title: str, df: pd.DataFrame) -> None:
        lines.append(title)
        cols = facs + ["distance", "pred", "pi_low", "pi_high", "pi_width"] + [p for p in phys if p in df.columns]
        lines.append(df[cols].head(top).to_string(index=False, float_format=lambda v: f"{v:.4g}"))

    block("closest to the design centre (local minima of |x| with prediction = target):", cal.nearest)
    block(f"narrowest prediction interval among {len(cal.level_set)} level-set points:", cal.narrowest)
    if len(cal.checks):
        lines.append("check runs (observed vs surface):")
        lines.append(cal.checks.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    return "\n".join(lines)


def refine(fit: Fit, x: Sequence[float], measured_deg: float, target: float, bound: float,
           level: float = 0.95, study=None) -> pd.DataFrame:
    """One correction step from a confirmed set (coded ``x``) whose runs measured ``measured_deg`` [deg]: take
    the surface's local slope as right and its level as off by (measured - surface at x), and step along the
    gradient g to the point where the shifted surface reaches ``target``: x' = x - (measured - target) g / |g|^2,
    clipped to |x_i| <= ``bound``. The one-row frame of ``calibrate``'s tables (coded, physical with ``study``,
    distance, the surface's own pred and PI at x') plus ``expected`` = pred + measured - f(x) [deg] and
    ``offset`` = measured - f(x). InputError where the surface is flat at x."""
    f, grad = polynomial(fit)
    x = np.asarray(x, float)
    g = grad(x)
    gg = float(g @ g)
    if not np.isfinite(gg) or gg < 1e-12:
        raise InputError("refine: the surface is flat at the set (no gradient to step along)")
    x_new = np.clip(x - (float(measured_deg) - float(target)) * g / gg, -bound, bound)
    out = _frame(fit, [x_new], level, study)
    offset = float(measured_deg) - f(x)
    out["offset"] = offset
    out["expected"] = out["pred"] + offset
    return out


def calibrate_csv(data: str, target: float | None = None, region: str | float = "alpha", n_starts: int = 100, seed: int = 0,
                  check_runs: str | None = None, study_dir: str | None = None, response: str = "phi",
                  exclude: str | None = None, alpha: float = 0.1, hierarchical: bool = False,
                  json_path: str | None = None) -> str:
    """``python3 -m analysis calibrate --data CSV``: fit the CSV (response_surface.fit_csv), invert the surface
    for ``target``, checked at the runs ``check_runs`` names that the data holds; physical values from the study
    (``study_dir``, default the CSV's folder when it holds a study.toml). Writes the candidates to ``json_path``
    (None: not written); the text to print."""
    import json
    import os

    from analysis.stats.intervals import parse_runs
    from analysis.stats.response_surface import fit_csv
    from analysis.study.definition import load_study
    if n_starts < 1:
        raise InputError(f"--starts {n_starts}: must be >= 1")
    fit, df = fit_csv(data, response, exclude, alpha, hierarchical)
    where = study_dir or os.path.dirname(os.path.abspath(data))
    study = load_study(where) if study_dir or os.path.isfile(os.path.join(where, "study.toml")) else None
    region_bound(fit, region)      # a bad region is said first, whatever else is missing
    if target is None:             # the study's experiment, never a number of the code's
        if study is None:
            raise InputError("calibrate --data: give --target DEG (no study.toml beside the CSV to take it from)")
        target = float(study.experiment["dynamic_angle_deg"])
    if check_runs is None:         # the study's [paper] best runs (none without a paper)
        check_runs = ",".join(map(str, study.paper["best_runs"])) if study is not None else ""
    checks = [r for r in parse_runs(check_runs, df, "--check-runs") if r in set(df["run"])] \
        if "run" in df.columns and check_runs else []
    cal = calibrate(fit, target, region, n_starts, seed, check_runs=checks, study=study)
    names = {f.key: f.name for f in study.factors} if study else None
    if json_path:
        out = {"target": cal.target, "bound": cal.bound, "level": cal.level, "reachable": cal.reachable,
               "fit": fit.to_dict(), "nearest": cal.nearest.to_dict("records"),
               "narrowest": cal.narrowest.head(20).to_dict("records"),
               "checks": cal.checks.to_dict("records")}
        with open(json_path, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, default=lambda o: o.item() if hasattr(o, "item") else str(o))
    return f"surface: {len(fit.terms) - 1} terms, n = {fit.n}, R2 = {fit.r2:.3f}\n" + summary_text(cal, names=names)
