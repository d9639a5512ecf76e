"""A drum run's phase rules and verdict from its samples (pure; analysis.model.run_record applies them for the
YADE drum, yade_scripts/drum_run.py, and the LIGGGHTS driver, analysis/crosscheck/runner.py).

A sample row is what analysis.model.run_record.measure_sample records at each sample interval: ``phase`` (settle, spinup,
measure), ``angle_deg`` and ``com_angle_deg`` (signed, deg; NaN where the surface could not be read) and
``wall_rotation_ratio`` (the wall layer's angular speed over the drum's). Only the measuring phase counts.
Angles are reported as magnitudes [deg]; the standard error is analysis.model.steady_state's.
"""
from __future__ import annotations

import numpy as np

from analysis.model.steady_state import is_steady, standard_error

ANGLE_METHOD = "free-surface line fit, central 60 % of chord"
COM_METHOD = "bed centre of mass about the axis, from the downward vertical"
READABLE_SHARE = 0.8      # below this share of readable samples the run is flagged
TIME_TOL_S = 1e-9         # a phase time within this of a preset limit counts as having reached it


# --------------------------------------------------------------------------- when a phase ends
def phase_angles(rows: list[dict], phase: str) -> list[float]:
    """The signed free-surface angles [deg] of ``phase``'s samples so far, in order (NaN where unreadable)."""
    return [r.get("angle_deg", np.nan) for r in rows if r["phase"] == phase]


def settle_energy_limit(clump_mass: float, n_particles: int, settings: dict) -> float:
    """Translational kinetic energy [J] below which the bed counts as settled: 1/2 m settle_speed^2 per clump."""
    return 0.5 * clump_mass * settings["settle_speed"] ** 2 * n_particles


def settle_verdict(t: float, kinetic_energy: float, limit_j: float, settings: dict) -> str | None:
    """After a settle sample at simulated time ``t`` [s] (the drum at rest since t = 0): 'settled' (from
    settle_min_time on, kinetic energy below ``limit_j``), 'unsettled' (settle_max_time reached: flag it) or
    None (go on)."""
    if t >= settings["settle_min_time"] - TIME_TOL_S and kinetic_energy < limit_j:
        return "settled"
    if t >= settings["settle_max_time"] - TIME_TOL_S:
        return "unsettled"
    return None


def steady_verdict(angles: list[float], t_in_phase: float, settings: dict) -> str | None:
    """After a spin-up sample, ``t_in_phase`` [s] into the rotation, with that phase's angles so far [deg]:
    'steady' (from spinup_min_time on, the last two steady_window windows agree: steady_state.is_steady),
    'not steady' (spinup_max_time reached: flag it) or None (go on)."""
    win = max(2, int(round(settings["steady_window"] / settings["sample_interval"])))
    if t_in_phase >= settings["spinup_min_time"] - TIME_TOL_S and len(angles) >= 2 * win:
        if is_steady(angles[-2 * win:-win], angles[-win:], settings["steady_tol_deg"]):
            return "steady"
    if t_in_phase >= settings["spinup_max_time"] - TIME_TOL_S:
        return "not steady"
    return None


def measure_done(angles, t_in_phase: float, settings: dict) -> bool:
    """After a measuring sample, ``t_in_phase`` [s] into the phase: done from measure_min_time on once the
    standard error of the angles [deg] is <= target_se_deg, and at measure_max_time whatever it is."""
    if t_in_phase < settings["measure_min_time"] - TIME_TOL_S:
        return False
    return standard_error(np.asarray(angles, dtype=float)) <= settings["target_se_deg"] \
        or t_in_phase >= settings["measure_max_time"] - TIME_TOL_S


# --------------------------------------------------------------------------- the run's verdict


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
