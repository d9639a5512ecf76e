"""Collect the finished drum runs of a study preset into one table (paper Table 2 columns, no YADE).

One row per run of the design (coded x1..xk from :func:`analysis.stats.design.design_from_study`),
whether or not it ran. A run counts only when ``<study>/runs/<preset>/runNN/`` (never
``runNN.partial/``) holds a summary that :func:`analysis.study.run_files.read_summary` accepts
(complete, checksum intact) and that belongs to this run (run id, preset, parameters);
anything else is ``status = missing`` with the reason. Angles in degrees;
``sigma_pct = (phi_exp - phi) / phi_exp * 100`` (:mod:`analysis.stats.error_metrics`).

Columns: run, x1..xk, phi, phi_sd, phi_se, n_samples, sigma_pct, inconsistent (0/1),
reason (flags or failure, joined by '; '), status (ok / inconsistent / failed / missing),
the physical parameters (SI, from the design), com_angle, the flowing layer's depth at mid-chord in particle
diameters and the surface velocity [m/s] of the measuring phase (``flow_layer_depth_dp``,
``surface_velocity``: analysis.model.flow_field, from the run's frames; NaN for runs without), dt [s], steps, wall_time_s [s],
threads, n_particles, plus provenance columns (yade_version, date, host, machine, seed, folder).
"""
from __future__ import annotations

import functools
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.study import run_files
from analysis.stats.design import design_from_study
from analysis.stats.error_metrics import sigma_pct
from analysis.errors import InputError
from analysis.model.flow_field import analyse_flow, particle_of_study
from analysis.study.frames import FRAMES_FILE, read_frames
from analysis.study.presets import load_template, run_folder
from analysis.study.definition import Study, load_study

STATUSES = ("ok", "inconsistent", "failed", "missing")
PARAM_RTOL = 1e-6          # summary parameters must equal the design's (job tables carry repr floats)
PROVENANCE = ("yade_version", "date", "host", "machine", "seed", "preset", "folder")
CONFIRM_PREFIXES = ("confirm", "transfer")     # analysis.runs.confirm.SOURCES


