"""The study report of one preset: this project's YADE results beside the paper's EDEM answers.

``write_report(study, preset)`` writes ``<study>/report/<preset>/report.md`` with its PNG
figures and a copy of the collected table (``results.csv``) in the same folder. It is
written with whatever finished runs exist (a partial report says so); the response
surface is skipped, with a sentence, when too few runs remain for the quadratic model.
Angles in degrees; coded factors x1..x5; physical values SI. No YADE.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from analysis.stats import paper

from analysis.results import runs_table as results

from analysis.study import run_files
from analysis.errors import InputError
from analysis.report.figures import diagnosis_residuals_figure
from analysis.report.run_inspection import default_out, inspect_run, is_current
from analysis.stats.response_surface import Fit, fit_quadratic, fit_terms, matrix_form, quadratic_terms, read_runs_csv, select_runs
from analysis.study.definition import Study, load_study
from analysis.stats.intervals import contiguous_ranges

ALPHA = 0.1                           # paper: terms with p > 0.1 neglected
PHASE_COLORS = {"settle": "0.85", "spinup": "#fde0b0", "measure": "#cfeccf"}


# ----------------------------------------------------------------------------- small helpers
def _f(v, fmt: str = ".2f", none: str = "-") -> str:
    """Format a number, '-' for None/NaN."""
    try:
        if v is None or not np.isfinite(float(v)):
            return none
    except (TypeError, ValueError):
        return str(v)
    return format(float(v), fmt)


def _p(v) -> str:
    if v is None or not np.isfinite(v):
        return "-"
    return f"{v:.3f}" if v >= 1e-3 else f"{v:.1e}"


def run_ranges(runs: Sequence[int]) -> str:
    """[2, 3, 4, 7] -> '2-4, 7'."""
    return ", ".join(contiguous_ranges(runs)) or "none"


def md_table(headers: Sequence[str], rows: Sequence[Sequence], align: str | None = None) -> list[str]:
    """Markdown table lines; ``align`` one char per column: l, r or c."""
    align = align or "l" + "r" * (len(headers) - 1)
    sep = {"l": "---", "r": "---:", "c": ":---:"}
    out = ["| " + " | ".join(map(str, headers)) + " |", "| " + " | ".join(sep[a] for a in align) + " |"]
    out += ["| " + " | ".join(str(c).replace("|", "/") for c in r) + " |" for r in rows]
    return out


def matrix_text(b0: float, b: np.ndarray, B: np.ndarray, name: str = "Phi") -> str:
    """The paper's matrix notation Phi = b0 + X'b + X'BX as an aligned text block."""
    k = len(b)
    lines = []
    for i in range(k):
        lead = f"{name} = {b0:.3f} + X' " if i == k // 2 else " " * len(f"{name} = {b0:.3f} + X' ")
        mid = " + X' " if i == k // 2 else "      "
        tail = " X" if i == k // 2 else "  "
        row = " ".join(f"{v:7.3f}" for v in B[i])
        lines.append(f"{lead}[{b[i]:7.3f} ]{mid}[{row} ]{tail}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- data
def load_table2(study: Study) -> pd.DataFrame:
    """The paper's Table 2 (EDEM): run, x1..x5, phi, phi_sd, sigma_pct, inconsistent."""
    return read_runs_csv(str(study.table_path()), "phi")


def merge_edem(df: pd.DataFrame, table2: pd.DataFrame) -> pd.DataFrame:
    """``df`` with the paper's columns edem_phi, edem_phi_sd, edem_sigma_pct, paper_star and diff = phi - edem_phi."""
    t = table2[["run", "phi", "phi_sd", "sigma_pct", "inconsistent"]].rename(columns={
        "phi": "edem_phi", "phi_sd": "edem_phi_sd", "sigma_pct": "edem_sigma_pct", "inconsistent": "paper_star"})
    out = df.merge(t, on="run", how="left")
    out["diff"] = out["phi"] - out["edem_phi"]
    return out


@dataclass
class SurfaceResult:
    """The quadratic fitted to this project's runs (None with ``why`` when it cannot be fitted).

    ``kept``: the same procedure with the paper-removed runs put back (None when none was removed
    or it cannot be fitted), so the report can show what leaving them out changed."""
    fit: Fit | None
    full: Fit | None
    excluded: dict[int, str]
    why: str = ""
    n_terms_full: int = 0
    kept: Fit | None = None


PAPER_REMOVED_WHY = ("inconsistent here, and the paper removed its run 21 from the statistics "
                     "('strongly numeric inconsistent')")


def paper_removed_exclusions(df: pd.DataFrame, runs: tuple[int, ...] = ()) -> dict[int, str]:
    """Runs the paper left out of its fit that are flagged inconsistent here too (same treatment).

    A run the paper removed but that is consistent here stays in the fit."""
    bad = df[df["run"].isin(list(runs)) & (df["status"] == "inconsistent") & np.isfinite(df["phi"])]
    return {int(r): PAPER_REMOVED_WHY for r in bad["run"]}


def fit_surface(df: pd.DataFrame, factors: list[str], alpha: float = ALPHA,
                paper_removed: tuple[int, ...] = ()) -> SurfaceResult:
    """Backward-eliminated quadratic on the non-failed runs with an angle (paper procedure).

    Inconsistent runs stay in, as the paper kept its * runs, except a run the paper removed from
    its statistics (``paper_removed``: the study's [paper] removed_runs, run 21) when it is inconsistent here too."""
    base = results.fit_exclusions(df)
    excl = {**base, **paper_removed_exclusions(df, paper_removed)}     # disjoint: those have an angle
    n_coef = 1 + len(quadratic_terms(factors))
    n = len(df) - len(excl)
    if n <= n_coef:
        return SurfaceResult(None, None, excl, f"The response surface is not fitted: {n} usable runs, and the full "
                             f"quadratic in {len(factors)} factors has {n_coef} coefficients (it needs at least "
                             f"{n_coef + 1} runs).", n_coef)
    data = df[["run"] + factors + ["phi"]].copy()
    try:
        fit = fit_quadratic(data, factors, "phi", alpha=alpha, exclude=sorted(excl))
        full = fit_terms(select_runs(data, sorted(excl)), quadratic_terms(factors), factors=factors,
                         excluded=sorted(excl))
    except InputError as exc:
        return SurfaceResult(None, None, excl, f"The response surface is not fitted: {exc}.", n_coef)
    kept = None
    if len(excl) > len(base):
        try:
            kept = fit_quadratic(data, factors, "phi", alpha=alpha, exclude=sorted(base))
        except InputError:
            pass
    return SurfaceResult(fit, full, excl, "", n_coef, kept)


def factor_ranking(fit: Fit) -> list[tuple[str, float, str]]:
    """(factor, largest |t| of a term containing it, that term), most significant first."""
    from analysis.stats.response_surface import term_factors
    t = {k: abs(v) for k, v in fit.tvalues().items() if k != "Intercept"}
    out = []
    for f in fit.factors:
        cand = [(v, k) for k, v in t.items() if f in term_factors(k)]
        v, k = max(cand) if cand else (0.0, "-")
        out.append((f, v, k))
    return sorted(out, key=lambda r: -r[1])


# ----------------------------------------------------------------------------- figures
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


def cross_section_sheet(picks: list[tuple[str, int, float, Path | None]], path: Path, target: float) -> Path | None:
    """Cross-section PNGs of the chosen runs side by side in one row: (a) best, then (b) worst (paper Fig. 2)."""
    if not picks:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(picks), figsize=(4.3 * len(picks), 4.9), squeeze=False)
    tags = {"best": "(a) best", "worst": "(b) worst"}
    for ax, (label, run, phi, png) in zip(axes[0], picks):
        ax.axis("off")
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
    fig.savefig(path, dpi=dpi)
    _plt().close(fig)
    return path


