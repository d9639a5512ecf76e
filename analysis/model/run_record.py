"""What a drum run records, whichever code stepped it: one sample's row, how a phase ends, the summary's
measured part, and the finished folder (frames, flow, checksums, publish).

The YADE drum (yade_scripts/drum_run.py) and the LIGGGHTS driver (analysis/crosscheck/runner.py) read their
particles in their own way and pass the clump and sphere arrays here, so that both measure by the same
rules and write the same summary fields (schema drum-run-summary/1, analysis.study.run_files). SI units;
angles in deg. The phase rules and the run's verdict are analysis.model.run_stats's.
"""
from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

from analysis.errors import InputError
from analysis.model import angle as angle_mod
from analysis.model import run_stats
from analysis.model.flow_field import Particle, flow_summary
from analysis.study import frames as frames_mod
from analysis.study import run_files

WALL_LAYER_RADII = 2.5    # the wall layer: clump centres within this many sphere radii of the wall


@dataclass(frozen=True)
class Drum:
    """The drum and its clumps as a sample reads them."""
    radius: float           # inner radius [m]
    length: float           # [m]
    sphere_radius: float    # the smallest member sphere's radius [m]: the unit of overlaps and margins
    clump_mass: float       # [kg]
    omega: float            # the drum's angular speed once it turns [rad/s]


@dataclass
class Sample:
    """One sample: its ``row`` (timeseries.csv), the ``failures`` it found (reasons, without the time) and the
    ``flags`` it raised; ``finite`` False when the positions or velocities were not (the row then holds only
    time, phase and iter); ``surface`` the free-surface fit and ``spheres`` (centres, radii) it was made on."""
    row: dict
    failures: list[str] = field(default_factory=list)
    flags: list[str] = field(default_factory=list)
    finite: bool = True
    surface: dict | None = None
    spheres: tuple[np.ndarray, np.ndarray] | None = None


def measure_sample(drum: Drum, settings: dict, phase: str, t: float, step: int, pos: np.ndarray,
                   vel: np.ndarray, spheres: Callable[[], tuple[np.ndarray, np.ndarray]],
                   overlap: Callable[[], float]) -> Sample:
    """The sample at simulated time ``t`` [s], iteration ``step``, of ``phase``, from the clumps' centres
    ``pos`` and velocities ``vel`` (n, 3) and, called only when needed, ``spheres()`` (the member spheres'
    centres and radii, for the angles; not in the settle phase) and ``overlap()`` (the largest overlap over
    ``drum.sphere_radius``). The failures are the preset's limits: particles outside the drum, a kinetic-
    energy blow-up (mean speed above max_speed), an overlap above max_overlap_fraction."""
    s = Sample({"time": t, "phase": phase, "iter": int(step)})
    row, r = s.row, drum.sphere_radius
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        s.failures.append("non-finite positions or velocities")
        s.finite = False
        return s
    rho_ax = np.hypot(pos[:, 0], pos[:, 2])
    out = (rho_ax > drum.radius + 0.5 * r) | (np.abs(pos[:, 1]) > 0.5 * drum.length + 0.5 * r)
    ke = 0.5 * drum.clump_mass * float(np.sum(vel ** 2))      # translational kinetic energy of the clumps [J]
    row.update(kinetic_energy=ke, n_outside=int(out.sum()))
    if out.any():
        s.failures.append(f"{int(out.sum())} particles left the drum")
    if ke / len(pos) > 0.5 * drum.clump_mass * settings["max_speed"] ** 2:
        s.failures.append(f"kinetic energy blow-up (mean speed above {settings['max_speed']} m/s)")
    # bed rotation: angular speed about +y of the clumps near the wall, against the drum's
    near_wall = rho_ax > drum.radius - WALL_LAYER_RADII * r
    w = (vel[:, 0] * pos[:, 2] - vel[:, 2] * pos[:, 0]) / np.maximum(rho_ax ** 2, 1e-12)
    row["wall_rotation_ratio"] = (float(np.mean(w[near_wall]) / drum.omega) if near_wall.any() and drum.omega
                                  else float("nan"))
    if phase != "settle":
        pts, rad = spheres()
        try:
            fs = angle_mod.free_surface_angle(pts, rad, drum.radius, axis="y")
            cm = angle_mod.com_angle(pts, rad, axis="y")
            row.update(angle_deg=fs["angle_signed_deg"], com_angle_deg=cm["com_signed_deg"],
                       surface_rms_m=fs["residual_rms_m"])
            s.surface, s.spheres = fs, (pts, rad)
        except Exception as exc:  # a bed the method cannot read is a result, not a crash
            row.update(angle_deg=float("nan"), com_angle_deg=float("nan"))
            s.flags.append(f"angle not measurable at t={t:.2f}: {exc}")
    row["max_overlap_frac"] = overlap()
    if row["max_overlap_frac"] > settings["max_overlap_fraction"]:
        s.failures.append(f"overlap {row['max_overlap_frac']:.2f} r exceeds {settings['max_overlap_fraction']} r")
    return s