def float_or_nan(v: Any) -> float:
    """float(v), NaN for None or non-numbers (a summary's optional fields)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def _missing_reason(folder: str) -> str:
    if os.path.isdir(folder):
        if not os.path.exists(os.path.join(folder, "summary.json")):
            return "run folder has no summary.json"
        return "summary.json incomplete, corrupted or altered (checksum mismatch)"
    if os.path.isdir(folder + ".partial"):
        return "unfinished (only a .partial folder)"
    return "not run (no run folder)"


def _param_mismatch(summary: dict, design_row: pd.Series, study: Study) -> str | None:
    """Text naming the first parameter of ``summary`` that differs from the design, else None."""
    params = summary.get("params") or {}
    for f in study.factors:
        got, want = float_or_nan(params.get(f.name)), float(design_row[f.name])
        if not math.isclose(got, want, rel_tol=PARAM_RTOL, abs_tol=0.0):
            return f"summary {f.name} = {params.get(f.name)!r} but the design has {want!r}"
    return None


def summary_row(summary: dict, phi_exp: float) -> dict:
    """Table columns taken from one valid run summary (angles deg, SI)."""
    ang = summary.get("angle") or {}
    com = summary.get("com_angle") or {}
    status = str(summary.get("status"))
    if status not in STATUSES[:3]:
        status = "failed"
    flags = [str(f) for f in (summary.get("flags") or [])]
    if summary.get("failure"):
        flags = [f"failure: {summary['failure']}"] + flags
    phi = float_or_nan(ang.get("mean_deg"))
    return {
        "phi": phi, "phi_sd": float_or_nan(ang.get("std_deg")), "phi_se": float_or_nan(ang.get("se_deg")),
        "n_samples": float_or_nan(ang.get("n_samples")),
        "sigma_pct": sigma_pct(phi, phi_exp) if math.isfinite(phi) else math.nan,
        "inconsistent": int(status != "ok"), "reason": "; ".join(flags), "status": status,
        "com_angle": float_or_nan(com.get("mean_deg")), "dt": float_or_nan(summary.get("dt")), "steps": float_or_nan(summary.get("steps")),
        "wall_time_s": float_or_nan(summary.get("wall_time_s")), "threads": float_or_nan(summary.get("threads")),
        "n_particles": float_or_nan(summary.get("n_particles")),
        "yade_version": str(summary.get("yade_version", "")), "date": str(summary.get("date", "")),
        "host": str(summary.get("host", "")), "machine": str(summary.get("machine", "")),
        "seed": float_or_nan(summary.get("seed")), "preset": str(summary.get("preset", "")),
    }


FLOW_COLUMNS = ("flow_layer_depth_dp", "surface_velocity")


def flow_columns(folder: str, summary: dict, study: Study) -> dict:
    """The two flow observables of a finished run's measuring phase, from its frames (NaN without frames,
    for a failed run, or when the flow cannot be read); depth in the study's particle diameters, velocity in m/s."""
    out = dict.fromkeys(FLOW_COLUMNS, math.nan)
    if isinstance(summary.get("flow"), dict):          # recorded by the run itself; older runs: read from frames
        out["flow_layer_depth_dp"] = float_or_nan(summary["flow"].get("flowing_layer_depth_dp"))
        out["surface_velocity"] = float_or_nan(summary["flow"].get("surface_velocity_m_s"))
        return out
    if summary.get("status") == "failed" or not os.path.exists(os.path.join(folder, FRAMES_FILE)):
        return out
    pr = summary.get("preset_settings") or {}
    try:
        tpl = os.path.join(study.directory, str(pr.get("template", "clump_template.json")))
        particle = particle_of_study(study, load_template(tpl) if os.path.isfile(tpl) else None)
        depth, velocity = _flow_from_frames(os.path.abspath(folder), str(summary.get("sha256")),
                                            0.5 * float(pr["drum_diameter"]), float(pr["drum_length"]),
                                            particle.diameter, particle.volume)
    except (InputError, KeyError, ValueError, TypeError):
        return out
    out["flow_layer_depth_dp"] = float_or_nan(depth)
    out["surface_velocity"] = float_or_nan(velocity)
    return out


@functools.lru_cache(maxsize=512)
def _flow_from_frames(folder: str, summary_sha: str, drum_radius: float, drum_length: float, d_p: float,
                      volume: float) -> tuple:
    """(flowing-layer depth [d_p], surface velocity [m/s]) from a run's frames, computed once per process for
    a given run folder and summary checksum (0.5 s a run; the report, the loop and the cross-check table
    collect the same runs several times)."""
    from analysis.model.flow_field import Particle
    fa = analyse_flow(read_frames(folder), drum_radius, Particle(d_p, volume), drum_length=drum_length)
    return fa.layer.depth_dp, fa.surface_velocity_m_s


def _empty_row(reason: str) -> dict:
    row = {c: math.nan for c in ("phi", "phi_sd", "phi_se", "n_samples", "sigma_pct", "com_angle", "dt", "steps",
                                 "wall_time_s", "threads", "n_particles", "seed") + FLOW_COLUMNS}
    row.update({"inconsistent": 0, "reason": reason, "status": "missing", "yade_version": "", "date": "",
                "host": "", "machine": "", "preset": ""})
    return row


def as_study(study: Study | str | Path) -> Study:
    """``study`` itself, or the study its folder holds (loaded and validated)."""
    return study if isinstance(study, Study) else load_study(study)


