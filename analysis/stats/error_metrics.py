"""Deviation of a simulated angle of repose from the experiment (paper Table 2, column sigma).

Angles in degrees. ``sigma_pct = (phi_exp - phi) / phi_exp * 100``: positive when
the simulation is below the experiment.
"""
from __future__ import annotations

from typing import Any

import numpy as np

# Half a unit in the last printed digit of Table 2 (phi to 0.01 deg, sigma to 0.01 %)
PHI_PRINT_HALF_UNIT = 0.005
SIGMA_PRINT_HALF_UNIT = 0.005


def sigma_pct(phi: Any, phi_exp: float) -> np.ndarray | float:
    """Relative deviation in percent of ``phi`` [deg] from ``phi_exp`` [deg]."""
    if not phi_exp > 0:
        raise ValueError(f"phi_exp must be > 0 deg, got {phi_exp!r}")
    out = (phi_exp - np.asarray(phi, float)) / phi_exp * 100.0
    return float(out) if np.ndim(out) == 0 else out


def rounding_tolerance(phi_exp: float) -> float:
    """Largest |sigma| difference explained by Table 2's printed rounding of phi and sigma [%]."""
    return 100.0 * PHI_PRINT_HALF_UNIT / phi_exp + SIGMA_PRINT_HALF_UNIT

