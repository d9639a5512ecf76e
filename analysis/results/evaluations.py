"""Finished run folders as the sequential calibration's evaluations (analysis.stats.sequential.Evaluation): the
coded point of a run's parameters, its angle, SE and wall-layer ratio, NaN when it failed. Read by make calibrate
(analysis.runs.calibrate) and make speeds (analysis.results.speeds)."""
from __future__ import annotations

import math
import os
from pathlib import Path

from analysis.errors import InputError
from analysis.stats.joint import JointEvaluation
from analysis.stats.sequential import Evaluation
from analysis.study import run_files
from analysis.study.definition import Study
from analysis.study.measurements import settings_differ
from analysis.study.observables import values_of


def physical(study: Study, x) -> dict[str, float]:
    """Factor name -> physical value of the coded point ``x`` (in the study's factor order)."""
    return {f.name: float(f.to_physical(float(v))) for f, v in zip(study.factors, x)}


def coded(study: Study, params: dict) -> list[float]:
    return [float(f.to_coded(float(params[f.name]))) for f in study.factors]


def finite(v) -> float:
    """``v`` as a float, NaN when it is not a finite number."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def evaluation_of_folder(study: Study, folder: Path, joint: bool = False, name: str | None = None
                         ) -> Evaluation | None:
    """The run folder as an evaluation (None when it has no valid summary or no parameters); ``joint``: with every
    observable of its summary (a JointEvaluation); ``name``: the evaluation's name (default the folder's)."""
    s = run_files.read_summary(str(folder))
    if s is None:
        return None
    e = _evaluation(study, folder, s)
    if e is None:
        return None
    if name:
        e.name = name
    if not joint:
        return e
    failed = s.get("status") == "failed"
    obs = {k: ([math.nan, math.nan] if failed else v) for k, v in values_of(s).items() if k != "dynamic_angle_deg"}
    if not failed and not isinstance(s.get("flow"), dict):       # a run made before runs recorded their flow:
        from analysis.results.runs_table import flow_columns     # the same analysis, from its frames
        fc = flow_columns(str(folder), s, study)
        obs["flowing_layer_depth_dp"] = [fc["flow_layer_depth_dp"], math.nan]
        obs["surface_velocity_m_s"] = [fc["surface_velocity"], math.nan]
        obs["flowing_layer_depth_m"] = [fc["flow_layer_depth_dp"] * float(study.material["particle_diameter"]),
                                        math.nan]
    return JointEvaluation(name or e.name, e.x, e.angle, e.se, e.wall, e.flags, obs=obs)


def _evaluation(study: Study, folder: Path, s: dict) -> Evaluation | None:
    try:
        x = coded(study, s.get("params") or {})
    except (KeyError, TypeError, ValueError):
        return None
    ang = s.get("angle") or {}
    failed = s.get("status") == "failed"
    flags = [str(f) for f in (s.get("flags") or [])] + ([f"failed: {s.get('failure')}"] if failed else [])
    nan = math.nan
    return Evaluation(Path(folder).name, x, nan if failed else finite(ang.get("mean_deg")),
                      nan if failed else finite(ang.get("se_deg")),
                      nan if failed else finite(s.get("wall_rotation_ratio")), flags)


def run_folders(runs_dir: Path) -> list[Path]:
    """The run folders of a preset's runs folder (not the partial ones, not the logs)."""
    return [runs_dir / n for n in (sorted(os.listdir(runs_dir)) if runs_dir.is_dir() else [])
            if (runs_dir / n).is_dir() and not n.endswith(".partial") and n != "logs" and ".bad-" not in n]


def finished_evaluations(study: Study, runs_dir: Path, joint: bool = False) -> list[Evaluation]:
    """Every run folder of the preset with a valid summary (CCD, confirmations, transfers, calibration runs)."""
    out = []
    for p in run_folders(runs_dir):
        e = evaluation_of_folder(study, p, joint)
        if e is not None:
            out.append(e)
    return out


def library_evaluations(study: Study, settings: dict, joint: bool = False) -> list[Evaluation]:
    """The finished runs of the study's ``[calibration] library`` folders, as prior data, named by their path from
    the study (so never confused with the study's own runs). A library run made with other settings (the
    measuring window aside) or another particle is refused in one line: its angle would belong to another
    model. Nothing is copied."""
    out = []
    poisson = float(study.material["poisson_ratio"])
    template = study.directory / str(settings.get("template", ""))
    for lib in (study.calibration or {}).get("library", []):
        lib_dir = (study.directory / lib)
        other_template = lib_dir.parent.parent / str(settings.get("template", ""))
        if template.is_file() and other_template.is_file() and \
                run_files.sha256_of(str(template)) != run_files.sha256_of(str(other_template)):
            raise InputError(f"{study.path}: [calibration] library {lib}: its study's particle "
                             f"({other_template}) is not this study's ({template})")
        for p in run_folders(lib_dir):
            s = run_files.read_summary(str(p))
            if s is None:
                continue
            ran = s.get("preset_settings") or {}
            diff = settings_differ(ran, settings)
            if diff:
                k = diff[0]
                raise InputError(f"{study.path}: [calibration] library run {lib}/{p.name} was made with other "
                                 f"settings ({k}: {ran[k]!r}, this study's preset has {settings[k]!r})")
            got = (s.get("params") or {}).get("poisson_ratio")
            if got is not None and not math.isclose(float(got), poisson, rel_tol=1e-9):
                raise InputError(f"{study.path}: [calibration] library run {lib}/{p.name} has poisson_ratio {got!r}, "
                                 f"this study's material {poisson!r}")
            e = evaluation_of_folder(study, p, joint, name=f"{lib.rstrip('/')}/{p.name}")
            if e is not None:
                out.append(e)
    return out
