"""CLI verb ``inspect``: look inside a finished run that carries frames (issue 18 and 19's outputs).

``/usr/bin/python3 -m analysis inspect --run RUN_DIR [--out DIR] [--no-animation]``

From the run's ``frames.npz`` (analysis.frames) writes into DIR (default ``RUN_DIR/../../../report/<preset>/
inspect/runNN``): ``animation.gif`` (the cross-section over all phases), ``flow.png`` (the time-averaged
velocity field of the measuring phase, the flowing layer's depth at mid-chord, the surface velocity, the
wall layer's rotation) and ``inspect.json``: those flow numbers, and the four angle estimators on the
measuring phase (line fit, end-wall image, projected image: mean and SE; time-averaged interface: one
value) with their spread. Angles in degrees, lengths in metres, velocities in m/s.
"""
from __future__ import annotations

import argparse
import json
import math
import os

import numpy as np

from analysis import run_files
from analysis.angle_methods import angles_from_frames
from analysis.animation import write_animation
from analysis.errors import InputError
from analysis.flow_figures import flow_figure
from analysis.flow_field import analyse_flow
from analysis.frames import read_frames


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--run", required=True, help="a finished run folder (runs/<preset>/runNN) with frames.npz")
    parser.add_argument("--out", default=None, help="output folder (default: report/<preset>/inspect/runNN)")
    parser.add_argument("--no-animation", action="store_true", help="skip the GIF (the slow part, ~15 s)")


def _default_out(run_dir: str, summary: dict) -> str:
    study = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(run_dir))))
    return os.path.join(study, "report", summary["preset"], "inspect", os.path.basename(os.path.abspath(run_dir)))


def _finite(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def inspect_run(run_dir: str, out: str | None = None, animation: bool = True) -> dict:
    """Write the run's animation, flow figure and inspect.json; returns the JSON's content."""
    summary = run_files.read_summary(run_dir)
    if summary is None:
        raise InputError(f"{run_dir}: not a finished run (no valid summary.json)")
    frames = read_frames(run_dir)
    pr = summary["preset_settings"]
    big_r, length = 0.5 * float(pr["drum_diameter"]), float(pr["drum_length"])
    out = out or _default_out(run_dir, summary)
    os.makedirs(out, exist_ok=True)
    fa = analyse_flow(frames, big_r, drum_length=length)
    title = (f"run {summary['run']} ({summary['preset']}): {summary['angle']['mean_deg']:.1f} deg, "
             f"{fa.n_frames} measuring frames")
    flow_figure(fa, os.path.join(out, "flow.png"), title=title)
    ang = angles_from_frames(frames, big_r, length)
    est = {name: {"mean_deg": _finite(e["mean_deg"]), "se_deg": _finite(e["se_deg"]), "n_valid": e["n_valid"]}
           for name, e in ang["estimators"].items()}
    est["time_averaged"] = {"mean_deg": _finite(ang["time_averaged"]["angle_deg"]), "se_deg": None,
                            "n_frames": ang["time_averaged"]["n_frames"]}
    means = [e["mean_deg"] for e in est.values() if e["mean_deg"] is not None]
    result = {"run": summary["run"], "preset": summary["preset"], "run_angle_deg": summary["angle"]["mean_deg"],
              "estimators": est, "estimator_spread_deg": (max(means) - min(means)) if means else None,
              "flow": {"flowing_layer_depth_m": _finite(fa.layer.depth_m), "flowing_layer_depth_dp": _finite(fa.layer.depth_dp),
                       "flowing_layer_status": fa.layer.status, "surface_velocity_m_s": _finite(fa.surface_velocity_m_s),
                       "wall_rotation_ratio": _finite(fa.wall_rotation_ratio), "n_frames": fa.n_frames},
              "files": ["flow.png"] + (["animation.gif"] if animation else [])}
    if animation:
        info = write_animation(frames, os.path.join(out, "animation.gif"), big_r)
        result["animation"] = {"frames": getattr(info, "n_frames", None), "bytes": os.path.getsize(os.path.join(out, "animation.gif"))}
    run_files.write_text_atomic(os.path.join(out, "inspect.json"), json.dumps(result, indent=1, default=_np) + "\n")
    return result


def _np(v):
    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(f"not JSON: {type(v).__name__}")


def run(args) -> int:
    res = inspect_run(args.run, args.out, animation=not args.no_animation)
    e = res["estimators"]
    print(f"run {res['run']}: " + ", ".join(f"{k} {v['mean_deg']:.2f}" for k, v in e.items() if v["mean_deg"] is not None)
          + f" deg (spread {res['estimator_spread_deg']:.2f}); flowing layer {res['flow']['flowing_layer_depth_dp']} d_p, "
          f"surface {res['flow']['surface_velocity_m_s']} m/s, wall layer {res['flow']['wall_rotation_ratio']}")
    return 0