def collect(study_dir: Study | str | Path, preset: str, phi_exp: float | None = None,
            flow: bool = True) -> pd.DataFrame:
    """One row per design run of ``preset`` (see module doc); ``phi_exp`` default: the study's angle. ``flow``
    False: the flow columns stay NaN for runs whose summary lacks them (reading them from frames costs 0.5 s a
    run), for a caller that does not show them."""
    study = as_study(study_dir)
    if not re.match(r"^[A-Za-z0-9_.-]+$", str(preset)):
        raise InputError(f"preset {preset!r}: only letters, digits and _ . - are allowed")
    if preset not in study.presets and not (study.directory / "runs" / preset).is_dir():
        raise InputError(f"{study.path}: no preset {preset!r} and no folder runs/{preset}/ "
                         f"(presets: {', '.join(sorted(study.presets)) or 'none'})")
    phi_exp = float(study.experiment["dynamic_angle_deg"]) if phi_exp is None else float(phi_exp)
    design = design_from_study(study)
    keys = study.factor_keys
    names = [f.name for f in study.factors]
    rows = []
    for _, d in design.iterrows():
        run = int(d["run"])
        folder = run_folder(str(study.directory), preset, run)
        s = run_files.read_summary(folder)
        if s is None:
            row = _empty_row(_missing_reason(folder))
        elif float_or_nan(s.get("run")) != run:
            row = _empty_row(f"summary.json belongs to run {s.get('run')!r}, not {run}")
        elif s.get("preset", preset) != preset:
            row = _empty_row(f"summary.json is from preset {s.get('preset')!r}, not {preset!r}")
        elif (mm := _param_mismatch(s, d, study)) is not None:
            row = _empty_row(mm)
        else:
            row = summary_row(s, phi_exp)
            row.update(flow_columns(folder, s, study) if flow else dict.fromkeys(FLOW_COLUMNS, math.nan))
        row.update({"run": run, **{k: float(d[k]) for k in keys}, **{n: float(d[n]) for n in names},
                    "folder": os.path.relpath(folder, study.directory)})
        rows.append(row)
    cols = (["run"] + keys + ["phi", "phi_sd", "phi_se", "n_samples", "sigma_pct", "inconsistent", "reason",
                             "status"] + names + ["com_angle", *FLOW_COLUMNS, "dt", "steps", "wall_time_s", "threads",
                                                  "n_particles"] + list(PROVENANCE))
    return pd.DataFrame(rows)[cols]


def missing_runs(df: pd.DataFrame) -> list[int]:
    """Run ids with status 'missing' (not run, unfinished, or a corrupted summary)."""
    return [int(r) for r in df.loc[df["status"] == "missing", "run"]]


def failed_runs(df: pd.DataFrame) -> list[int]:
    """Run ids with status 'failed' (the run stopped: blow-up, error)."""
    return [int(r) for r in df.loc[df["status"] == "failed", "run"]]


def finished(df: pd.DataFrame) -> pd.DataFrame:
    """Rows with a valid summary (status ok, inconsistent or failed)."""
    return df[df["status"] != "missing"]


def fit_exclusions(df: pd.DataFrame) -> dict[int, str]:
    """Runs left out of the response-surface fit, with why: failed, missing, or no angle measured."""
    out: dict[int, str] = {}
    for _, r in df.iterrows():
        if r["status"] == "failed":
            out[int(r["run"])] = "failed" + (f" ({r['reason']})" if r["reason"] else "")
        elif r["status"] == "missing":
            out[int(r["run"])] = f"missing ({r['reason']})"
        elif not np.isfinite(r["phi"]):
            out[int(r["run"])] = "no angle measured" + (f" ({r['reason']})" if r["reason"] else "")
    return out


def confirmation_runs(study_dir: Study | str | Path, preset: str, phi_exp: float | None = None,
                      prefix: str = "confirm") -> pd.DataFrame:
    """``<prefix>NN[rRR]/`` run folders of ``preset`` (confirm or transfer; rRR: replicate RR >= 2 of set NN, its
    own seed): folder, set, replicate, description, coded + physical params, angle."""
    if prefix not in CONFIRM_PREFIXES:
        raise ValueError(f"prefix {prefix!r}: one of {CONFIRM_PREFIXES}")
    pattern = re.compile(rf"^{prefix}(\d+)(?:r(\d+))?$")
    study = as_study(study_dir)
    phi_exp = float(study.experiment["dynamic_angle_deg"]) if phi_exp is None else float(phi_exp)
    base = study.directory / "runs" / preset
    rows = []
    for name in sorted(os.listdir(base)) if base.is_dir() else []:
        m = pattern.match(name)
        if not m or not (base / name).is_dir():
            continue
        which = {"set": int(m.group(1)), "replicate": int(m.group(2) or 1)}
        s = run_files.read_summary(str(base / name))
        if s is None:
            rows.append({"folder": name, **which, "description": name,
                         **_empty_row(_missing_reason(str(base / name)))})
            continue
        params = s.get("params") or {}
        row = {"folder": name, **which, "description": str(s.get("description") or name), **summary_row(s, phi_exp)}
        row.update({f.name: float_or_nan(params.get(f.name)) for f in study.factors})
        rows.append(row)
    df = pd.DataFrame(rows)
    return study.to_coded(df) if len(df) else df