# ----------------------------------------------------------------------------- sections
@dataclass
class Context:
    """Everything the sections need."""
    study: Study
    preset: str
    df: pd.DataFrame            # results.collect, one row per design run
    m: pd.DataFrame             # df merged with the paper's Table 2
    table2: pd.DataFrame
    target: float
    surface: SurfaceResult
    comparison: paper.Comparison
    out: Path
    figures: dict[str, str] = field(default_factory=dict)

    @property
    def n_design(self) -> int:
        return len(self.df)

    @property
    def n_done(self) -> int:
        return int((self.df["status"] != "missing").sum())


def section_header(c: Context) -> list[str]:
    state = (f"**complete: {c.n_done} of {c.n_design} runs**" if c.n_done == c.n_design
             else f"**partial: {c.n_done} of {c.n_design} runs** (missing: {run_ranges(results.missing_runs(c.df))})")
    names = ", ".join(f"{f.key} = {f.name} [{f.unit}]" for f in c.study.factors)
    return [f"# {c.study.title}: YADE results, preset `{c.preset}`", "",
            state, "",
            f"Generated by `python3 -m analysis report --study {c.study.directory} --preset {c.preset}` from the run "
            f"summaries in `runs/{c.preset}/` (unfinished `.partial` folders and summaries failing their checksum are "
            "never used). The paper's values are its EDEM 2.3 results (Table 2) and its Eq. 13.", "",
            f"Coded factors: {names}. Response: dynamic angle of repose phi [deg]; experiment {c.target:g} deg; "
            f"sigma % = ({c.target:g} - phi) / {c.target:g} x 100.", ""]


def section_answers(c: Context) -> list[str]:
    """The paper's questions, its answers and this project's answers, side by side."""
    d = c.m[np.isfinite(c.m["phi"])]
    good = d[(d["sigma_pct"].abs() < 1.0) & (d["status"] != "failed")]
    here_best = ", ".join(f"{int(r.run)} ({r.phi:.2f} deg{', inconsistent' if r.status != 'ok' else ''})"
                          for r in good.itertuples()) or "none"
    s = c.surface
    if s.fit is not None and not s.fit.term_names:
        dom = f"none: no term is significant at p <= {ALPHA:g} (the reduced model is a constant)"
    elif s.fit is not None:
        rank = factor_ranking(s.fit)
        top = [f for f, v, _ in rank[:2]]
        dom = f"{top[0]} ({c.study.factor(top[0]).name}) and {top[1]} ({c.study.factor(top[1]).name})"
        agree = "agrees" if set(top) == set(c.study.paper["dominant_factors"]) else "does **not** agree"
        dom += f": {agree} with the paper"
    else:
        dom = "not answered yet (no response surface, see below)"
    fin = c.m[c.m["status"] != "missing"]
    bad = fin["status"].isin(["inconsistent", "failed"])
    stars_here = fin[(fin["paper_star"] == 1) & bad]["run"].astype(int).tolist()
    stars = c.table2.loc[c.table2["inconsistent"] == 1, "run"].astype(int).tolist()
    rows = [["Which parameters dominate the angle?", "static friction x3 and rolling friction x4 (Eq. 13)", dom],
            ["Which runs reproduce 52.6 deg within 1 %?", "runs 16, 20, 25", here_best],
            ["Which runs are inconsistent?", f"runs {', '.join(map(str, stars))} (*)",
             f"{int(bad.sum())} of {len(fin)} finished runs inconsistent or failed; among them the paper's * runs "
             f"{', '.join(map(str, stars_here)) or 'none'}"]]
    return ["## The paper's questions, its answers and ours", ""] + md_table(
        ["question", "paper (EDEM)", f"this project (YADE, preset {c.preset})"], rows, "lll") + [""]


