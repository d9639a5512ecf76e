"""A drum run's verdict from its samples (pure; the drum calls these at the end of a run inside YADE).

A sample row is what yade_scripts/drum_run.py records at each sample interval: ``phase`` (settle, spinup,
measure), ``angle_deg`` and ``com_angle_deg`` (signed, deg; NaN where the surface could not be read) and
``wall_rotation_ratio`` (the wall layer's angular speed over the drum's). Only the measuring phase counts.
Angles are reported as magnitudes [deg]; the standard error is analysis.model.steady_state's.
"""
from __future__ import annotations

import numpy as np

from analysis.model.steady_state import standard_error

ANGLE_METHOD = "free-surface line fit, central 60 % of chord"
COM_METHOD = "bed centre of mass about the axis, from the downward vertical"
READABLE_SHARE = 0.8      # below this share of readable samples the run is flagged


def measuring_rows(rows: list[dict]) -> list[dict]:
    """The samples of the measuring phase, in order."""
    return [r for r in rows if r["phase"] == "measure"]


def wall_rotation_ratio(rows: list[dict]) -> float:
    """Mean wall-layer rotation over the drum's in the measuring phase (NaN without measuring samples)."""
    meas = measuring_rows(rows)
    return float(np.nanmean([r["wall_rotation_ratio"] for r in meas])) if meas else float("nan")


def angle_statistics(rows: list[dict]) -> tuple[dict, dict]:
    """(free-surface angle, centre-of-mass angle) of the measuring phase: mean, sd (ddof 1) and, for the
    free surface, the standard error and the number of readable samples; None where there are too few."""
    meas = measuring_rows(rows)
    ang = np.array([r.get("angle_deg", np.nan) for r in meas], dtype=float)
    com = np.array([r.get("com_angle_deg", np.nan) for r in meas], dtype=float)
    fin = ang[np.isfinite(ang)]
    angle = {"mean_deg": float(np.mean(np.abs(fin))) if len(fin) else None,
             "std_deg": float(np.std(np.abs(fin), ddof=1)) if len(fin) > 1 else None,
             "se_deg": standard_error(np.abs(fin)) if len(fin) > 1 else None,
             "n_samples": int(len(fin)), "method": ANGLE_METHOD}
    com_angle = {"mean_deg": float(np.nanmean(np.abs(com))) if len(com) else None,
                 "std_deg": float(np.nanstd(np.abs(com), ddof=1)) if len(com) > 1 else None,
                 "method": COM_METHOD}
    return angle, com_angle


def run_flags(rows: list[dict], flags: list[str], slip_ratio: float) -> list[str]:
    """The run's flags: those raised while it ran, then a slipping bed (wall-layer rotation below
    ``slip_ratio`` of the drum's) and a surface unreadable in more than 20 % of the measuring samples."""
    meas = measuring_rows(rows)
    out = list(flags)
    if not meas:
        return out
    ratio = wall_rotation_ratio(rows)
    if ratio < slip_ratio:
        out.append(f"bed slips on the wall: wall-layer rotation {ratio:.2f} of the drum's")
    ang = np.array([r.get("angle_deg", np.nan) for r in meas], dtype=float)
    if np.isfinite(ang).sum() < READABLE_SHARE * len(ang):
        out.append("free surface unreadable in more than 20 % of samples")
    return out


def run_status(failure: str | None, flags: list[str]) -> str:
    """failed (a failure was recorded), inconsistent (flags, like the paper's * runs) or ok."""
    return "failed" if failure else ("inconsistent" if flags else "ok")
