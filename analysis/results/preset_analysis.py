"""Everything the report of one preset shows, computed once: the response surface, the paper's refit beside it,
the calibration, the confirmations, the residual diagnosis, the angle estimators of the runs that carry frames,
the provenance (no YADE, no figure).

:func:`analyse_preset` returns a :class:`PresetAnalysis`: its ``record`` is plain data (numbers, strings, lists,
dicts with string keys) that analysis.report.document renders into ``report.md`` and :func:`write_analysis`
writes beside it as ``analysis.json``; the objects the figures are drawn from (fits, the merged table, the
diagnosis contexts) travel beside it, unserialised. The paper's part (its run table, printed surface, removed and
best runs, the notes it gives) comes from study.toml ``[paper]`` and is left out when the study has none.
Angles in degrees; coded factors x1..xk; physical values SI.
"""
from __future__ import annotations

import copy
import functools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.results import inspection
from analysis.results.residual_loop import regress_residual
from analysis.results.runs_table import (PresetRuns, fit_exclusions, float_or_nan, missing_runs,
                                         replicate_means)
from analysis.results.surface_fit import ALPHA, SurfaceResult, factor_ranking, fit_surface
from analysis.stats import paper
from analysis.stats.calibration import calibrate, prediction_interval
from analysis.stats.diagnosis import min_runs, run_diagnosis
from analysis.stats.estimator_comparison import estimator_table, spread_per_run
from analysis.stats.intervals import run_ranges
from analysis.stats.response_surface import Fit, matrix_form, most_significant_factors, read_runs_csv
from analysis.study import run_files
from analysis.study.definition import Study

ANALYSIS_FILE = "analysis.json"
DIAG_SEED = 0          # seed of diagnose's Monte-Carlo calibration (the CLI's default)
DIAG_MC = 4000         # its draws (the CLI's default; a test may ask for fewer)
DIAG_STEMS = ("diagnosis", "diagnosis_all_runs")
ESTIMATORS = ("free_surface", "end_wall", "projected_image", "time_averaged")
TOP_NEAREST, TOP_NARROWEST = 5, 3    # calibrated sets the report lists


@dataclass
class PresetAnalysis:
    """``record``: the plain, serialisable analysis (see the module doc); the rest: what the figures need."""
    record: dict[str, Any]
    runs: pd.DataFrame                       # the collected design runs (results.csv)
    merged: pd.DataFrame                     # the same with the paper's columns (edem_phi, ..., paper_star, diff)
    surface: SurfaceResult
    comparison: paper.Comparison | None
    diagnoses: dict[str, tuple[dict, dict]] = field(default_factory=dict)   # stem -> (full record, context)


# ----------------------------------------------------------------------------- plain data
def plain(v: Any) -> Any:
    """``v`` as the record holds it: run_files.json_safe's Python numbers, lists and dicts, with NaN kept (the
    sections test for it), a frame as its list of row dicts."""
    if isinstance(v, pd.DataFrame):
        v = v.to_dict("records")
    return run_files.json_safe(v, finite=False)


def fit_record(fit: Fit) -> dict[str, Any]:
    """A fit as plain data: coefficients, p and t values, errors, and its matrix form (b0, b, B)."""
    b0, b, B = matrix_form(fit)
    t = fit.tvalues()
    return plain({"n": fit.n, "factors": list(fit.factors), "terms": dict(fit.terms), "term_names": fit.term_names,
                  "pvalues": dict(fit.pvalues), "tvalues": t, "r2": fit.r2, "r2_adj": fit.r2_adj,
                  "r2_pred": fit.r2_pred, "lack_of_fit_p": fit.lack_of_fit_p, "rmse": fit.rmse,
                  "loo_rmse": fit.loo_rmse, "max_abs": fit.max_abs, "excluded": list(fit.excluded),
                  "matrix": {"b0": b0, "b": b, "B": B},
                  "entries": paper.matrix_entries(b0, b, B, fit.factors),
                  "ranking": [list(r) for r in factor_ranking(fit)],
                  "t_sorted": sorted(([k, v] for k, v in t.items() if k != "Intercept"), key=lambda kv: -abs(kv[1])),
                  "most_significant": most_significant_factors(fit, 2)})