def section_table2(c: Context) -> list[str]:
    m = c.m
    rows = []
    for r in m.itertuples():
        yade = f"{r.phi:.2f} ± {_f(r.phi_sd)}" if np.isfinite(r.phi) else "-"
        edem = f"{r.edem_phi:.2f} ± {r.edem_phi_sd:.2f}" if np.isfinite(r.edem_phi) else "-"
        xs = " ".join(f"{getattr(r, k):+.3f}" for k in c.study.factor_keys)
        rows.append([f"{r.run}{'*' if r.paper_star == 1 else ''}", xs, r.status, yade, _f(r.sigma_pct),
                     edem, _f(r.edem_sigma_pct), _f(r.diff, "+.2f")])
    d = m[np.isfinite(m["phi"]) & np.isfinite(m["edem_phi"])]
    lines = ["## Table 2 reproduced: YADE beside EDEM", "",
             f"phi ± sd: mean and standard deviation of the free-surface angle over the measuring phase. The paper's "
             f"printed sigma column corresponds to an experimental angle of 52.56 deg, not the stated 52.6 "
             f"(see `analysis/stats/error_metrics.py`); the YADE sigma uses {c.target:g}. diff = YADE - EDEM.", ""]
    lines += md_table(["run", "x1..x5 (coded)", "status here", "YADE phi [deg]", "YADE sigma [%]",
                       "EDEM phi [deg]", "EDEM sigma [%] (printed)", "diff [deg]"], rows, "llllrlrr")
    if len(d) >= 2:
        diff = d["diff"].to_numpy(float)
        r = float(np.corrcoef(d["phi"], d["edem_phi"])[0, 1]) if len(d) >= 3 and d["phi"].std() > 0 else float("nan")
        lines += ["", f"Over the {len(d)} runs with an angle: mean diff {diff.mean():+.2f} deg, RMS diff "
                  f"{np.sqrt(np.mean(diff ** 2)):.2f} deg, largest |diff| {np.abs(diff).max():.2f} deg "
                  f"(run {int(d['run'].iloc[int(np.argmax(np.abs(diff)))])}), Pearson r(YADE, EDEM) = {_f(r, '.3f')}; "
                  f"{int((np.abs(diff) <= d['edem_phi_sd'].to_numpy()).sum())} runs within the EDEM run's own sd."]
    return lines + [""] + section_residual(c) + section_inconsistent(c)


def section_residual(c: Context) -> list[str]:
    """diff = YADE - EDEM regressed on each coded factor (analysis.results.residual_loop)."""
    from analysis.results.residual_loop import regress_residual
    d = c.m[np.isfinite(c.m["phi"]) & np.isfinite(c.m["edem_phi"])]
    if len(d) < 3:
        return []
    frame = d[["run"] + c.study.factor_keys].copy()
    frame["res_here"] = d["diff"].to_numpy(float)
    reg = regress_residual(frame, "here", c.study.factor_keys)
    rows = [[k, f"{v['slope']:+.2f} ± {v['se']:.2f}", _p(v["p"]), _p(v["p_holm"]),
             ", ".join(v["aliased_with"]) or "-"] for k, v in sorted(reg["single"].items())]
    lines = ["### The residual YADE - EDEM against the factors", "",
             f"Mean residual {reg['mean']:+.2f} ± {reg['mean_se']:.2f} deg over {reg['n']} runs. Each factor alone "
             "(OLS slope in deg per coded unit; p Holm-adjusted over the factors; 'aliased' = the factor's column "
             "cannot be told from another's over these runs, |r| > 0.95). A slope says YADE's response to that "
             "factor differs from EDEM's: the lead to a model difference (`python3 -m analysis loop`).", ""]
    lines += md_table(["factor", "slope [deg/coded]", "p", "p (Holm)", "aliased with"], rows, "lrrrl")
    if reg["constant_factors"]:
        lines += ["", f"Not estimable (constant over these runs): {', '.join(reg['constant_factors'])}."]
    return lines + [""]


def section_inconsistent(c: Context) -> list[str]:
    m = c.m
    star = m[m["paper_star"] == 1]
    rows = [[f"{int(r.run)}*", r.status, r.reason or "-"] for r in star.itertuples()]
    extra = m[(m["paper_star"] != 1) & m["status"].isin(["inconsistent", "failed"])]
    rows += [[f"{int(r.run)}", r.status, r.reason or "-"] for r in extra.itertuples()]
    lines = ["### Inconsistent runs: the paper's * runs, and runs flagged here", "",
             "The paper marks its * runs for 'complete particle slipping at wall and so much cohesion between "
             "particles' (run 21: 'strongly numeric inconsistent', removed from its statistics). Here a run is "
             "'inconsistent' when its health checks raise a flag (bed slips on the wall, no steady state, bed not "
             "settled, unreadable free surface) and 'failed' when it stopped.", ""]
    lines += md_table(["run", "status here", "flags here"], rows, "lll")
    same = [int(r.run) for r in star.itertuples() if r.status in ("inconsistent", "failed")]
    lines += ["", f"Paper's * runs inconsistent or failed here too: {', '.join(map(str, same)) or 'none'} "
              f"({len(same)} of {len(star)}; {int((star['status'] == 'missing').sum())} not available).", ""]
    return lines


def _coef_table(c: Context) -> list[str]:
    s = c.surface
    mine = paper.matrix_entries(*matrix_form(s.fit), factors=s.fit.factors)
    printed = paper.matrix_entries(paper.EQ13_B0, paper.EQ13_B, paper.EQ13_BB)
    refit = {r["term"]: r for r in c.comparison.rows}
    rows = []
    for term, v in mine.items():
        rows.append([f"`{term}`", f"{v:.3f}", _p(s.fit.pvalues.get(term)), f"{printed.get(term, float('nan')):.3f}",
                     f"{refit[term]['refit']:.3f}" if term in refit else "-",
                     _p(refit[term]["refit_p"]) if term in refit else "-"])
    return md_table(["term (matrix entry)", "YADE fit", "p", "Eq. 13 printed", "refit of Table 2", "p"], rows)


