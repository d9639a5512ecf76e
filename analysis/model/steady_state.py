"""Steady-state detection and the standard error of an autocorrelated time series (angles in deg)."""
from __future__ import annotations

import math

import numpy as np


def standard_error(x) -> float:
    """Standard error of the mean of a correlated series [same unit as x].

    Uses the lag-1 autocorrelation rho (AR(1) model): n_eff = n (1 - rho) / (1 + rho), clipped
    to [1, n]. Returns inf for fewer than 3 finite values.
    """
    a = np.asarray(x, dtype=float)
    a = a[np.isfinite(a)]
    n = len(a)
    if n < 3:
        return math.inf
    d = a - a.mean()
    var = float(np.dot(d, d) / (n - 1))
    if var == 0.0:
        return 0.0
    rho = float(np.dot(d[:-1], d[1:]) / np.dot(d, d))
    rho = min(max(rho, 0.0), 0.99)
    n_eff = min(max(n * (1 - rho) / (1 + rho), 1.0), float(n))
    return math.sqrt(var / n_eff)


def is_steady(previous, last, tol_deg: float) -> bool:
    """Steady when the means of two consecutive windows differ by less than
    max(tol_deg, 2 * combined standard error) and neither window has a significant trend
    (the fitted slope across both windows times their duration stays below tol_deg)."""
    a = np.asarray(previous, dtype=float)
    b = np.asarray(last, dtype=float)
    a, b = np.abs(a[np.isfinite(a)]), np.abs(b[np.isfinite(b)])
    if len(a) < 2 or len(b) < 2:
        return False
    se = math.hypot(standard_error(a) if len(a) > 2 else np.std(a), standard_error(b) if len(b) > 2 else np.std(b))
    if abs(a.mean() - b.mean()) > max(tol_deg, 2 * se):
        return False
    both = np.concatenate([a, b])
    slope = np.polyfit(np.arange(len(both)), both, 1)[0]
    return abs(slope * len(both)) <= max(tol_deg, 2 * se)