# ----------------------------------------------------------------------------- the paper's side
def load_paper_table(study: Study) -> pd.DataFrame | None:
    """The paper's own run table (run, x1..xk, phi, phi_sd, sigma_pct, inconsistent), None without a paper."""
    path = study.paper_table
    return None if path is None else read_runs_csv(str(path), "phi")


def merge_paper(df: pd.DataFrame, table: pd.DataFrame | None) -> pd.DataFrame:
    """``df`` with the paper's columns edem_phi, edem_phi_sd, edem_sigma_pct, paper_star and diff = phi - edem_phi
    (all NaN without a paper table)."""
    if table is None:
        out = df.copy()
        for col in ("edem_phi", "edem_phi_sd", "edem_sigma_pct", "paper_star", "diff"):
            out[col] = math.nan
        return out
    t = table[["run", "phi", "phi_sd", "sigma_pct", "inconsistent"]].rename(columns={
        "phi": "edem_phi", "phi_sd": "edem_phi_sd", "sigma_pct": "edem_sigma_pct", "inconsistent": "paper_star"})
    out = df.merge(t, on="run", how="left")
    out["diff"] = out["phi"] - out["edem_phi"]
    return out


def surfaces(study: Study, df: pd.DataFrame) -> tuple[SurfaceResult, paper.Comparison | None, pd.DataFrame | None]:
    """The preset's response surface (the paper's procedure, its removed runs left out when inconsistent here too),
    the refit of the paper's table beside its printed surface (None without a paper), and that table."""
    p = study.paper
    surface = fit_surface(df, study.factor_keys, paper_removed=tuple(p["removed_runs"]),
                          removed_note=p["removed_note"])
    table = load_paper_table(study)
    printed = paper.printed_surface(study)
    comparison = paper.compare(table, printed, tuple(p["removed_runs"]), ALPHA) \
        if table is not None and printed is not None else None
    return surface, comparison, table


def _paper_part(study: Study, table: pd.DataFrame, comparison: paper.Comparison | None) -> dict[str, Any]:
    p = study.paper
    out = {"removed_runs": list(p["removed_runs"]), "best_runs": list(p["best_runs"]),
           "dominant_factors": list(p["dominant_factors"]), "removed_note": p["removed_note"],
           "star_note": p["star_note"],
           "stars": table.loc[table["inconsistent"] == 1, "run"].astype(int).tolist(),
           "implied_angle_deg": study.experiment.get("dynamic_angle_implied_deg")}
    if comparison is not None:
        pr = comparison.printed
        kept = next((r["r2"] for r in comparison.r2_rows if r["what"] == "printed Eq. 13"
                     and r["set"] == ("kept" if comparison.exclude else "all")), math.nan)
        n_kept = next((r["n"] for r in comparison.r2_rows if r["what"] == "printed Eq. 13"
                       and r["set"] == ("kept" if comparison.exclude else "all")), 0)
        out["printed"] = {"b0": pr.b0, "b": pr.b, "B": pr.B, "r2_claimed": pr.r2_claimed, "entries": pr.entries(),
                          "r2_on_table": kept, "n_table": n_kept}
        out["refit"] = fit_record(comparison.refit)
        out["comparison_rows"] = comparison.rows
    return plain(out)


# ----------------------------------------------------------------------------- sections' data
def _runs_rows(m: pd.DataFrame, keys: list[str]) -> list[dict]:
    cols = (["run"] + keys + ["status", "reason", "phi", "phi_sd", "sigma_pct", "folder", "edem_phi", "edem_phi_sd",
                              "edem_sigma_pct", "paper_star", "diff"])
    rows = []
    for r in m[cols].to_dict("records"):
        r = plain(r)
        r["run"] = int(r["run"])
        r["reason"] = r["reason"] if isinstance(r["reason"], str) else ""
        rows.append(r)
    return rows