def section_surface(c: Context) -> list[str]:
    s = c.surface
    lines = ["## Response surface fitted to the YADE results", ""]
    miss = [r for r, why in s.excluded.items() if why.startswith("missing")]
    excl = "; ".join([f"run {r}: {why}" for r, why in sorted(s.excluded.items()) if r not in miss] +
                     ([f"missing runs {run_ranges(miss)} (reasons under Provenance)"] if miss else [])) or "none"
    lines += [f"Procedure (the paper's): OLS on the full quadratic in x1..x5 ({s.n_terms_full} coefficients), "
              f"backward elimination of the term with the largest p > {ALPHA:g}, one at a time. Runs flagged "
              "'inconsistent' stay in the fit, as the paper kept its * runs, except run 21 when it is inconsistent "
              "here too: the paper removed its run 21 from the statistics, and Eq. 13 and the refit of Table 2 are "
              "fitted without it. Failed runs and runs without an angle are excluded. "
              f"Excluded here: {excl}.", ""]
    if s.fit is None:
        return lines + [s.why, ""]
    f, cf = s.fit, c.comparison.refit
    lines += [f"Fitted on n = {f.n} runs; {len(f.term_names)} terms kept.", "", "```",
              "YADE (this project):", matrix_text(*matrix_form(f), name="Phi_YADE"), "",
              "Eq. 13 (paper, printed):", matrix_text(paper.EQ13_B0, paper.EQ13_B, paper.EQ13_BB, name="Phi_DEM"), "",
              "Refit of the paper's Table 2 by the same procedure (run 21 excluded):",
              matrix_text(*matrix_form(cf), name="Phi_T2"), "```", ""]
    lines += ["X = (x1, ..., x5)' coded; B symmetric, off-diagonal entries are half the interaction coefficients.", ""]
    lines += _coef_table(c) + [""]
    r2_13 = next((r["r2"] for r in c.comparison.r2_rows if r["what"] == "printed Eq. 13"
                  and r["runs"].startswith("27")), float("nan"))
    fit_rows = [["YADE fit (this project)", f.n, f"{f.r2:.3f}", f"{f.r2_adj:.3f}", f"{f.r2_pred:.3f}",
                 _p(f.lack_of_fit_p), f"{f.rmse:.2f}"],
                ["Eq. 13 as printed, on Table 2 (27 runs)", 27, f"{r2_13:.3f} (claimed {paper.EQ13_R2_CLAIMED})",
                 "-", "-", "-", "-"],
                ["refit of Table 2", cf.n, f"{cf.r2:.3f}", f"{cf.r2_adj:.3f}", f"{cf.r2_pred:.3f}",
                 _p(cf.lack_of_fit_p), f"{cf.rmse:.2f}"]]
    if s.kept is not None:
        k = s.kept
        back = ", ".join(str(r) for r, w in sorted(s.excluded.items()) if w == PAPER_REMOVED_WHY)
        fit_rows.insert(1, [f"YADE fit with run {back} kept ({len(k.term_names)} terms: "
                            f"{', '.join(k.term_names) or 'intercept only'})", k.n, f"{k.r2:.3f}", f"{k.r2_adj:.3f}",
                            f"{k.r2_pred:.3f}", _p(k.lack_of_fit_p), f"{k.rmse:.2f}"])
    d = c.m[np.isfinite(c.m["phi"]) & ~c.m["run"].isin(list(s.excluded))]
    if len(d) > 1:
        p13 = paper.eq13_predict(d)
        fit_rows.append(["Eq. 13 as printed, predicting the YADE angles", len(d), f"{paper.r2(d['phi'], p13):.3f}",
                         "-", "-", "-", f"{np.sqrt(np.mean((d['phi'] - p13) ** 2)):.2f}"])
    lines += md_table(["model", "n", "R2", "adj. R2", "pred. R2 (PRESS)", "lack of fit p", "RMSE [deg]"],
                      fit_rows, "lrrrrrr")
    lines += ["", "Lack of fit: F test against pure error from the two centre runs (1 df), '-' when not estimable.",
              ""]
    return lines + section_ranking(c)


def section_ranking(c: Context) -> list[str]:
    f = c.surface.fit
    t = sorted(((k, v) for k, v in f.tvalues().items() if k != "Intercept"), key=lambda kv: -abs(kv[1]))
    rank = factor_ranking(f)
    lines = ["### Significant factors, ranked by |t|", ""]
    if not t:
        return lines + [f"No term is significant at p <= {ALPHA:g}: the reduced model is the mean alone, so this "
                        "data cannot confirm the paper's conclusion that static and rolling friction dominate.", ""]
    lines += md_table(["rank", "factor", "parameter", "largest |t|", "in term"],
                      [[i + 1, f_, c.study.factor(f_).name, f"{v:.2f}", f"`{k}`"] for i, (f_, v, k) in enumerate(rank)])
    lines += ["", "Terms of the reduced model by |t|: " + ", ".join(f"`{k}` ({v:+.2f})" for k, v in t) + ".", ""]
    top = {r[0] for r in rank[:2]}
    dominant = set(c.study.paper["dominant_factors"])
    verdict = ("agrees with" if top == dominant else
               "partly agrees with" if top & dominant else "does not agree with")
    lines += [f"The two dominant factors here are {' and '.join(sorted(top))}: this {verdict} the paper's conclusion "
              "that static friction (x3) and rolling friction (x4) are the parameters that most influence the "
              "angle.", ""]
    return lines


