"""Figures of a preset's runs for the report (PNG, Agg): YADE against EDEM, the best and worst
cross-sections, every run's angle time series with its phases. Angles in degrees."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from analysis.study import run_files

PHASE_COLORS = {"settle": "0.85", "spinup": "#fde0b0", "measure": "#cfeccf"}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def parity_edem(m: pd.DataFrame, path: Path, target: float) -> Path | None:
    """YADE phi vs EDEM phi per run (error bars = sd), run ids as labels, the paper's * runs marked."""
    d = m[np.isfinite(m["phi"]) & np.isfinite(m["edem_phi"])]
    if not len(d):
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 5.6))
    ysd, xsd = d["phi_sd"].fillna(0), d["edem_phi_sd"].fillna(0)
    lo = max(0.0, min((d["phi"] - ysd).min(), (d["edem_phi"] - xsd).min(), target) - 2)
    hi = min(90.0, max((d["phi"] + ysd).max(), (d["edem_phi"] + xsd).max(), target) + 2)
    ax.plot([lo, hi], [lo, hi], color="0.4", lw=1, label="1:1")
    ax.axvline(target, color="tab:green", ls=":", lw=1)
    ax.axhline(target, color="tab:green", ls=":", lw=1, label=f"experiment {target:g} deg")
    groups = [("consistent here", (d["status"] == "ok"), "o", "tab:blue"),
              ("inconsistent here", (d["status"] == "inconsistent"), "s", "tab:orange"),
              ("failed here", (d["status"] == "failed"), "X", "tab:red")]
    for label, mask, marker, color in groups:
        g = d[mask]
        if len(g):
            ax.errorbar(g["edem_phi"], g["phi"], xerr=g["edem_phi_sd"], yerr=g["phi_sd"].fillna(0), fmt=marker,
                        color=color, ms=5, lw=0.7, capsize=1.5, label=label, zorder=3)
    star = d[d["paper_star"] == 1]
    if len(star):
        ax.scatter(star["edem_phi"], star["phi"], s=120, facecolors="none", edgecolors="k", lw=1.0,
                   label="paper's * (inconsistent in EDEM)", zorder=4)
    for _, r in d.iterrows():
        lab = f"{int(r['run'])}{'*' if r['paper_star'] == 1 else ''}"
        ax.annotate(lab, (r["edem_phi"], r["phi"]), fontsize=7, xytext=(4, 3), textcoords="offset points")
    ax.set_xlim(lo, hi); ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xlabel("EDEM (paper Table 2) phi [deg]")
    ax.set_ylabel("YADE (this project) phi [deg]")
    ax.set_title(f"Dynamic angle per run: YADE vs EDEM (n = {len(d)})", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save(fig, path)


def _read_png(path: Path):
    plt = _plt()
    try:
        return plt.imread(str(path))
    except (OSError, ValueError, SyntaxError):
        return None


def cross_section_png(folder: Path) -> Path | None:
    """The run's cross_section.png (derived: run_files.DERIVED_FILES), drawn from its snapshot.csv.gz as the
    drum drew it at the end of the run (the free-surface fit of that last sample) when the folder lacks it
    (a clone holds no derived file); None if the run has no snapshot or summary to draw it from."""
    png = Path(folder) / "cross_section.png"
    if png.is_file():
        return png
    snap = Path(folder) / "snapshot.csv.gz"
    summ = run_files.read_summary(str(folder))
    if summ is None or not snap.is_file() or not (summ.get("preset_settings") or {}).get("drum_diameter"):
        return None
    from analysis.model import angle as angle_mod
    from analysis.report.cross_section import draw_cross_section
    pts, rad = run_files.read_snapshot(str(snap))
    big_r = 0.5 * float(summ["preset_settings"]["drum_diameter"])
    try:
        fs = angle_mod.free_surface_angle(pts, rad, big_r, axis="y")
    except (ValueError, ArithmeticError):
        return None
    a = summ.get("angle") or {}
    title = (f"run {summ.get('run')}: {a.get('mean_deg') or float('nan'):.1f} deg (+- {a.get('std_deg') or 0:.1f}), "
             f"t = {(summ.get('phases') or {}).get('end_s') or float('nan'):.2f} s, {summ.get('status')}")
    draw_cross_section(pts, rad, big_r, fs, str(png), title=title)
    return png


def cross_section_sheet(picks: list[tuple[str, int, float, Path | None]], path: Path, target: float) -> Path | None:
    """Cross-section PNGs of the chosen runs side by side in one row: (a) best, then (b) worst (paper Fig. 2);
    each pick's PNG path, or its run folder (the picture drawn from the snapshot when missing)."""
    if not picks:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(picks), figsize=(4.3 * len(picks), 4.9), squeeze=False)
    tags = {"best": "(a) best", "worst": "(b) worst"}
    for ax, (label, run, phi, png) in zip(axes[0], picks):
        ax.axis("off")
        if png is not None and Path(png).is_dir():
            png = cross_section_png(Path(png))
        img = _read_png(png) if png is not None else None
        if img is not None:
            ax.imshow(img)
        else:
            ax.text(0.5, 0.5, "no cross_section.png", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(f"{tags.get(label, label)}: run {run}\nphi = {phi:.2f} deg ({phi - target:+.2f} vs {target:g})",
                     fontsize=10, color="tab:green" if label == "best" else "tab:red")
    fig.tight_layout()
    return _save(fig, path, dpi=150)


def read_timeseries(folder: Path) -> pd.DataFrame | None:
    """A run's timeseries.csv (time [s], phase, angle_deg, com_angle_deg, ...) or None."""
    p = folder / "timeseries.csv"
    if not p.is_file():
        return None
    try:
        ts = pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError):
        return None
    if not {"time", "phase", "angle_deg"} <= set(ts.columns):
        return None
    for c in ("time", "angle_deg", "com_angle_deg"):
        if c in ts.columns:
            ts[c] = pd.to_numeric(ts[c], errors="coerce")
    return ts