def _paper_runs(m: pd.DataFrame, table: pd.DataFrame) -> dict[str, Any]:
    """The paper's questions answered on these runs, YADE beside the paper per run, its * runs here."""
    d = m[np.isfinite(m["phi"])]
    good = d[(d["sigma_pct"].abs() < 1.0) & (d["status"] != "failed")]
    fin = m[m["status"] != "missing"]
    bad = fin["status"].isin(["inconsistent", "failed"])
    out: dict[str, Any] = {
        "within_1pct": [{"run": int(r.run), "phi": float(r.phi), "status": r.status} for r in good.itertuples()],
        "n_finished": int(len(fin)), "n_bad": int(bad.sum()),
        "stars_bad_here": fin[(fin["paper_star"] == 1) & bad]["run"].astype(int).tolist()}
    both = m[np.isfinite(m["phi"]) & np.isfinite(m["edem_phi"])]
    if len(both) >= 2:
        diff = both["diff"].to_numpy(float)
        r = float(np.corrcoef(both["phi"], both["edem_phi"])[0, 1]) \
            if len(both) >= 3 and both["phi"].std() > 0 else float("nan")
        out["diff"] = {"n": int(len(both)), "mean": float(diff.mean()), "rms": float(np.sqrt(np.mean(diff ** 2))),
                       "max_abs": float(np.abs(diff).max()),
                       "max_run": int(both["run"].iloc[int(np.argmax(np.abs(diff)))]), "pearson_r": r,
                       "n_within_sd": int((np.abs(diff) <= both["edem_phi_sd"].to_numpy()).sum())}
    return out


def _residual(m: pd.DataFrame, keys: list[str]) -> dict | None:
    """diff = YADE - paper regressed on each coded factor (analysis.results.residual_loop)."""
    d = m[np.isfinite(m["phi"]) & np.isfinite(m["edem_phi"])]
    if len(d) < 3:
        return None
    frame = d[["run"] + keys].copy()
    frame["res_here"] = d["diff"].to_numpy(float)
    reg = regress_residual(frame, "here", keys)
    reg["single"] = dict(sorted(reg["single"].items()))
    return plain(reg)


def _stars(m: pd.DataFrame) -> dict[str, Any]:
    """The paper's * runs here, and the runs flagged here that the paper did not mark."""
    star = m[m["paper_star"] == 1]
    extra = m[(m["paper_star"] != 1) & m["status"].isin(["inconsistent", "failed"])]
    return {"star": [{"run": int(r.run), "status": r.status, "reason": r.reason or ""} for r in star.itertuples()],
            "extra": [{"run": int(r.run), "status": r.status, "reason": r.reason or ""} for r in extra.itertuples()],
            "same": [int(r.run) for r in star.itertuples() if r.status in ("inconsistent", "failed")],
            "n_star_missing": int((star["status"] == "missing").sum())}


def _surface_part(s: SurfaceResult, m: pd.DataFrame, comparison: paper.Comparison | None) -> dict[str, Any]:
    out: dict[str, Any] = {"fitted": s.fit is not None, "why": s.why, "n_terms_full": s.n_terms_full,
                           "excluded": [[int(r), w] for r, w in sorted(s.excluded.items())],
                           "removed_here": [int(r) for r in s.removed], "fit": None, "kept": None, "full_n": None}
    if s.fit is None:
        return out
    out["fit"] = fit_record(s.fit)
    out["full_n"] = int(s.full.n)
    if s.kept is not None:
        out["kept"] = fit_record(s.kept)
    if comparison is not None:
        d = m[np.isfinite(m["phi"]) & ~m["run"].isin(list(s.excluded))]
        if len(d) > 1:
            p13 = comparison.printed.predict(d)
            out["printed_on_runs"] = {"n": int(len(d)), "r2": paper.r2(d["phi"], p13),
                                      "rmse": float(np.sqrt(np.mean((d["phi"] - p13) ** 2)))}
    return plain(out)