def section_calibration(c: Context, n_starts: int) -> tuple[list[str], object]:
    from analysis.stats.calibration import calibrate
    lines = [f"## Calibrated parameter sets (surface = {c.target:g} deg)", ""]
    if c.surface.fit is None:
        return lines + ["Not available: no response surface was fitted.", ""], None
    cal = calibrate(c.surface.fit, c.target, "alpha", n_starts, c.study.seed, check_runs=tuple(c.study.paper["best_runs"]),
                    study=c.study)
    if not cal.reachable:
        return lines + [f"No parameter set inside |x_i| <= {cal.bound:.3f} is predicted to give {c.target:g} deg.",
                        ""], cal
    keys = c.study.factor_keys
    names = [f.name for f in c.study.factors]

    def rows(df: pd.DataFrame, top: int):
        out = []
        for r in df.head(top).itertuples():
            out.append([" ".join(f"{getattr(r, k):+.3f}" for k in keys)] +
                       [f"{getattr(r, n):.4g}" for n in names] +
                       [f"{r.distance:.3f}", f"{r.pred:.2f}", f"[{r.pi_low:.1f}, {r.pi_high:.1f}]"])
        return out

    head = ["x1..x5 (coded)"] + [f"{f.name} [{f.unit}]" for f in c.study.factors] + ["|x|", "pred [deg]", "95 % PI"]
    lines += [f"Search box |x_i| <= {cal.bound:.3f} (coded), {n_starts} random starts (seed {c.study.seed}). "
              "Closest to the design centre (local minima of |x| on the level set):", ""]
    lines += md_table(head, rows(cal.nearest, 5)) + ["", "Narrowest 95 % prediction interval on the level set:", ""]
    lines += md_table(head, rows(cal.narrowest, 3)) + [""]
    if len(cal.checks):
        lines += ["The paper's best runs (16, 20, 25) on this surface:", ""]
        lines += md_table(["run", "YADE phi [deg]", "surface [deg]", "95 % PI", f"{c.target:g} in PI"],
                          [[int(r.run), f"{r.phi:.2f}", f"{r.pred:.2f}", f"[{r.pi_low:.1f}, {r.pi_high:.1f}]",
                            "yes" if r.target_in_pi else "no"] for r in cal.checks.itertuples()]) + [""]
    return lines, cal


def _confirm_rows(c: Context, conf: pd.DataFrame, fit) -> list[list[str]]:
    from analysis.stats.calibration import prediction_interval
    rows = []
    for _, r in conf.iterrows():
        if r["status"] == "missing" or not np.isfinite(r["phi"]):
            rows.append([r["description"], r["status"], "-", "-", "-", "-", r["reason"] or "-"])
            continue
        if fit is not None:
            pi = prediction_interval(fit, pd.DataFrame([r[c.study.factor_keys]]).astype(float))
            pred = f"{pi['pred'].iloc[0]:.2f} [{pi['pi_low'].iloc[0]:.1f}, {pi['pi_high'].iloc[0]:.1f}]"
            inside = "yes" if pi["pi_low"].iloc[0] <= r["phi"] <= pi["pi_high"].iloc[0] else "no"
        else:
            pred, inside = "no surface", "-"
        rows.append([r["description"], r["status"], f"{r['phi']:.2f} ± {_f(r['phi_sd'])}",
                     f"{r['phi'] - c.target:+.2f}", pred, inside, r["reason"] or "-"])
    return rows


def _replicate_lines(c: Context, conf: pd.DataFrame) -> list[str]:
    """The mean of each set's replicates (confirmKK, confirmKKr02, ...) and its standard error, when a set
    has more than one run."""
    means = results.replicate_means(conf)
    means = means[means["n"] > 1]
    if not len(means):
        return []
    rows = [[f"set {int(m.set)}", str(int(m.n)), f"{m.phi_mean:.2f}", f"{m.phi_se:.2f}",
             f"{m.phi_mean - c.target:+.2f}", f"{m.run_se_mean:.2f}"] for m in means.itertuples()]
    return ["Replicates of a set differ only in seed (fill and sampling): their mean, and the standard error "
            "of that mean from their spread (sd / sqrt(n)); the last column is the runs' own mean SE.", ""] + \
        md_table(["set", "runs", "mean phi [deg]", "SE of mean [deg]", f"mean - {c.target:g}", "mean run SE [deg]"],
                 rows, "lrrrrr") + [""]


def section_confirmation(c: Context) -> list[str]:
    conf = results.confirmation_runs(c.study.directory, c.preset, c.target)
    heads = ["run", "status", "YADE phi [deg]", f"phi - {c.target:g}", "surface prediction [95 % PI]", "in PI",
             "flags"]
    lines = ["## Confirmation runs", ""]
    if not len(conf):
        lines += [f"No confirmation run has been done yet: there is no `runs/{c.preset}/confirmNN/` folder. "
                  "A calibrated set above is a prediction of the surface, not yet a checked result.", ""]
    else:
        lines += md_table(heads, _confirm_rows(c, conf, c.surface.fit), "lllrlcl") + [""]
        lines += _replicate_lines(c, conf)
    tr = results.confirmation_runs(c.study.directory, c.preset, c.target, prefix="transfer")
    if len(tr):
        lines += ["### EDEM's calibration carried into YADE (`make transfer`)", "",
                  "The set(s) calibrated on the refit of the paper's Table 2 (EDEM, run 21 excluded) at "
                  f"{c.target:g} deg, simulated with this preset's YADE model: the angle YADE gives with the "
                  "parameters EDEM's study would recommend. Prediction = the Table 2 refit's.", ""]
        lines += md_table(heads, _confirm_rows(c, tr, c.comparison.refit), "lllrlcl") + [""]
    return lines

