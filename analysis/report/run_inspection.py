"""Look inside a finished run that carries frames: its animation and flow figure, with the numbers of
analysis.results.inspection (no YADE).

:func:`inspect_run` writes into a folder (default ``<study>/report/<preset>/inspect/runNN``):
``animation.gif`` (the cross-section over the measuring phase, 320 px), ``flow.png`` (the time-averaged velocity
field of the measuring phase with the flowing layer's depth at mid-chord, the surface velocity and the wall layer's
rotation) and ``inspect.json``: the numbers (analysis.results.inspection.inspect_numbers) and the files drawn.
"""
from __future__ import annotations

import os

from analysis.report.animation import write_animation
from analysis.report.flow_figures import flow_figure
from analysis.results.inspection import default_out, inspect_numbers, write_inspection

ANIMATION_PHASES = ("measure",)
ANIMATION_PX = 320


def inspect_run(run_dir: str, out: str | None = None, animation: bool = True) -> dict:
    """Write the run's animation, flow figure and inspect.json; returns the JSON's content."""
    result, fa, frames, summary = inspect_numbers(run_dir)
    pr = summary["preset_settings"]
    big_r = 0.5 * float(pr["drum_diameter"])
    out = out or default_out(run_dir, summary["preset"])
    os.makedirs(out, exist_ok=True)
    title = (f"run {summary['run']} ({summary['preset']}): {summary['angle']['mean_deg']:.1f} deg, "
             f"{fa.n_frames} measuring frames")
    flow_figure(fa, os.path.join(out, "flow.png"), title=title)
    result["files"] = ["flow.png"] + (["animation.gif"] if animation else [])
    if animation:
        gif = os.path.join(out, "animation.gif")
        info = write_animation(frames, gif, big_r, phases=ANIMATION_PHASES, size_px=ANIMATION_PX)
        result["animation"] = {"frames": info.n_frames, "bytes": os.path.getsize(gif), "phases": list(ANIMATION_PHASES)}
    write_inspection(out, result)
    return result