@dataclass(frozen=True)
class PresetRuns:
    """Everything a preset's folder holds, read once: the design's runs (:func:`collect`) and the confirmation and
    transfer runs (:func:`confirmation_runs`)."""
    study: Study
    preset: str
    design: pd.DataFrame
    confirm: pd.DataFrame
    transfer: pd.DataFrame


def collect_preset(study: Study | str | Path, preset: str) -> PresetRuns:
    """One pass over ``runs/<preset>/``: the design runs and the confirmation and transfer runs."""
    study = as_study(study)
    return PresetRuns(study, preset, collect(study, preset), confirmation_runs(study, preset),
                      confirmation_runs(study, preset, prefix="transfer"))


def write_results(df: pd.DataFrame, path: str | Path) -> Path:
    """Write ``df`` as CSV atomically (analysis.study.run_files.write_text_atomic: temporary file, fsync, rename)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    run_files.write_text_atomic(str(p), df.to_csv(index=False, float_format="%.10g"))
    return p


def default_results_path(study_dir: str | Path, preset: str) -> Path:
    """<study>/results/<preset>/results.csv"""
    return load_study(study_dir).directory / "results" / preset / "results.csv"


def replicate_means(conf: pd.DataFrame) -> pd.DataFrame:
    """One row per confirmation set with a measured angle: n replicates, mean phi [deg], the standard error of
    that mean from the replicates' spread (``phi_se``: sd / sqrt(n), n >= 2; NaN for one run), the same SE from
    the runs' own SEs (``phi_se_runs``: sqrt(sum SE_i^2) / n, their measuring-phase noise alone) and the mean
    of the runs' SEs. Replicates differ in seed, hence fill: their spread holds fill-to-fill and time-sampling
    variation together; with few replicates it is itself uncertain, so judge a mean by the larger of the two."""
    cols = ["set", "n", "phi_mean", "phi_se", "phi_se_runs", "run_se_mean"]
    if not len(conf):
        return pd.DataFrame(columns=cols)
    ok = conf[np.isfinite(conf["phi"].astype(float))]
    rows = []
    for k, g in ok.groupby("set"):
        phi = g["phi"].astype(float).to_numpy()
        se = float(np.std(phi, ddof=1) / math.sqrt(len(phi))) if len(phi) > 1 else float("nan")
        run_se = g["phi_se"].astype(float).to_numpy() if "phi_se" in g else np.full(len(phi), np.nan)
        rows.append({"set": int(k), "n": len(phi), "phi_mean": float(phi.mean()), "phi_se": se,
                     "phi_se_runs": float(np.sqrt(np.sum(run_se ** 2)) / len(phi)),
                     "run_se_mean": float(run_se.mean())})
    return pd.DataFrame(rows, columns=cols)


def collect_csv(study_dir: str | Path, preset: str, out: str | Path | None = None) -> str:
    """``python3 -m analysis collect``: the finished runs of ``preset`` written as one CSV (default
    ``STUDY/results/PRESET/results.csv``); the line that says what was written."""
    df = collect(study_dir, preset)
    out = out or default_results_path(study_dir, preset)
    write_results(df, out)
    counts = df["status"].value_counts()
    return f"wrote {out}: {len(df)} runs (" + ", ".join(f"{s} {int(counts.get(s, 0))}" for s in STATUSES) + ")"
