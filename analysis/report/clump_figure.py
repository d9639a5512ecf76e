"""``python3 -m analysis clump``: a study's clump template (analysis.model.clump_template) written as JSON,
and its figure: three orthogonal projections drawn to scale (mm) and the form-factor distribution."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.errors import InputError
from analysis.model.clump_template import study_template, to_json
from analysis.study import run_files
from analysis.study.definition import load_study


def plot_template(tpl: dict, path: Path, label: str = "clump", measured: tuple[float, float] | None = None) -> None:
    """The template's figure. ``label``: what the clump is of (the title); ``measured``: (sphericity, its +-),
    drawn as a band (None: not drawn)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    sph = np.array(tpl["spheres"]) * 1e3
    ext = np.array(tpl["extents"]) * 1e3
    fig, axes = plt.subplots(1, 4, figsize=(15, 4.4), gridspec_kw={"width_ratios": [1, 1, 1, 0.9]})
    lim = 0.5 * ext.max() + 0.6
    for ax, (i, j), name in zip(axes[:3], [(0, 1), (0, 2), (1, 2)], ["top (x-y)", "side (x-z)", "end (y-z)"]):
        for row in sph:
            ax.add_patch(Circle((row[i], row[j]), row[3], facecolor="#c8a165", edgecolor="#5a3d1a", alpha=0.55, lw=0.8))
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel(f"{'xyz'[i]} [mm]  (extent {ext[i]:.2f})")
        ax.set_ylabel(f"{'xyz'[j]} [mm]  (extent {ext[j]:.2f})")
        ax.set_title(name)
    sd = tpl["sphericity_2d"]
    hist_ax = axes[3]
    hist_ax.axvline(sd["value"], color="k", lw=1.5, label=f"mean {sd['value']:.3f}")
    if measured is not None:
        centre, spread = measured
        hist_ax.axvspan(centre - spread, centre + spread, color="tab:green", alpha=0.2,
                        label=f"paper {centre:g} +- {spread:g}")
    lo, mid, hi = sd["p10_p50_p90"]
    hist_ax.barh([0], [hi - lo], left=[lo], height=0.3, color="#c8a165", label="10-90 % of views")
    hist_ax.plot([mid], [0], "k|", ms=20)
    for k, (v, lab) in enumerate(zip(sd["views_along_x_y_z"], "xyz")):
        hist_ax.plot([v], [0.5], "v", ms=8)
        hist_ax.annotate(f"along {lab}", (v, 0.5), textcoords="offset points", xytext=(0, 8 + 12 * k), ha="center", fontsize=8)
    hist_ax.set_ylim(-0.6, 1.2)
    hist_ax.set_yticks([])
    hist_ax.set_xlim(0.4, 1.0)
    hist_ax.set_xlabel("form factor 4 pi A / P^2 of one view")
    hist_ax.legend(fontsize=8, loc="lower left")
    hist_ax.set_title("2D sphericity over random views")
    fig.suptitle(f"{label} clump: {tpl['n_spheres']} spheres r = {tpl['radius'] * 1e3:.3f} mm, "
                 f"V = {tpl['union_volume']:.4g} m^3, 2D sphericity (mean 4piA/P^2) = {sd['value']:.3f}, "
                 f"3D Wadell = {tpl['sphericity_3d_wadell']:.3f}", fontsize=11)
    fig.tight_layout()
    run_files.save_figure(fig, path, 110)
    plt.close(fig)


def write_template(study_dir: str | Path, out: str | Path | None = None, png: str | Path | None = None,
                   volume: float | None = None, sphericity: float | None = None) -> str:
    """Build the study's template, write it (default ``STUDY/clump_template.json``) and its figure (default
    beside it; ``png`` 'none': no figure); the one line that says what was written."""
    study_dir = Path(study_dir)
    if not study_dir.is_dir():
        raise InputError(f"{study_dir}: no such study folder")
    study = load_study(study_dir)
    out = Path(out) if out else study_dir / "clump_template.json"
    tpl = study_template(study, volume, sphericity, documented=(study_dir / "clump_template.md").is_file())
    out.write_text(to_json(tpl), encoding="utf-8")
    if png != "none":
        spread = study.clump.get("sphericity_sd")
        measured = (float(study.material["sphericity"]), spread) if spread and "sphericity" in study.material else None
        plot_template(tpl, Path(png) if png else out.with_suffix(".png"), study.clump.get("label", study.name),
                      measured)
    sd = tpl["sphericity_2d"]["value"]
    return (f"{out}: {tpl['n_spheres']} spheres r={tpl['radius'] * 1e3:.3f} mm, V={tpl['union_volume']:.4e} m^3 "
            f"(sum of spheres {tpl['sphere_volume_sum']:.4e}), mass={tpl['mass']:.4e} kg, "
            f"2D sphericity={sd:.4f}, 3D Wadell={tpl['sphericity_3d_wadell']:.4f}")