def _calibration_part(study: Study, fit: Fit | None, target: float, n_starts: int) -> dict[str, Any] | None:
    if fit is None:
        return None
    cal = calibrate(fit, target, "alpha", n_starts, study.seed, check_runs=tuple(study.paper["best_runs"]),
                    study=study)
    cols = study.factor_keys + [f.name for f in study.factors] + ["distance", "pred", "pi_low", "pi_high"]
    out = {"reachable": bool(cal.reachable), "bound": float(cal.bound), "n_starts": int(n_starts),
           "seed": int(study.seed), "nearest": [], "narrowest": [], "checks": []}
    if cal.reachable:
        out["nearest"] = plain(cal.nearest[cols].head(TOP_NEAREST))
        out["narrowest"] = plain(cal.narrowest[cols].head(TOP_NARROWEST))
        if len(cal.checks):
            out["checks"] = plain(cal.checks[["run", fit.response, "pred", "pi_low", "pi_high", "target_in_pi"]]
                                  .rename(columns={fit.response: "phi"}))
            for r in out["checks"]:
                r["run"] = int(r["run"])
    return out


def _confirm_rows(study: Study, conf: pd.DataFrame, fit: Fit | None, target: float) -> list[dict]:
    rows = []
    for _, r in conf.iterrows():
        row = {"description": str(r["description"]), "status": str(r["status"]), "reason": r["reason"] or "",
               "phi": float_or_nan(r["phi"]), "phi_sd": float_or_nan(r["phi_sd"]), "delta": float_or_nan(r["phi"]) - target,
               "pred": None, "pi_low": None, "pi_high": None, "in_pi": None}
        if r["status"] != "missing" and np.isfinite(r["phi"]) and fit is not None:
            pi = prediction_interval(fit, pd.DataFrame([r[study.factor_keys]]).astype(float))
            row.update(pred=float(pi["pred"].iloc[0]), pi_low=float(pi["pi_low"].iloc[0]),
                       pi_high=float(pi["pi_high"].iloc[0]),
                       in_pi=bool(pi["pi_low"].iloc[0] <= r["phi"] <= pi["pi_high"].iloc[0]))
        rows.append(row)
    return rows


def _confirmation_part(study: Study, runs: PresetRuns, s: SurfaceResult, comparison: paper.Comparison | None,
                       target: float) -> dict[str, Any]:
    means = replicate_means(runs.confirm)
    means = means[means["n"] > 1]
    out = {"confirm": _confirm_rows(study, runs.confirm, s.fit, target),
           "replicates": [{**plain(m), "set": int(m["set"]), "n": int(m["n"]), "delta": float(m["phi_mean"]) - target}
                          for m in means.to_dict("records")],
           "transfer": []}
    if comparison is not None and len(runs.transfer):
        out["transfer"] = _confirm_rows(study, runs.transfer, comparison.refit, target)
    return out


def diagnosis_frame(df: pd.DataFrame, factors: list[str], exclude: Sequence[int] | None = None) -> pd.DataFrame:
    """Runs to diagnose (run, x.., phi), with ``order`` = the order they were run in.

    Run order is the rank of each summary's date (ties: run id) among the runs kept. ``exclude``:
    run ids left out (default: failed runs and runs without an angle, as in :func:`fit_surface`)."""
    excl = list(fit_exclusions(df)) if exclude is None else list(exclude)
    d = df[~df["run"].isin(excl)].copy()
    d = d.sort_values(["date", "run"], kind="stable")
    d["order"] = np.arange(1, len(d) + 1, dtype=float)
    return d.sort_values("run")[["run"] + factors + ["phi", "order"]].reset_index(drop=True)


