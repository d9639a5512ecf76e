"""CLI verb ``inspect``: look inside a finished run that carries frames (analysis.report.run_inspection).

``/usr/bin/python3 -m analysis inspect --run RUN_DIR [--out DIR] [--no-animation]``

Writes ``animation.gif``, ``flow.png`` and ``inspect.json`` into DIR (default ``<study>/report/<preset>/
inspect/runNN``) and prints the four angle estimators and the flow numbers on one line.
"""
from __future__ import annotations

import argparse

from analysis.report.run_inspection import inspect_run


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--run", required=True, help="a finished run folder (runs/<preset>/runNN) with frames.npz")
    parser.add_argument("--out", default=None, help="output folder (default: report/<preset>/inspect/runNN)")
    parser.add_argument("--no-animation", action="store_true", help="skip the GIF (the slow part)")


def run(args) -> int:
    res = inspect_run(args.run, args.out, animation=not args.no_animation)
    e, f = res["estimators"], res["flow"]
    angles = ", ".join(f"{k} {v['mean_deg']:.2f}" for k, v in e.items() if v["mean_deg"] is not None)
    spread = res["estimator_spread_deg"]
    print(f"run {res['run']}: {angles} deg (spread {spread:.2f}); flowing layer "
          f"{f['flowing_layer_depth_dp']} d_p, surface velocity {f['surface_velocity_m_s']} m/s, "
          f"wall layer {f['wall_rotation_ratio']} x drum")
    return 0
