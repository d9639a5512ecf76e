"""Figure of a run's time-averaged flow (PNG, Agg): velocity field over the solid fraction, the drum, the
free surface, the mid-chord line with the flowing layer's depth, and the streamwise profile beside it.

Axes: x to the right, z up (the cross-section seen from -y; the drum turns clockwise); lengths in m on
the cross-section, depths in mm (and particle diameters) on the profile; velocities in m/s, streamwise
positive downhill (conventions of :mod:`analysis.model.flow_field`).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from analysis.errors import InputError  # noqa: E402
from analysis.model.flow_field import FlowAnalysis, Particle, SurfaceLine, analyse_flow, particle_of_run  # noqa: E402
from analysis.study.frames import read_frames  # noqa: E402
from analysis.study import run_files

DPI = 130


def _headline(fa: FlowAnalysis) -> str:
    lay = fa.layer
    if lay.status == "layer":
        depth = f"flowing layer {1e3 * lay.depth_m:.1f} mm ({lay.depth_dp:.2f} d_p)"
    elif lay.status == "none":
        depth = "no flowing layer (no downhill flow at mid-chord)"
    else:
        depth = f"flowing layer not found ({lay.status})"
    return (f"{depth}  |  surface velocity {fa.surface_velocity_m_s:+.3f} m/s  |  "
            f"wall layer {fa.wall_rotation_ratio:.2f} x drum speed")


def _draw_field(ax, fa: FlowAnalysis, min_count: int) -> None:
    f, big_r = fa.field, fa.drum_radius
    ext = (f.x_edges[0], f.x_edges[-1], f.z_edges[0], f.z_edges[-1])
    occ = np.ma.masked_where(f.count == 0, f.solid_fraction)
    im = ax.imshow(occ, origin="lower", extent=ext, cmap="YlOrBr", vmin=0.0,
                   vmax=max(0.65, float(occ.max()) if occ.count() else 0.65), interpolation="nearest", alpha=0.9)
    plt.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label="solid fraction (time-averaged)")
    xx, zz = np.meshgrid(f.x_centres, f.z_centres)
    ok = (f.count >= min_count) & np.isfinite(f.vx)
    v_ref = abs(fa.omega) * big_r if fa.omega else float(np.nanmax(np.hypot(f.vx, f.vz)[ok]) or 1.0)
    scale = v_ref / (1.5 * f.cell)                       # the wall's speed draws 1.5 cells long
    q = ax.quiver(xx[ok], zz[ok], f.vx[ok], f.vz[ok], angles="xy", scale_units="xy", scale=scale,
                  width=0.0032, color="#1f3b73", zorder=3)
    ax.quiverkey(q, 0.04, 0.96, v_ref, f"{v_ref:.3f} m/s (drum wall)", labelpos="E", coordinates="axes",
                 fontproperties={"size": 8})
    ax.add_patch(Circle((0, 0), big_r, fill=False, edgecolor="black", linewidth=1.4, zorder=4))
    ax.plot([0], [0], "k+", markersize=8, zorder=4)


def _draw_lines(ax, fa: FlowAnalysis) -> None:
    s, big_r = fa.surface, fa.drum_radius
    ends = s.chord(big_r)
    source = "given" if fa.surface_source == "given" else "mean fit"
    ax.plot(ends[:, 0], ends[:, 1], "--", color="tab:blue", linewidth=1.3, zorder=5,
            label=f"free surface {abs(s.angle_signed_deg):.1f}° ({source})")
    foot, n, t = s.foot, s.normal, s.downhill
    wall = -big_r * n
    ax.plot([0, foot[0]], [0, foot[1]], ":", color="0.3", linewidth=1.0, zorder=5)
    ax.plot([foot[0], wall[0]], [foot[1], wall[1]], "-", color="0.15", linewidth=1.0, zorder=5,
            label="mid-chord line")
    b = fa.profile.band_half_width
    band = np.array([foot - b * t, foot + b * t, wall + b * t, wall - b * t])
    ax.add_patch(Polygon(band, closed=True, facecolor="0.5", alpha=0.15, edgecolor="none", zorder=2))
    if fa.layer.status == "layer":
        mark = foot - fa.layer.depth_m * n
        seg = np.array([mark - 3 * b * t, mark + 3 * b * t])
        ax.plot(seg[:, 0], seg[:, 1], "-", color="tab:red", linewidth=2.4, zorder=6,
                label=f"v_s = 0 at {1e3 * fa.layer.depth_m:.1f} mm depth")
    ax.set_xlim(-1.06 * big_r, 1.06 * big_r)
    ax.set_ylim(-1.06 * big_r, 1.06 * big_r)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.legend(loc="upper right", fontsize=7.5, framealpha=0.85)


def _draw_profile(ax, fa: FlowAnalysis, min_count: int, d_p: float) -> None:
    p, s = fa.profile, fa.surface
    ok = (p.count >= min_count) & np.isfinite(p.v_stream)
    depth_max = fa.drum_radius + s.offset_m
    xi = np.linspace(0.0, depth_max, 50)
    ax.plot(s.rigid_streamwise(fa.omega, xi), 1e3 * xi, "--", color="0.55", linewidth=1.0,
            label="rigid rotation with the drum")
    ax.plot(p.v_stream[ok], 1e3 * p.depth[ok], "o-", color="#1f3b73", markersize=4, label="measured (bin means)")
    ax.axvline(0.0, color="black", linewidth=0.8)
    if math.isfinite(fa.surface_velocity_m_s):
        ax.plot([fa.surface_velocity_m_s] * 2, [0.0, 1e3 * d_p], "-", color="tab:orange", linewidth=3,
                label=f"surface velocity {fa.surface_velocity_m_s:+.3f} m/s (top d_p, n = {fa.n_surface})")
    if fa.layer.status == "layer":
        ax.axhline(1e3 * fa.layer.depth_m, color="tab:red", linewidth=1.4,
                   label=f"flowing layer {1e3 * fa.layer.depth_m:.1f} mm = {fa.layer.depth_dp:.2f} d_p")
    ax.set_ylim(1e3 * depth_max, 0.0)
    ax.set_xlabel("streamwise velocity v_s [m/s] (+ downhill)")
    ax.set_ylabel("depth below the free surface [mm]")
    sec = ax.secondary_yaxis("right", functions=(lambda mm: mm / (1e3 * d_p), lambda dp: dp * 1e3 * d_p))
    sec.set_ylabel("depth [d_p]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=7.5, framealpha=0.85)
    ax.set_title(f"mid-chord profile (|u| <= {1e3 * p.band_half_width:.0f} mm)", fontsize=9)


def flow_figure(fa: FlowAnalysis, path: str | Path, title: str = "", min_count: int = 20,
                d_p: float | None = None) -> Path:
    """Write the flow figure of ``fa`` to ``path`` (PNG); arrows only in cells with >= ``min_count``
    clump-frame samples; depths also in ``d_p`` [m] (default: the particle diameter of the analysis).  Returns the
    path."""
    d_p = fa.d_p if d_p is None else d_p
    fig, (ax, axp) = plt.subplots(1, 2, figsize=(12.0, 5.8), gridspec_kw={"width_ratios": [1.35, 1.0]})
    _draw_field(ax, fa, min_count)
    _draw_lines(ax, fa)
    ax.set_title(f"time-averaged clump velocity, {fa.n_frames} frames, cells {1e3 * fa.field.cell:.0f} mm",
                 fontsize=9)
    _draw_profile(axp, fa, min_count, d_p)
    fig.suptitle((f"{title}\n" if title else "") + _headline(fa), fontsize=10.5)
    fig.tight_layout()
    path = Path(path)
    run_files.save_figure(fig, path, DPI)
    plt.close(fig)
    return path


def run_drum(run_dir: str) -> dict:
    """Drum radius [m], length [m] and speed [rad/s] of a run, from its ``summary.json`` preset settings."""
    try:
        with open(os.path.join(run_dir, "summary.json")) as fh:
            ps = json.load(fh)["preset_settings"]
        return {"radius": 0.5 * float(ps["drum_diameter"]), "length": float(ps["drum_length"]),
                "omega": float(ps["speed_rpm"]) * 2.0 * math.pi / 60.0}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{run_dir}: no drum geometry in summary.json ({exc})") from None


def run_flow_figure(run_dir: str, path: str | Path, surface: SurfaceLine | None = None,
                    title: str | None = None, particle: Particle | None = None, **kw) -> tuple[Path, FlowAnalysis]:
    """Flow figure of a finished run folder (its ``frames.npz`` and ``summary.json``); ``particle`` default: its
    study's (analysis.model.flow_field.particle_of_run); ``kw`` go to :func:`analysis.model.flow_field.analyse_flow`.
    Returns the PNG path and the analysis."""
    drum = run_drum(run_dir)
    particle = particle_of_run(run_dir) if particle is None else particle
    fa = analyse_flow(read_frames(run_dir), drum["radius"], particle, surface=surface, omega=drum["omega"],
                      drum_length=drum["length"], **kw)
    return flow_figure(fa, path, title=os.path.basename(os.path.normpath(run_dir)) if title is None else title), fa