# ----------------------------------------------------------------------------- residual diagnosis
DIAG_SEED = 0          # seed of diagnose's Monte-Carlo calibration (the CLI's default)
DIAG_MC = 4000         # its draws (the CLI's default)


def diagnosis_frame(df: pd.DataFrame, factors: list[str], exclude: Sequence[int] | None = None) -> pd.DataFrame:
    """Runs to diagnose (run, x.., phi), with ``order`` = the order they were run in.

    Run order is the rank of each summary's date (ties: run id) among the runs kept. ``exclude``:
    run ids left out (default: failed runs and runs without an angle, as in :func:`fit_surface`)."""
    excl = list(results.fit_exclusions(df)) if exclude is None else list(exclude)
    d = df[~df["run"].isin(excl)].copy()
    d = d.sort_values(["date", "run"], kind="stable")
    d["order"] = np.arange(1, len(d) + 1, dtype=float)
    return d.sort_values("run")[["run"] + factors + ["phi", "order"]].reset_index(drop=True)


def _diag_row(label: str, rep: dict) -> list:
    e, b, a = rep["effect"], rep["baseline"], rep["augmented"]
    what = e["kind"] + (f" {', '.join(e['factors'])}" if e.get("factors") else "") \
        + (f" (run {', '.join(map(str, e['runs']))})" if e.get("runs") else "") \
        + (f" at {e['level']:+.3g}" if e.get("level") is not None else "")
    return [label, rep["n_runs"], what, _p(e.get("p_value")), f"{b['rmse']:.2f} -> {a['rmse']:.2f}",
            f"{b['loo_rmse']:.2f} -> {a['loo_rmse']:.2f}", f"{b['max_abs']:.2f} -> {a['max_abs']:.2f}"]


def section_diagnosis(c: Context, with_figures: bool = True) -> list[str]:
    """``analysis diagnose`` on the YADE runs beside the same search on the paper's Table 2.

    Writes ``diagnosis.json`` (and ``residuals_before_after.png``) into the report folder when
    enough runs exist for the full quadratic to be fitted and tested."""
    from analysis.stats.diagnosis import min_runs, run_diagnosis
    import json
    k = len(c.study.factor_keys)
    need = min_runs(k)
    lines = ["## Residual diagnosis: what the quadratic cannot hold", "",
             "`python3 -m analysis diagnose` on the runs the surface is fitted on (run order = the order the runs "
             "finished): the full quadratic with the paper's elimination, then a search of its residuals for a "
             "cubic term, a threshold (regime change), drift with run order, an outlier run or an effect the design "
             "aliases with a model term, each by an added-variable t test calibrated by Monte Carlo to a "
             "family-wise error of 5 %; the winner is added only if the leave-one-out RMSE drops. Errors in deg, "
             "before -> after, on the same runs.", ""]
    t2 = c.table2[["run"] + c.study.factor_keys + ["phi"]].copy()
    rows = [_diag_row("paper's Table 2 (EDEM), all runs", run_diagnosis(t2, "phi", (), 0.05, DIAG_MC, DIAG_SEED,
                                                                         where="table2.csv")[0]),
            _diag_row("paper's Table 2, run 21 excluded", run_diagnosis(t2, "phi", tuple(c.study.paper["removed_runs"]), 0.05,
                                                                        DIAG_MC, DIAG_SEED, where="table2.csv")[0])]
    fitted = diagnosis_frame(c.df, c.study.factor_keys, list(c.surface.excluded))
    everything = diagnosis_frame(c.df, c.study.factor_keys)
    sets = [("diagnosis", fitted, f"YADE (this project, preset `{c.preset}`), the runs the surface is fitted on")]
    if len(everything) > len(fitted):
        back = run_ranges(sorted(set(everything["run"]) - set(fitted["run"])))
        sets.append(("diagnosis_all_runs", everything, f"YADE, all runs (run {back} kept)"))
    why, reps = "", {}
    for stem, d, label in sets:
        if len(d) < need:
            continue
        try:
            rep, ctx = run_diagnosis(d, "phi", (), 0.05, DIAG_MC, DIAG_SEED, where=f"YADE runs, preset {c.preset}")
        except InputError as exc:        # e.g. the runs done so far cannot separate the quadratic's terms
            why = why or str(exc)
            continue
        rep["data"] = f"results.csv (preset {c.preset}, {len(d)} runs: {run_ranges(list(d['run']))})"
        rows.insert(len(reps), _diag_row(label, rep))
        reps[stem] = rep
        run_files.write_text_atomic(str(c.out / f"{stem}.json"), json.dumps(run_files.json_safe(rep), indent=1) + "\n")
        if stem == "diagnosis" and with_figures:
            c.figures["diagnosis"] = os.path.basename(diagnosis_residuals_figure(str(c.out), rep, ctx)[0])
    stale = [f"{stem}.json" for stem in ("diagnosis", "diagnosis_all_runs") if stem not in reps]
    for name in stale + (["residuals_before_after.png"] if "diagnosis" not in reps else []):
        (c.out / name).unlink(missing_ok=True)              # from an earlier report of another run set
    lines += md_table(["data", "n", "effect found", "p (family-wise)", "RMSE", "leave-one-out RMSE", "max abs residual"],
                      rows, "lrllrrr")
    mine = reps.get("diagnosis")
    if mine is None:
        lines += ["", (f"The YADE runs are not diagnosed yet: {why}." if why else
                       f"The YADE runs are not diagnosed yet: {len(fitted)} usable runs, the search needs at least "
                       f"{need} (the full quadratic in {k} factors has {need - 2} coefficients)."), ""]
        return lines
    e = mine["effect"]
    lines += ["", f"YADE: {e.get('detail', e['kind'])}.", "",
              "Candidates tested (best of each kind): " + "; ".join(
                  f"{s['kind']} {s['best']['name']} p = {_p(s['p_family'])}" for s in mine["candidates"] if "best" in s)
              + ". Full record: [diagnosis.json](diagnosis.json).", ""]
    if "diagnosis_all_runs" in reps:
        a = reps["diagnosis_all_runs"]["effect"]
        lines += [f"YADE, all runs: {a.get('detail', a['kind'])}. Record: "
                  "[diagnosis_all_runs.json](diagnosis_all_runs.json).", ""]
    return lines