def diagnosis_row(label: str, rep: dict) -> dict[str, Any]:
    """What the report's table shows of one diagnosis: data, n, the effect found, errors before -> after."""
    e, b, a = rep["effect"], rep["baseline"], rep["augmented"]
    return plain({"label": label, "n_runs": rep["n_runs"],
                  "effect": {k: e.get(k) for k in ("kind", "factors", "runs", "level", "p_value", "detail")},
                  "baseline": {k: b[k] for k in ("rmse", "loo_rmse", "max_abs")},
                  "augmented": {k: a[k] for k in ("rmse", "loo_rmse", "max_abs")}})


class _TableKey:
    """A run table as a cache key: equal to another when its CSV text is (the frame itself rides along)."""
    __slots__ = ("df", "text")

    def __init__(self, df: pd.DataFrame):
        self.df, self.text = df, df.to_csv(index=False)

    def __hash__(self) -> int:
        return hash(self.text)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _TableKey) and self.text == other.text


@functools.lru_cache(maxsize=8)
def _paper_diagnosis(table: _TableKey, removed: tuple[int, ...], n_mc: int) -> dict[str, Any]:
    return run_diagnosis(table.df, "phi", removed, 0.05, n_mc, DIAG_SEED, where="table2.csv")[0]


def paper_diagnosis(table: pd.DataFrame, removed: Sequence[int] = (), n_mc: int = DIAG_MC) -> dict[str, Any]:
    """``analysis diagnose`` on the paper's run table (run, x.., phi), ``removed`` runs left out: a copy of the one
    computed per process, since the table is the same for every preset's report."""
    return copy.deepcopy(_paper_diagnosis(_TableKey(table), tuple(removed), n_mc))


def _diagnosis_part(study: Study, preset: str, df: pd.DataFrame, s: SurfaceResult, table: pd.DataFrame | None,
                    n_mc: int = DIAG_MC) -> tuple[dict[str, Any], dict[str, tuple[dict, dict]]]:
    """``analysis diagnose`` on the runs the surface is fitted on (and on all runs when some were left out), beside
    the same search on the paper's table, at ``n_mc`` Monte-Carlo draws; (the report's part, stem -> (full record,
    context))."""
    keys = study.factor_keys
    k = len(keys)
    rows = []
    if table is not None:
        t2 = table[["run"] + keys + ["phi"]].copy()
        rows.append(diagnosis_row("paper's Table 2 (EDEM), all runs", paper_diagnosis(t2, (), n_mc)))
        removed = tuple(study.paper["removed_runs"])
        if removed:
            rows.append(diagnosis_row(f"paper's Table 2, {paper.runs_text(removed)} excluded",
                                      paper_diagnosis(t2, removed, n_mc)))
    fitted = diagnosis_frame(df, keys, list(s.excluded))
    everything = diagnosis_frame(df, keys)
    sets = [("diagnosis", fitted, f"YADE (this project, preset `{preset}`), the runs the surface is fitted on")]
    if len(everything) > len(fitted):
        back = run_ranges(sorted(set(everything["run"]) - set(fitted["run"])))
        sets.append(("diagnosis_all_runs", everything, f"YADE, all runs (run {back} kept)"))
    need = min_runs(k)
    why, reps = "", {}
    for stem, d, label in sets:
        if len(d) < need:
            continue
        try:
            rep, ctx = run_diagnosis(d, "phi", (), 0.05, n_mc, DIAG_SEED, where=f"YADE runs, preset {preset}")
        except InputError as exc:        # e.g. the runs done so far cannot separate the quadratic's terms
            why = why or str(exc)
            continue
        rep["data"] = f"results.csv (preset {preset}, {len(d)} runs: {run_ranges(list(d['run']))})"
        rows.insert(len(reps), diagnosis_row(label, rep))
        reps[stem] = (rep, ctx)
    out: dict[str, Any] = {"rows": rows, "need": need, "k": k, "n_fitted": int(len(fitted)), "why": why,
                           "done": list(reps), "mine": None, "all_runs": None}
    if "diagnosis" in reps:
        rep = reps["diagnosis"][0]
        out["mine"] = plain({"effect": rep["effect"],
                             "candidates": [{"kind": c["kind"], "best": c["best"]["name"], "p_family": c["p_family"]}
                                            for c in rep["candidates"] if "best" in c]})
    if "diagnosis_all_runs" in reps:
        out["all_runs"] = plain({"effect": reps["diagnosis_all_runs"][0]["effect"]})
    return plain(out), reps


