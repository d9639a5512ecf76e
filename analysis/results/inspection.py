"""The numbers of a look inside a finished run that carries frames (no YADE, no figure): the four angle
estimators on the measuring frames (analysis.model.angle_methods: line fit, end-wall image, projected image with
mean and SE; time-averaged interface, one value) with their spread, and the flow of the measuring phase
(analysis.model.flow_field: the flowing layer's depth at mid-chord, the surface velocity, the wall layer's
rotation). Degrees, metres, m/s.

:func:`inspect_numbers` computes them; analysis.report.run_inspection draws the run's figures from the same
analysis and writes ``inspect.json`` (default folder ``<study>/report/<preset>/inspect/runNN``);
:func:`read_inspections` gathers the records of a preset's runs for the preset's analysis.
"""
from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from analysis.errors import InputError
from analysis.model.angle_methods import angles_from_frames
from analysis.model.flow_field import FlowAnalysis, Particle, analyse_flow, particle_of_run
from analysis.study import run_files
from analysis.study.frames import FRAMES_FILE, Frames, read_frames

INSPECT_FILE = "inspect.json"
FIGURE_FILES = (("flow", "flow.png"), ("animation", "animation.gif"))   # (link name, file) drawn beside it


def default_out(run_dir: str, preset: str) -> str:
    """<study>/report/<preset>/inspect/<run folder name> for a run folder <study>/runs/<preset>/runNN."""
    study = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(run_dir))))
    return os.path.join(study, "report", preset, "inspect", os.path.basename(os.path.abspath(run_dir)))


def inspection_folder(study_dir: str, preset: str, report_dir: str, run_dir: str) -> str:
    """Where the inspection of ``run_dir`` lives for a report written to ``report_dir``: the run's default folder
    when the report is the preset's own (``<study>/report/<preset>``), else ``<report_dir>/inspect/runNN``."""
    if os.path.abspath(report_dir) == os.path.abspath(os.path.join(study_dir, "report", preset)):
        return default_out(run_dir, preset)
    return os.path.join(report_dir, "inspect", os.path.basename(run_dir))


def _frames_digest(run_dir: str) -> str | None:
    s = run_files.read_summary(run_dir)
    return ((s or {}).get("files") or {}).get(FRAMES_FILE)


def is_current(run_dir: str, out: str) -> bool:
    """True if ``out`` holds an inspect.json of the run's present frames (nothing to redo): by the frames' digest it
    records (a clone's file times say nothing), else, for an older inspect.json, written after the frames."""
    js, fr = os.path.join(out, INSPECT_FILE), os.path.join(run_dir, FRAMES_FILE)
    if not (os.path.exists(js) and os.path.exists(fr)):
        return False
    try:
        with open(js, encoding="utf-8") as f:
            made_from = json.load(f).get("frames_sha256")
    except (OSError, ValueError):
        return False
    if made_from:
        return made_from == _frames_digest(run_dir)
    return os.path.getmtime(js) >= os.path.getmtime(fr)


def _finite(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def inspect_numbers(run_dir: str, particle: Particle | None = None) -> tuple[dict[str, Any], FlowAnalysis, Frames, dict]:
    """(record, flow analysis, frames, summary) of a finished run with frames: the record is inspect.json's content
    but for the files drawn beside it (run, preset, run_angle_deg, frames_sha256, estimators,
    estimator_spread_deg, flow); the flow in units of ``particle`` (default: the run's study's). InputError for a
    folder without a valid summary."""
    summary = run_files.read_summary(run_dir)
    if summary is None:
        raise InputError(f"{run_dir}: not a finished run (no valid summary.json)")
    frames = read_frames(run_dir)
    pr = summary["preset_settings"]
    big_r, length = 0.5 * float(pr["drum_diameter"]), float(pr["drum_length"])
    fa = analyse_flow(frames, big_r, particle_of_run(run_dir) if particle is None else particle, drum_length=length)
    ang = angles_from_frames(frames, big_r, length)
    est = {name: {"mean_deg": _finite(e["mean_deg"]), "se_deg": _finite(e["se_deg"]), "n_valid": e["n_valid"]}
           for name, e in ang["estimators"].items()}
    est["time_averaged"] = {"mean_deg": _finite(ang["time_averaged"]["angle_deg"]), "se_deg": None,
                            "n_frames": ang["time_averaged"]["n_frames"]}
    means = [e["mean_deg"] for e in est.values() if e["mean_deg"] is not None]
    record = {"run": summary["run"], "preset": summary["preset"], "run_angle_deg": summary["angle"]["mean_deg"],
              "frames_sha256": (summary.get("files") or {}).get(FRAMES_FILE),
              "estimators": est, "estimator_spread_deg": (max(means) - min(means)) if means else None,
              "flow": {"flowing_layer_depth_m": _finite(fa.layer.depth_m),
                       "flowing_layer_depth_dp": _finite(fa.layer.depth_dp), "flowing_layer_status": fa.layer.status,
                       "surface_velocity_m_s": _finite(fa.surface_velocity_m_s),
                       "wall_rotation_ratio": _finite(fa.wall_rotation_ratio), "n_frames": fa.n_frames}}
    return record, fa, frames, summary


def _np(v):
    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(f"not JSON: {type(v).__name__}")


def write_inspection(out: str, record: dict) -> None:
    """``out/inspect.json`` (the report's 6-digit JSON, written atomically)."""
    run_files.write_text_atomic(os.path.join(out, INSPECT_FILE),
                                run_files.report_json(json.loads(json.dumps(record, default=_np))))


def read_inspection(out: str) -> dict | None:
    """The record in ``out/inspect.json`` with ``figures``: the (link name, file) pairs drawn beside it; None when
    there is none."""
    js = os.path.join(out, INSPECT_FILE)
    if not os.path.exists(js):
        return None
    with open(js, encoding="utf-8") as f:
        rec = json.load(f)
    rec["figures"] = [[name, f] for name, f in FIGURE_FILES if os.path.exists(os.path.join(out, f))]
    return rec
