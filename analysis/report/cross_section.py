"""The picture of a drum's cross-section with its measured free surface (PNG): a run's cross_section.png
(analysis.report.runs_figures, drawn from the run's snapshot) and ``python3 -m analysis angle --png``.
Conventions: analysis/model/angle.py."""
from __future__ import annotations

import numpy as np

from analysis.model import angle as angle_mod
from analysis.study import run_files


def draw_cross_section(points, radii, drum_radius: float, result: dict, path: str, title: str = "",
                       axis: str | None = None) -> str:
    """PNG of the cross-section of a bed (sphere centres ``points`` (N, 3), ``radii`` [m]) and its free-surface fit
    ``result`` (analysis.model.angle.free_surface_angle on the same spheres): discs to scale, drum circle, fitted
    line and window (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    p, r = np.asarray(points, dtype=float), np.asarray(radii, dtype=float)
    big_r = float(drum_radius)
    axis = angle_mod.check_axis(axis or result.get("axis", "y"))
    hz = angle_mod.to_plot(angle_mod.project(p, axis), axis)
    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=120)
    discs = PatchCollection([Circle((h, z), rad) for (h, z), rad in zip(hz, r)],
                            facecolor="#d9a441", edgecolor="#6b4a12", linewidth=0.3, alpha=0.35)
    ax.add_collection(discs)
    ax.add_patch(Circle((0.0, 0.0), big_r, fill=False, edgecolor="black", linewidth=1.5))
    ax.plot([0], [0], "k+", markersize=8)
    ends = np.asarray(result["chord"]["endpoints_plot"])
    cends = np.asarray(result["central"]["endpoints_plot"])
    ax.plot(ends[:, 0], ends[:, 1], "--", color="tab:blue", linewidth=1.0, label="fitted surface, full chord")
    ax.plot(cends[:, 0], cends[:, 1], "-", color="tab:red", linewidth=2.2,
            label=f"fit window ({100 * result['central']['fraction']:.0f} % of chord)")
    ax.set_xlim(-1.05 * big_r, 1.05 * big_r)
    ax.set_ylim(-1.05 * big_r, 1.05 * big_r)
    ax.set_aspect("equal")
    h_name = result.get("line_plot", {}).get("coords", [angle_mod.PLOT_COORD[axis], "z"])[0]
    ax.set_xlabel(f"{h_name} [m]")
    ax.set_ylabel("z [m]")
    head = f"{title}\n" if title else ""
    ax.set_title(f"{head}free surface {result['angle_deg']:.2f}° (signed {result['angle_signed_deg']:+.2f}°), "
                 f"n = {result['n_points']} columns")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    run_files.save_figure(fig, path)
    plt.close(fig)
    return path