def _picks(study: Study, df: pd.DataFrame, target: float) -> list[dict]:
    """The runs closest to and farthest from the target (two each from 4 runs on, else one), with their run folder
    (relative to the study folder; the report draws each one's cross-section from it: runs_figures.cross_section_png)."""
    d = df[np.isfinite(df["phi"]) & df["status"].isin(["ok", "inconsistent"])].copy()
    if not len(d):
        return []
    d["err"] = (d["phi"] - target).abs()
    d = d.sort_values("err")
    k = 2 if len(d) >= 4 else 1
    best, worst = d.head(k), d.tail(k).iloc[::-1]
    out = []
    for label, part in (("best", best), ("worst", worst)):
        for r in part.itertuples():
            out.append({"label": label, "run": int(r.run), "phi": float(r.phi), "folder": str(r.folder)})
    return out


def inspection_runs(study: Study, preset: str, df: pd.DataFrame, out: Path) -> list[tuple[int, str, str]]:
    """(run, run folder, inspection folder) of the finished, not failed runs that carry frames."""
    found = []
    for r in df.itertuples():
        run_dir = str(study.directory / r.folder)
        if r.status in ("missing", "failed") or not os.path.exists(os.path.join(run_dir, "frames.npz")):
            continue
        found.append((int(r.run), run_dir, inspection.inspection_folder(str(study.directory), preset, str(out),
                                                                        run_dir)))
    return found


def _inspection_part(study: Study, preset: str, df: pd.DataFrame, table: pd.DataFrame | None,
                     out: Path) -> dict[str, Any] | None:
    """The runs that carry frames and have an inspection: their four estimators, flow numbers and figures; each
    estimator against the paper on the runs consistent in both codes (analysis.stats.estimator_comparison)."""
    edem, star = {}, {}
    if table is not None:
        edem = dict(zip(table["run"].astype(int), table["phi"].astype(float)))
        star = dict(zip(table["run"].astype(int), table["inconsistent"].astype(int)))
    status = dict(zip(df["run"].astype(int), df["status"]))
    rows, readings = [], []
    for run, run_dir, folder in inspection_runs(study, preset, df, out):
        rec = inspection.read_inspection(folder)
        if rec is None:
            continue
        e, fl = rec["estimators"], rec["flow"]
        readings.append({"run": run, **{k: (e.get(k) or {}).get("mean_deg", math.nan) for k in ESTIMATORS},
                         "edem": edem.get(run, math.nan),
                         "consistent": status[run] == "ok" and not star.get(run, 0)})
        rows.append({"run": run, "estimators": {k: (e.get(k) or {}).get("mean_deg") for k in ESTIMATORS},
                     "se": {k: (e.get(k) or {}).get("se_deg") for k in ESTIMATORS},
                     "edem": edem.get(run, math.nan),
                     "depth_dp": fl.get("flowing_layer_depth_dp"), "surface_velocity": fl.get("surface_velocity_m_s"),
                     "wall": fl.get("wall_rotation_ratio", float("nan")),
                     "folder": os.path.relpath(folder, out), "figures": rec["figures"],
                     "run_folder": os.path.relpath(run_dir, study.directory)})
    if not rows:
        return None
    part: dict[str, Any] = {"rows": rows, "table": None}
    r = pd.DataFrame(readings)
    if len(r) >= 3:
        t = estimator_table(r, ESTIMATORS)
        spread = spread_per_run(r.dropna(subset=list(ESTIMATORS)), ESTIMATORS)
        part["table"] = {"rows": plain(t), "n_runs": int(t["n_runs"].iloc[0]), "spread_min": float(spread.min()),
                         "spread_max": float(spread.max()), "spread_median": float(spread.median())}
    return plain(part)


