"""The PNG figures of a preset's report.md, drawn from its analysis (analysis.results.preset_analysis) and the fits
beside it: the YADE-EDEM parity, the Pareto chart, the contour and parity of the reduced surface, the best and worst
cross-sections, the residual diagnosis, every run's time series and the angle estimators of the runs that carry
frames.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from analysis.report import figures
from analysis.report.figures import diagnosis_residuals_figure
from analysis.report.runs_figures import _plt, _save, cross_section_sheet, parity_edem, timeseries_sheet
from analysis.results.preset_analysis import ESTIMATORS, PresetAnalysis
from analysis.results.surface_fit import ALPHA
from analysis.study.definition import Study


def estimators_figure(per_run: list[tuple[int, dict, float]], path: Path, reference: str | None = "EDEM (Table 2)") \
        -> Path:
    """The four angle estimators of each run (points, bars = SE) beside the paper's angle of the same design
    line (black bar, ``reference`` its legend); ``per_run``: (run, {estimator: {mean_deg, se_deg}}, paper's phi or
    NaN)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(per_run) + 2.5), 3.6))
    colours = {"free_surface": "tab:blue", "end_wall": "tab:red", "projected_image": "tab:green",
               "time_averaged": "tab:purple"}
    for i, (run, est, edem) in enumerate(per_run):
        for j, name in enumerate(ESTIMATORS):
            e = est.get(name, {})
            if e.get("mean_deg") is None:
                continue
            ax.errorbar(i + (j - 1.5) * 0.14, e["mean_deg"], yerr=e.get("se_deg") or 0.0, fmt="o", ms=4,
                        color=colours[name], capsize=2, label=name if i == 0 else None)
        if math.isfinite(edem):
            ax.plot([i - 0.32, i + 0.32], [edem, edem], color="black", lw=1.6, label=reference if i == 0 else None)
    ax.set_xticks(range(len(per_run)), [str(r) for r, _, _ in per_run])
    ax.set_xlabel("run")
    ax.set_ylabel("dynamic angle of repose [deg]")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, 1.17), frameon=False)
    fig.tight_layout()
    return _save(fig, path)


def draw_figures(pa: PresetAnalysis, study: Study, out: Path) -> dict[str, str]:
    """The report's PNGs into ``out`` from the analysis and the fits beside it; {key: file name}."""
    a, F = pa.record, {}
    names = {f.key: f.name for f in study.factors}
    target = a["target_deg"]
    if a["paper"]:
        p = parity_edem(pa.merged, out / "parity_yade_edem.png", target)
        if p:
            F["parity"] = p.name
    s = pa.surface
    if s.fit is not None:
        F["pareto"] = figures.pareto(s.full, out / "pareto_full_quadratic.png", ALPHA,
                                     title=f"Pareto, full quadratic on the YADE runs (n = {s.full.n})").name
        if s.fit.term_names:
            F["contour"] = figures.contour(s.fit, out / "contour.png", target, names=names).name
        F["fit_parity"] = figures.parity(s.fit, out / "fit_parity.png", target).name
    picks = [(p["label"], p["run"], p["phi"], study.directory / p["folder"]) for p in a["picks"]]
    p = cross_section_sheet(picks, out / "cross_sections_best_worst.png", target)
    if p:
        F["cross"] = p.name
    if "diagnosis" in pa.diagnoses:
        rep, ctx = pa.diagnoses["diagnosis"]
        F["diagnosis"] = os.path.basename(diagnosis_residuals_figure(str(out), rep, ctx)[0])
    F["timeseries"] = timeseries_sheet(pa.runs, study.directory, out / "timeseries_all_runs.png", target).name
    if a["inspection"] is not None:
        per_run = [(r["run"], {k: {"mean_deg": r["estimators"][k], "se_deg": r["se"][k]} for k in ESTIMATORS},
                    r["edem"]) for r in a["inspection"]["rows"]]
        estimators_figure(per_run, out / "estimators.png")
    return F
