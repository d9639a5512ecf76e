"""Candidate effects a quadratic response surface cannot hold: one regressor per candidate.

Each kind builds the regressors to add, one at a time, to the fitted quadratic; the
search in :mod:`analysis.stats.diagnosis` tests them (added-variable t) and calibrates the
scan. Coded factor units; the response in degrees.

Kinds and families:
- ``cubic``      xi^3 for each factor (tested with xi in the model, as xi^3 is partly xi).
- ``threshold``  hinges max(0, c - xi), max(0, xi - c) at the interior design levels c of xi,
                 and steps 1[xi < m] at the midpoints m between consecutive levels.
- ``run_order``  linear drift in the run order, and steps after each run position
                 (at least 3 runs each side).
- ``outlier``    a dummy for one run (its t is the externally studentized residual).
- ``interaction`` three-factor products xi*xj*xk (often aliased with a model term).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

KIND_ORDER = ("cubic", "threshold", "run_order", "outlier", "interaction")


@dataclass
class Candidate:
    """One regressor to add to the model; ``extra`` are model terms forced in alongside."""
    kind: str
    name: str
    factors: list[str]
    values: np.ndarray = field(repr=False)
    level: float | None = None
    runs: list[int] = field(default_factory=list)
    extra: tuple[str, ...] = ()
    detail: str = ""

    @property
    def support(self) -> int:
        """Runs where the regressor differs from its most common value."""
        v = np.round(self.values, 9)
        vals, counts = np.unique(v, return_counts=True)
        return int(len(v) - counts.max())


def _level_tag(x: float) -> str:
    """A coded level as a name part: +0.5 -> 'p0_5', -1.2 -> 'm1_2'."""
    return f"{x:+.3g}".replace("+", "p").replace("-", "m").replace(".", "_")


def levels(x: np.ndarray) -> np.ndarray:
    """Distinct coded levels of a factor column, ascending (rounded to 1e-6)."""
    return np.unique(np.round(np.asarray(x, float), 6))


def cubic_candidates(df: pd.DataFrame, factors: list[str], model_terms: list[str]) -> list[Candidate]:
    """xi^3 per factor (needs >= 4 levels); xi is forced into the model if it was eliminated."""
    out = []
    for f in factors:
        x = df[f].to_numpy(float)
        if len(levels(x)) < 4:
            continue
        extra = () if f in model_terms else (f,)
        out.append(Candidate("cubic", f"{f}^3", [f], x ** 3, extra=extra,
                             detail=f"third-order term {f}^3 beyond the quadratic"))
    return out


def threshold_candidates(df: pd.DataFrame, factors: list[str]) -> list[Candidate]:
    """Hinges at interior levels (both sides) and steps at midpoints, per factor."""
    out = []
    for f in factors:
        x = df[f].to_numpy(float)
        lv = levels(x)
        if len(lv) < 3:
            continue
        for c in lv[1:-1]:
            out.append(Candidate("threshold", f"hinge_below_{f}_{_level_tag(c)}", [f], np.maximum(0.0, c - x),
                                 level=float(c), detail=f"hinge max(0, {c:.4g} - {f}): slope change below {f} = {c:.4g}"))
            out.append(Candidate("threshold", f"hinge_above_{f}_{_level_tag(c)}", [f], np.maximum(0.0, x - c),
                                 level=float(c), detail=f"hinge max(0, {f} - {c:.4g}): slope change above {f} = {c:.4g}"))
        for a, b in zip(lv[:-1], lv[1:]):
            m = 0.5 * (a + b)
            out.append(Candidate("threshold", f"step_below_{f}_{_level_tag(m)}", [f], (x < m).astype(float),
                                 level=float(m), detail=f"step: a shift for {f} < {m:.4g} (regime change)"))
    return out


def run_order_candidates(order: np.ndarray, min_side: int = 3) -> list[Candidate]:
    """Linear drift in ``order`` and a step after each position with >= ``min_side`` runs each side."""
    o = np.asarray(order, float)
    n = len(o)
    out = [Candidate("run_order", "order_linear", [], (o - o.mean()) / max(n - 1, 1),
                     detail="linear drift with run order")]
    ranks = np.argsort(np.argsort(o)) + 1
    for tau in range(min_side, n - min_side + 1):
        out.append(Candidate("run_order", f"order_step_after_{tau}", [], (ranks > tau).astype(float),
                             level=float(tau), detail=f"step in the response after the {tau}th run"))
    return out


def outlier_candidates(run_ids: np.ndarray) -> list[Candidate]:
    """A dummy regressor per run: its t is the run's externally studentized residual."""
    ids = np.asarray(run_ids, int)
    return [Candidate("outlier", f"outlier_run_{r}", [], (ids == r).astype(float), runs=[int(r)],
                      detail=f"run {r} does not belong to the model (mean shift)") for r in ids]


def interaction_candidates(df: pd.DataFrame, factors: list[str]) -> list[Candidate]:
    """Three-factor interactions xi:xj:xk (names understood by model_matrix)."""
    out = []
    for a, b, c in itertools.combinations(factors, 3):
        v = df[a].to_numpy(float) * df[b].to_numpy(float) * df[c].to_numpy(float)
        out.append(Candidate("interaction", f"{a}:{b}:{c}", [a, b, c], v,
                             detail=f"three-factor interaction {a}:{b}:{c}"))
    return out


def all_candidates(df: pd.DataFrame, factors: list[str], model_terms: list[str],
                   order: np.ndarray, run_ids: np.ndarray) -> list[Candidate]:
    """Every candidate of every kind, in KIND_ORDER."""
    return (cubic_candidates(df, factors, model_terms) + threshold_candidates(df, factors)
            + run_order_candidates(order) + outlier_candidates(run_ids)
            + interaction_candidates(df, factors))