def _picks(c: Context) -> list[tuple[str, int, float, Path | None]]:
    d = c.df[np.isfinite(c.df["phi"]) & c.df["status"].isin(["ok", "inconsistent"])].copy()
    if not len(d):
        return []
    d["err"] = (d["phi"] - c.target).abs()
    d = d.sort_values("err")
    k = 2 if len(d) >= 4 else 1
    best, worst = d.head(k), d.tail(k).iloc[::-1]
    out = []
    for label, part in (("best", best), ("worst", worst)):
        for r in part.itertuples():
            png = c.study.directory / r.folder / "cross_section.png"
            out.append((label, int(r.run), float(r.phi), png if png.is_file() else None))
    return out


def make_figures(c: Context) -> None:
    from analysis.report import figures
    out = c.out
    names = {f.key: f.name for f in c.study.factors}
    p = parity_edem(c.m, out / "parity_yade_edem.png", c.target)
    if p:
        c.figures["parity"] = p.name
    if c.surface.fit is not None:
        c.figures["pareto"] = figures.pareto(c.surface.full, out / "pareto_full_quadratic.png", ALPHA,
                                             title=f"Pareto, full quadratic on the YADE runs (n = {c.surface.full.n})").name
        if c.surface.fit.term_names:
            c.figures["contour"] = figures.contour(c.surface.fit, out / "contour.png", c.target, names=names).name
        c.figures["fit_parity"] = figures.parity(c.surface.fit, out / "fit_parity.png", c.target).name
    picks = _picks(c)
    p = cross_section_sheet(picks, out / "cross_sections_best_worst.png", c.target)
    if p:
        c.figures["cross"] = p.name
        c.figures["_picks"] = picks
    c.figures["timeseries"] = timeseries_sheet(c.df, c.study.directory, out / "timeseries_all_runs.png", c.target).name


def section_figures(c: Context) -> list[str]:
    F = c.figures
    lines = ["## Figures", ""]
    if "parity" in F:
        lines += [f"![YADE vs EDEM per run]({F['parity']})", "",
                  "YADE vs EDEM per run: labels are run ids, circled = the paper's * runs, marker = status here.", ""]
    if "pareto" in F:
        lines += [f"![Pareto]({F['pareto']})", "", "Standardized effects |t| of the full quadratic (before "
                  f"elimination); dashed = t critical at p = {ALPHA:g}.", ""]
    if "contour" in F:
        from analysis.report.figures import most_significant_factors
        pair = most_significant_factors(c.surface.fit, 2)
        lines += [f"![contour]({F['contour']})", "", f"Reduced surface over the two dominant factors here "
                  f"({', '.join(pair)}), the others at 0; red = the {c.target:g} deg contour.", ""]
    if "fit_parity" in F:
        lines += [f"![fit parity]({F['fit_parity']})", "", "Reduced surface vs the YADE angles it was fitted on.", ""]
    if "cross" in F:
        picks = F["_picks"]
        links = ", ".join(f"[run {run}]({os.path.relpath(png, c.out)})" for _, run, _, png in picks if png)
        lines += [f"![cross sections]({F['cross']})", "",
                  f"Cross-sections at the end of the run, like the paper's Figure 2: (a) closest to {c.target:g} deg, "
                  f"(b) farthest. Originals: {links or 'none'}.", ""]
    if "diagnosis" in F:
        lines += [f"![residual diagnosis]({F['diagnosis']})", "", "Residuals of the quadratic (open circles) and "
                  "of the quadratic plus the effect the diagnosis found (red) against each coded factor and the run "
                  "order, and their normal QQ plot.", ""]
    if "timeseries" in F:
        lines += [f"![time series]({F['timeseries']})", "", "Free-surface angle (blue) and centre-of-mass angle "
                  "(grey) of every run; shaded: settle (grey), spin-up (orange), measure (green); red = the run's "
                  "mean.", ""]
    return lines


ESTIMATORS = ("free_surface", "end_wall", "projected_image", "time_averaged")


def estimators_figure(per_run: list[tuple[int, dict, float]], path: Path) -> Path:
    """The four angle estimators of each run (points, bars = SE) beside EDEM's angle of the same design
    line (black bar); ``per_run``: (run, inspect.json's 'estimators', EDEM phi or NaN)."""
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
            ax.plot([i - 0.32, i + 0.32], [edem, edem], color="black", lw=1.6, label="EDEM (Table 2)" if i == 0 else None)
    ax.set_xticks(range(len(per_run)), [str(r) for r, _, _ in per_run])
    ax.set_xlabel("run")
    ax.set_ylabel("dynamic angle of repose [deg]")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, 1.17), frameon=False)
    fig.tight_layout()
    return _save(fig, path)