def _phase_spans(ts: pd.DataFrame) -> list[tuple[str, float, float]]:
    """Contiguous (phase, t_start, t_end) spans; a span ends where the next one starts."""
    spans: list[list] = []
    for t, ph in zip(ts["time"], ts["phase"]):
        if spans and spans[-1][0] == ph:
            spans[-1][2] = t
        else:
            if spans:
                spans[-1][2] = t
            spans.append([ph, t, t])
    return [tuple(s) for s in spans]


def timeseries_sheet(df: pd.DataFrame, study_dir: Path, path: Path, target: float, ncol: int = 7) -> Path:
    """Free-surface angle vs time of every run of the design on one sheet, phases shaded."""
    plt = _plt()
    n = len(df)
    nrow = int(math.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(2.3 * ncol, 1.75 * nrow + 0.6), sharey=True, squeeze=False)
    for ax, (_, r) in zip(axes.ravel(), df.iterrows()):
        run = int(r["run"])
        ts = read_timeseries(study_dir / r["folder"]) if r["status"] != "missing" else None
        ax.tick_params(labelsize=6)
        ax.set_ylim(0, 90)
        ax.set_title(f"run {run}: {r['status']}", fontsize=7,
                     color={"ok": "k", "inconsistent": "tab:orange", "failed": "tab:red"}.get(r["status"], "0.5"))
        if ts is None or not len(ts):
            ax.text(0.5, 0.5, "no data", ha="center", va="center", fontsize=7, color="0.5", transform=ax.transAxes)
            ax.set_xticks([])
            continue
        for ph, t0, t1 in _phase_spans(ts):
            ax.axvspan(t0, t1, color=PHASE_COLORS.get(str(ph), "white"), lw=0)
        ax.axhline(target, color="tab:green", ls=":", lw=0.8)
        if "com_angle_deg" in ts.columns:
            ax.plot(ts["time"], ts["com_angle_deg"].abs(), color="0.45", lw=0.6)
        ax.plot(ts["time"], ts["angle_deg"].abs(), color="tab:blue", lw=0.9, marker=".", ms=2)
        if np.isfinite(r["phi"]):
            meas = ts[ts["phase"] == "measure"]
            if len(meas):
                ax.hlines(r["phi"], meas["time"].min(), meas["time"].max(), color="tab:red", lw=1.2)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("angle [deg]", fontsize=7)
    for ax in axes[-1, :]:
        ax.set_xlabel("t [s]", fontsize=7)
    from matplotlib.patches import Patch
    from matplotlib.lines import Line2D
    handles = [Patch(color=c, label=p) for p, c in PHASE_COLORS.items()] + [
        Line2D([], [], color="tab:blue", lw=0.9, label="free-surface angle"),
        Line2D([], [], color="0.45", lw=0.6, label="centre-of-mass angle"),
        Line2D([], [], color="tab:red", lw=1.2, label="run mean (measure phase)"),
        Line2D([], [], color="tab:green", ls=":", lw=0.8, label=f"experiment {target:g} deg")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=False)
    fig.suptitle("Angle time series of every run (phases shaded)", fontsize=10)
    fig.tight_layout(rect=(0, 0.035, 1, 0.98))
    return _save(fig, path)


def _save(fig, path: Path, dpi: int = 110) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    run_files.save_figure(fig, path, dpi)
    _plt().close(fig)
    return path