def _provenance(study: Study, df: pd.DataFrame) -> dict[str, Any]:
    d = df[df["status"] != "missing"]

    def uniq(col: str) -> list[str]:
        return sorted({str(x) for x in d[col] if str(x) not in ("", "nan")})

    out: dict[str, Any] = {"n_finished": int(len(d)), "study_seed": int(study.seed)}
    if len(d):
        dates = sorted(x for x in d["date"] if x)
        out.update({"seeds": uniq("seed"), "yade_versions": uniq("yade_version"),
                    "dates": [dates[0], dates[-1]] if dates else None, "hosts": uniq("host"),
                    "machines": uniq("machine"), "threads": uniq("threads"), "particles": uniq("n_particles"),
                    "dt": [float(np.nanmin(d["dt"])), float(np.nanmax(d["dt"]))],
                    "steps": int(np.nansum(d["steps"])), "wall_time_s": float(np.nansum(d["wall_time_s"]))})
    bad = df[df["status"].isin(["missing", "failed"])]
    out["missing_or_failed"] = [{"run": int(r.run), "status": r.status, "reason": r.reason or ""}
                                for r in bad.itertuples()]
    return out


def _sequential(out: Path) -> dict | None:
    """The sequential calibration's record (``make calibrate``: calibration.json beside the report), or None."""
    path = out / "calibration.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


# ----------------------------------------------------------------------------- entry
def analyse_preset(runs: PresetRuns, out: str | Path, n_starts: int = 100, n_mc: int = DIAG_MC) -> PresetAnalysis:
    """The analysis of ``runs`` (:func:`analysis.results.runs_table.collect_preset`) for a report written to
    ``out`` (where its inspections and the sequential calibration's record are found); ``n_starts``: random starts
    of the calibration, ``n_mc``: Monte-Carlo draws of each residual diagnosis."""
    study, preset, df = runs.study, runs.preset, runs.design
    out = Path(out)
    target = float(study.experiment["dynamic_angle_deg"])
    s, comparison, table = surfaces(study, df)
    m = merge_paper(df, table)
    keys = study.factor_keys
    diag, reps = _diagnosis_part(study, preset, df, s, table, n_mc)
    record: dict[str, Any] = {
        "study": study.name, "preset": preset, "target_deg": target, "factors": keys,
        "n_design": int(len(df)), "n_done": int((df["status"] != "missing").sum()), "missing": missing_runs(df),
        "runs": _runs_rows(m, keys), "paper": None,
        "surface": _surface_part(s, m, comparison),
        "calibration": _calibration_part(study, s.fit, target, n_starts),
        "confirmation": _confirmation_part(study, runs, s, comparison, target),
        "sequential": _sequential(out),
        "diagnosis": diag, "picks": _picks(study, df, target),
        "inspection": _inspection_part(study, preset, df, table, out),
        "provenance": _provenance(study, df)}
    if table is not None:
        record["paper"] = {**_paper_part(study, table, comparison), **_paper_runs(m, table), "stars_here": _stars(m),
                           "residual": _residual(m, keys)}
    return PresetAnalysis(plain(record), df, m, s, comparison, reps)


def write_analysis(a: PresetAnalysis, out: str | Path) -> Path:
    """``analysis.json`` (the record) and each diagnosis's full record (``diagnosis.json``,
    ``diagnosis_all_runs.json``) into ``out``, atomically, at the report's 6 significant digits; a diagnosis JSON
    of an earlier run set that this one has not made is removed."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stem in DIAG_STEMS:
        if stem in a.diagnoses:
            run_files.write_text_atomic(str(out / f"{stem}.json"), run_files.report_json(a.diagnoses[stem][0]))
        else:
            (out / f"{stem}.json").unlink(missing_ok=True)          # from an earlier report of another run set
    path = out / ANALYSIS_FILE
    run_files.write_text_atomic(str(path), run_files.report_json(a.record))
    return path