def max_overlap_fraction(xyz: np.ndarray, radius: float, clump_of: np.ndarray, drum_r: float, drum_l: float) -> float:
    """Largest overlap between spheres of different clumps (``clump_of``: each sphere's), or of a sphere with the
    drum, over the sphere ``radius``: from the sphere centres ``xyz`` (n, 3) alone, for a code whose contacts
    are not read (the YADE drum reads its interactions' penetration depths)."""
    tree = cKDTree(xyz)
    pairs = tree.query_pairs(2.0 * radius, output_type="ndarray")
    m = 0.0
    if len(pairs):
        pairs = pairs[clump_of[pairs[:, 0]] != clump_of[pairs[:, 1]]]
        if len(pairs):
            d = np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1)
            m = float((2.0 * radius - d).max())
    rho = np.hypot(xyz[:, 0], xyz[:, 2])
    m = max(m, float((rho + radius - drum_r).max()), float((np.abs(xyz[:, 1]) + radius - 0.5 * drum_l).max()))
    return max(m, 0.0) / radius


def failure_text(failures: list[str], t: float) -> str:
    """The failure a run records for one sample's reasons: each with the time, joined by '; '."""
    return "; ".join(f"{f} at t={t:.3f} s" for f in failures)


@dataclass(frozen=True)
class PhaseEnd:
    """How a phase ended: ``flag`` what to flag about it (None: it met its rule), ``steady`` (spin-up) whether
    the bed reached a steady state."""
    flag: str | None = None
    steady: bool = False


def phase_end(phase: str, row: dict, rows: list[dict], t: float, t_in_phase: float, ke_limit: float,
              settings: dict) -> PhaseEnd | None:
    """After a sample (``row``; ``rows`` the run's samples so far) at simulated time ``t`` [s], ``t_in_phase``
    into ``phase``: how the phase ends, or None (go on). Settle ends settled or unsettled at settle_max_time
    (``ke_limit``: run_stats.settle_energy_limit), spin-up steady or not at spinup_max_time, measure when its
    standard error or time is reached (run_stats's verdicts)."""
    if phase == "settle":
        ke = row.get("kinetic_energy", 0.0)
        verdict = run_stats.settle_verdict(t, ke, ke_limit, settings)
        if verdict is None:
            return None
        return PhaseEnd(flag=(f"bed not settled at t={t:.2f} s (kinetic energy {ke:.3g} J)"
                              if verdict == "unsettled" else None))
    if phase == "spinup":
        verdict = run_stats.steady_verdict(run_stats.phase_angles(rows, "spinup"), t_in_phase, settings)
        if verdict is None:
            return None
        steady = verdict == "steady"
        return PhaseEnd(steady=steady, flag=None if steady else
                        f"no steady state within {settings['spinup_max_time']} s of rotation")
    if run_stats.measure_done(run_stats.phase_angles(rows, "measure"), t_in_phase, settings):
        return PhaseEnd()
    return None


def run_summary(rows: list[dict], flags: list[str], failure: str | None, settings: dict, t_settled: float | None,
                t_steady: float | None, t_end: float | None, steady: bool) -> dict:
    """The summary's part that both drivers write alike: the verdict (status, failure, the run's flags:
    run_stats.run_flags), the measuring phase's angles and wall rotation, when each phase ended [simulated s]
    and whether the spin-up reached a steady state, and where and when the summary was written."""
    angle, com_angle = run_stats.angle_statistics(rows)
    flags = run_stats.run_flags(rows, flags, settings["slip_ratio"])
    return {"status": run_stats.run_status(failure, flags), "failure": failure, "flags": flags,
            "angle": angle, "com_angle": com_angle, "wall_rotation_ratio": run_stats.wall_rotation_ratio(rows),
            "phases": {"settled_s": t_settled, "steady_s": t_steady, "end_s": t_end, "steady_reached": steady},
            "machine": f"{platform.machine()} {os.cpu_count()} cores", "date": now()}


def now() -> str:
    """The local date and time as the summaries and checkpoints record it."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def rewind(work: str, rows: list[dict], step: int) -> None:
    """A resumed run's folder as it was at its checkpoint (iteration ``step``; ``rows`` the samples it kept):
    timeseries.csv written again from them, the frames after it dropped."""
    ts = os.path.join(work, "timeseries.csv")
    if os.path.exists(ts):
        os.remove(ts)
    for row in rows:
        run_files.append_timeseries(work, row)
    frames_mod.drop_frames_after(work, step)


def record_run(work: str, final: str, summary: dict, rows: list[dict], offsets: np.ndarray, radii: np.ndarray,
               drum: Drum, particle: Particle, nan_as_null: bool = False) -> None:
    """Finish the work folder and publish it as ``final``: pack the frames (one a sample of ``rows``;
    ``offsets`` (n, m, 3) [m] and ``radii`` (n, m) of the member spheres in each clump's body frame), add the
    measuring phase's flow (a run that did not fail), the files' checksums, write summary.json
    (``nan_as_null``: run_files.json_safe first) and rename the folder."""
    packed = frames_mod.pack_frames(work, offsets, radii)
    summary["frames"] = ({"file": frames_mod.FRAMES_FILE, "n_frames": len(rows), "bytes": os.path.getsize(packed)}
                         if packed else None)
    if packed and summary["failure"] is None and run_stats.measuring_rows(rows):
        try:                     # a bed whose flow cannot be read is a result, not a crash of the run
            summary["flow"] = flow_summary(frames_mod.read_frames(packed), drum.radius, drum.length, particle)
        except (InputError, ValueError) as exc:
            summary["flow"] = {"error": str(exc)}
    summary["files"] = run_files.file_digests(work)
    run_files.write_summary(work, run_files.json_safe(summary) if nan_as_null else summary)
    run_files.publish(work, final)
