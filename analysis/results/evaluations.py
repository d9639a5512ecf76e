"""Finished run folders as the sequential calibration's evaluations (analysis.stats.sequential.Evaluation): the
coded point of a run's parameters, its angle, SE and wall-layer ratio, NaN when it failed. Read by make calibrate
(analysis.runs.calibrate) and make speeds (analysis.results.speeds)."""
from __future__ import annotations

import math
import os
from pathlib import Path

from analysis.stats.sequential import Evaluation
from analysis.study import run_files
from analysis.study.definition import Study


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


def evaluation_of_folder(study: Study, folder: Path) -> Evaluation | None:
    """The run folder as an evaluation (None when it has no valid summary or no parameters)."""
    s = run_files.read_summary(str(folder))
    if s is None:
        return None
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


def finished_evaluations(study: Study, runs_dir: Path) -> list[Evaluation]:
    """Every run folder of the preset with a valid summary (CCD, confirmations, transfers, calibration runs)."""
    out = []
    for name in sorted(os.listdir(runs_dir)) if runs_dir.is_dir() else []:
        p = runs_dir / name
        if p.is_dir() and not name.endswith(".partial") and name != "logs":
            e = evaluation_of_folder(study, p)
            if e is not None:
                out.append(e)
    return out