def section_inside_runs(c: Context, with_figures: bool = True) -> list[str]:
    """Runs that carry frames: their animation, flow figure and angle estimators (analysis.report.run_inspection,
    made here when missing or older than the run's frames, if ``with_figures``), one table row each."""
    rows, per_run = [], []
    edem = dict(zip(c.table2["run"].astype(int), c.table2["phi"].astype(float)))
    for r in c.df.itertuples():
        run_dir = str(c.study.directory / r.folder)
        if r.status in ("missing", "failed") or not os.path.exists(os.path.join(run_dir, "frames.npz")):
            continue
        out = default_out(run_dir, c.preset) if c.out == c.study.directory / "report" / c.preset \
            else str(c.out / "inspect" / os.path.basename(run_dir))
        if with_figures and not is_current(run_dir, out):
            inspect_run(run_dir, out)
        js = os.path.join(out, "inspect.json")
        if not os.path.exists(js):
            continue
        with open(js, encoding="utf-8") as f:
            res = json.load(f)
        e, fl = res["estimators"], res["flow"]
        per_run.append((int(r.run), e, edem.get(int(r.run), math.nan)))

        def deg(name):
            v = e.get(name, {}).get("mean_deg")
            return "-" if v is None else f"{v:.2f}"
        rel = os.path.relpath(out, c.out)
        links = f"[flow]({rel}/flow.png)" + (f", [animation]({rel}/animation.gif)" if "animation.gif" in res["files"] else "")
        depth = fl.get("flowing_layer_depth_dp")
        vel = fl.get("surface_velocity_m_s")
        rows.append([str(int(r.run)), deg("free_surface"), deg("end_wall"), deg("projected_image"), deg("time_averaged"),
                     "-" if depth is None else f"{depth:.2f}", "-" if vel is None else f"{vel:.3f}",
                     f"{fl.get('wall_rotation_ratio', float('nan')):.2f}", links])
    if not rows:
        return []
    lines = ["## Inside the runs", "",
             "Runs that carry frames (`frames.npz`): the angle by four estimators on the measuring frames "
             "(`analysis/model/angle_methods.py`; free_surface is the reported one, docs/angle_measurement.md), the "
             "flowing layer's depth at mid-chord in particle diameters, the surface velocity [m/s] and the wall "
             "layer's rotation over the drum's (`analysis/model/flow_field.py`), with each run's velocity figure and "
             "animation. Remake one with `python3 -m analysis inspect --run runs/<preset>/runNN`.", ""]
    lines += md_table(["run", "free_surface", "end_wall", "projected_image", "time_averaged", "layer [d_p]",
                       "surface v", "wall", "figures"], rows, "rrrrrrrrl")
    if with_figures:
        estimators_figure(per_run, c.out / "estimators.png")
    if (c.out / "estimators.png").exists():
        lines += ["", "![angle estimators per run](estimators.png)", "",
                  "Each run's angle by the four estimators (bars: SE of the mean over the measuring frames; the "
                  "time-averaged interface is one value) and EDEM's angle of the same design line (black)."]
    return lines + [""]


def section_provenance(c: Context) -> list[str]:
    d = c.df[c.df["status"] != "missing"]

    def uniq(col: str) -> str:
        v = sorted({str(x) for x in d[col] if str(x) not in ("", "nan")})
        return ", ".join(v) or "-"

    lines = ["## Provenance", ""]
    if len(d):
        dates = sorted(x for x in d["date"] if x)
        wall = float(np.nansum(d["wall_time_s"]))
        rows = [["preset", c.preset], ["study seed", str(c.study.seed)], ["run seeds", uniq("seed").replace(".0", "")],
                ["YADE version", uniq("yade_version")], ["dates", f"{dates[0]} .. {dates[-1]}" if dates else "-"],
                ["hosts", uniq("host")], ["machine", uniq("machine")],
                ["threads per run", uniq("threads").replace(".0", "")],
                ["particles", uniq("n_particles").replace(".0", "")],
                ["time step dt [s]", f"{np.nanmin(d['dt']):.3g} .. {np.nanmax(d['dt']):.3g}"],
                ["steps, total", f"{int(np.nansum(d['steps'])):,}"],
                ["wall time, total", f"{wall:.0f} s ({wall / 3600:.2f} h) over {len(d)} runs"]]
        lines += md_table(["item", "value"], rows, "ll")
    else:
        lines += ["No finished run yet."]
    bad = c.df[c.df["status"].isin(["missing", "failed"])]
    if len(bad):
        lines += ["", "Missing or failed runs:", ""]
        lines += [f"- run {int(r.run)}: {r.status}: {r.reason or '-'}" for r in bad.itertuples()]
    lines += ["", "Collected table: [results.csv](results.csv). The paper-only comparison (Eq. 13 vs its own "
              "Table 2) is in `report/paper/`.", ""]
    return lines


# ----------------------------------------------------------------------------- entry
def build_context(study_dir: str | Path, preset: str, out_dir: str | Path | None = None) -> Context:
    study = load_study(study_dir)
    df = results.collect(study_dir, preset)
    target = float(study.experiment["dynamic_angle_deg"])
    table2 = load_table2(study)
    out = Path(out_dir) if out_dir else study.directory / "report" / preset
    return Context(study, preset, df, merge_edem(df, table2), table2, target,
                   fit_surface(df, study.factor_keys, paper_removed=tuple(study.paper["removed_runs"])),
                   paper.compare(table2), out)


def write_report(study_dir: str | Path, preset: str, out_dir: str | Path | None = None,
                 n_starts: int = 100, with_figures: bool = True) -> Path:
    """Write ``report.md`` (+ PNGs, results.csv) for ``preset``; returns the report path."""
    c = build_context(study_dir, preset, out_dir)
    c.out.mkdir(parents=True, exist_ok=True)
    results.write_results(c.df, c.out / "results.csv")
    if with_figures:
        make_figures(c)
    cal_lines, _ = section_calibration(c, n_starts)
    md = (section_header(c) + section_answers(c) + section_table2(c) + section_surface(c) + cal_lines
          + section_confirmation(c) + section_diagnosis(c, with_figures) + section_figures(c)
          + section_inside_runs(c, with_figures) + section_provenance(c))
    path = c.out / "report.md"
    run_files.write_text_atomic(str(path), "\n".join(md))
    return path
