"""Diagnostic figures of a response-surface :class:`~analysis.stats.response_surface.Fit` (PNG, Agg).

Every function takes a Fit and an output path (or folder) and returns the path(s)
written. Coded factor units on the axes; the response in degrees.
"""
from __future__ import annotations

import math
import os

from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from analysis.stats.response_surface import Fit, most_significant_factors  # noqa: E402
from analysis.study import run_files

DPI = 130


def _label(fit: Fit, factor: str, names: dict[str, str] | None) -> str:
    return f"{factor} ({names[factor]})" if names and factor in names else factor


def t_critical(fit: Fit, alpha: float = 0.1) -> float:
    """Two-sided Student t critical value at ``alpha`` on the fit's residual degrees of freedom."""
    return float(stats.t.ppf(1.0 - alpha / 2.0, fit.results.df_resid))


def pareto(fit: Fit, path: str | Path, alpha: float = 0.1, title: str | None = None) -> Path:
    """Pareto chart of standardized effects |t|, with the t critical line at ``alpha``."""
    t = {k: abs(v) for k, v in fit.tvalues().items() if k != "Intercept"}
    names = sorted(t, key=t.get)
    tc = t_critical(fit, alpha)
    fig, ax = plt.subplots(figsize=(6.4, 0.28 * len(names) + 1.6))
    colors = ["tab:blue" if t[n] > tc else "0.65" for n in names]
    ax.barh(names, [t[n] for n in names], color=colors)
    ax.axvline(tc, color="tab:red", ls="--", lw=1.2, label=f"t crit = {tc:.2f} (alpha = {alpha:g}, df = {fit.results.df_resid:.0f})")
    ax.set_xlabel("standardized effect |t|")
    ax.set_title(title or f"Pareto of standardized effects ({fit.response}, n = {fit.n})", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def parity_xy(y: np.ndarray, p: np.ndarray, labels: Sequence | None, path: str | Path,
              target: float | None = None, title: str = "", response: str = "phi") -> Path:
    """Predicted ``p`` vs observed ``y`` [deg] with the 1:1 line; points labelled by ``labels``."""
    y, p = np.asarray(y, float), np.asarray(p, float)
    fig, ax = plt.subplots(figsize=(5.2, 5.0))
    lo, hi = min(y.min(), p.min()) - 1, max(y.max(), p.max()) + 1
    ax.plot([lo, hi], [lo, hi], color="0.4", lw=1, label="1:1")
    ax.scatter(y, p, s=22, color="tab:blue", zorder=3)
    if labels is not None:
        for yi, pi, r in zip(y, p, labels):
            ax.annotate(str(r), (yi, pi), fontsize=6.5, xytext=(3, 2), textcoords="offset points")
    if target is not None:
        ax.axvline(target, color="tab:green", ls=":", lw=1)
        ax.axhline(target, color="tab:green", ls=":", lw=1, label=f"experiment {target:g} deg")
    ax.set_xlim(lo, hi); ax.set_ylim(lo, hi)
    ax.set_xlabel(f"observed {response} [deg]"); ax.set_ylabel(f"predicted {response} [deg]")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _save(fig, path)


def parity(fit: Fit, path: str | Path, target: float | None = None, title: str | None = None) -> Path:
    """Predicted vs observed on the fitted runs, with the 1:1 line; points labelled by run id."""
    d = fit.data
    labels = [int(r) for r in d["run"]] if "run" in d.columns else None
    return parity_xy(d[fit.response].to_numpy(float), fit.predict(d), labels, path, target,
                     title or f"Parity: R2 = {fit.r2:.3f}, RMSE = {fit.rmse:.2f} deg (n = {fit.n})", fit.response)


def residual_plots(fit: Fit, path: str | Path, names: dict[str, str] | None = None) -> Path:
    """Residuals vs each factor and vs run order, in one figure."""
    d = fit.data
    r = fit.residuals()
    k = len(fit.factors)
    ncol = 3
    nrow = int(np.ceil((k + 1) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 2.6 * nrow), sharey=True)
    axes = np.atleast_1d(axes).ravel()
    order = d["run"].to_numpy() if "run" in d.columns else np.arange(1, len(d) + 1)
    panels = [(d[f].to_numpy(float), _label(fit, f, names) + " [coded]") for f in fit.factors]
    panels.append((order, "run order"))
    for ax, (x, lab) in zip(axes, panels):
        ax.axhline(0, color="0.5", lw=0.8)
        ax.scatter(x, r, s=14, color="tab:blue")
        ax.set_xlabel(lab, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[len(panels):]:
        ax.axis("off")
    for ax in axes[::ncol]:
        ax.set_ylabel("residual [deg]", fontsize=8)
    fig.suptitle(f"Residuals of {fit.response} (n = {fit.n}, RMSE = {fit.rmse:.2f} deg)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def contour(fit: Fit, path: str | Path, target: float | None = None, pair: Sequence[str] | None = None,
            limit: float | None = None, names: dict[str, str] | None = None) -> Path:
    """Surface over the two most significant factors (others at 0), with the ``target`` contour."""
    fx, fy = pair or most_significant_factors(fit, 2)
    lim = limit or float(np.abs(fit.data[fit.factors].to_numpy()).max())
    g = np.linspace(-lim, lim, 121)
    gx, gy = np.meshgrid(g, g)
    grid = pd.DataFrame({f: 0.0 for f in fit.factors}, index=range(gx.size))
    grid[fx], grid[fy] = gx.ravel(), gy.ravel()
    z = np.round(fit.predict(grid).reshape(gx.shape), 6)     # to 1e-6 deg: another CPU's last bit draws the same
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    cs = ax.contourf(gx, gy, z, levels=16, cmap="viridis")
    fig.colorbar(cs, ax=ax, label=f"predicted {fit.response} [deg]")
    lines = ax.contour(gx, gy, z, levels=cs.levels[::2], colors="white", linewidths=0.5)
    ax.clabel(lines, fontsize=7, fmt="%.0f")
    if target is not None and z.min() <= target <= z.max():
        tl = ax.contour(gx, gy, z, levels=[target], colors="red", linewidths=2.0)
        ax.clabel(tl, fontsize=8, fmt=f"{target:g}")
        ax.plot([], [], color="red", lw=2, label=f"experiment {target:g} deg")
    d = fit.data
    ax.scatter(d[fx], d[fy], s=14, color="k", marker="x", clip_on=False, label="runs (projected)")
    ax.legend(fontsize=8, loc="upper right", framealpha=0.85)
    others = [f for f in fit.factors if f not in (fx, fy)]
    ax.set_xlabel(_label(fit, fx, names) + " [coded]"); ax.set_ylabel(_label(fit, fy, names) + " [coded]")
    ax.set_title(f"{fit.response} surface, {', '.join(others)} = 0", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def write_all(fit: Fit, folder: str | Path, target: float | None = None, prefix: str = "",
              names: dict[str, str] | None = None, pareto_fit: Fit | None = None, alpha: float = 0.1) -> list[Path]:
    """All four figures into ``folder``; ``pareto_fit`` (e.g. the full model) for the Pareto chart."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    return [
        pareto(pareto_fit or fit, out / f"{prefix}pareto.png", alpha),
        parity(fit, out / f"{prefix}parity.png", target),
        residual_plots(fit, out / f"{prefix}residuals.png", names),
        contour(fit, out / f"{prefix}contour.png", target, names=names),
    ]


def _save(fig, path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    run_files.save_figure(fig, p, DPI)
    plt.close(fig)
    return p


def diagnosis_residuals_figure(outdir: str, report: dict[str, Any], ctx: dict[str, Any]) -> list[str]:
    """Residuals [response units] before/after vs each factor and run order, and normal QQ; PNG paths."""
    os.makedirs(outdir, exist_ok=True)
    sub = ctx["sub"]
    before = ctx["base_fit"].residuals()
    after = ctx["aug_fit"].residuals() if ctx["aug_fit"] is not None else None
    e = report["effect"]
    label = e["kind"] + (f" {','.join(e['factors'])}" if e.get("factors") else "") \
        + (f" run {e['runs'][0]}" if e.get("runs") else "")
    cols = list(report["factors"]) + ["order"]
    ncol = min(4, len(cols) + 1)
    nrow = int(math.ceil((len(cols) + 1) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 2.9 * nrow), squeeze=False)
    flat = axes.ravel()
    for ax, c in zip(flat, cols):
        x = sub[c].to_numpy(float)
        ax.axhline(0, color="0.6", lw=0.8)
        ax.plot(x, before, "o", mfc="none", mec="0.35", ms=6, label="quadratic")
        if after is not None:
            ax.plot(x, after, ".", color="C3", ms=7, label=f"+ {label}")
        ax.set_xlabel(c + (" (coded)" if c != "order" else " (run order)"))
        ax.set_ylabel(f"residual {report['response']}")
    ax = flat[len(cols)]
    for r, sty, name in ((before, dict(marker="o", mfc="none", mec="0.35", ls=""), "quadratic"),
                         (after, dict(marker=".", color="C3", ls=""), f"+ {label}")):
        if r is None:
            continue
        osm, osr = stats.probplot(r, dist="norm", fit=False)
        ax.plot(osm, osr, ms=6, label=name, **sty)
    ax.set_xlabel("normal quantile")
    ax.set_ylabel("ordered residual")
    ax.set_title("normal QQ", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    for ax in flat[len(cols) + 1:]:
        ax.axis("off")
    b, a = report["baseline"], report["augmented"]
    fig.suptitle(f"{os.path.basename(str(report.get('data', '')))}: effect {label}; loo_rmse "
                 f"{b['loo_rmse']:.3g} -> {a['loo_rmse']:.3g}, max |res| {b['max_abs']:.3g} -> {a['max_abs']:.3g}",
                 fontsize=9)
    fig.tight_layout()
    path = os.path.join(outdir, "residuals_before_after.png")
    run_files.save_figure(fig, path, 110)
    plt.close(fig)
    return [path]
