"""The later sections of a preset's report.md: what follows from the surface (the calibrated sets, the confirmation
and transfer runs, the sequential calibration, the residual diagnosis), then the figures, the runs that carry frames
and the provenance.

Each section is a pure function of the analysis record (analysis.results.preset_analysis), the study and the names
of the figures drawn, giving Markdown lines; analysis.report.document puts them together. Angles in degrees.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from analysis.report import calibration_report
from analysis.report.markdown import factor_span, fmt_num, fmt_p, md_table
from analysis.results.surface_fit import ALPHA
from analysis.stats.paper import runs_text
from analysis.study.definition import Study


def section_calibration(a: dict, study: Study) -> list[str]:
    target = a["target_deg"]
    lines = [f"## Calibrated parameter sets (surface = {target:g} deg)", ""]
    cal = a["calibration"]
    if cal is None:
        return lines + ["Not available: no response surface was fitted.", ""]
    if not cal["reachable"]:
        return lines + [f"No parameter set inside |x_i| <= {cal['bound']:.3f} is predicted to give {target:g} deg.",
                        ""]
    keys = study.factor_keys
    names = [f.name for f in study.factors]

    def rows(sets: list[dict]):
        return [[" ".join(f"{r[k]:+.3f}" for k in keys)] + [f"{r[n]:.4g}" for n in names] +
                [f"{r['distance']:.3f}", f"{r['pred']:.2f}", f"[{r['pi_low']:.1f}, {r['pi_high']:.1f}]"] for r in sets]

    head = [f"{factor_span(study)} (coded)"] + [f"{f.name} [{f.unit}]" for f in study.factors] + ["|x|", "pred [deg]",
                                                                                          "95 % PI"]
    lines += [f"Search box |x_i| <= {cal['bound']:.3f} (coded), {cal['n_starts']} random starts (seed {cal['seed']}). "
              "Closest to the design centre (local minima of |x| on the level set):", ""]
    lines += md_table(head, rows(cal["nearest"])) + ["", "Narrowest 95 % prediction interval on the level set:", ""]
    lines += md_table(head, rows(cal["narrowest"])) + [""]
    if cal["checks"]:
        best = ", ".join(map(str, study.paper["best_runs"]))
        lines += [f"The paper's best runs ({best}) on this surface:", ""]
        lines += md_table(["run", "YADE phi [deg]", "surface [deg]", "95 % PI", f"{target:g} in PI"],
                          [[r["run"], f"{r['phi']:.2f}", f"{r['pred']:.2f}", f"[{r['pi_low']:.1f}, {r['pi_high']:.1f}]",
                            "yes" if r["target_in_pi"] else "no"] for r in cal["checks"]]) + [""]
    return lines


def _confirm_rows(rows: list[dict]) -> list[list[str]]:
    out = []
    for r in rows:
        if r["status"] == "missing" or not np.isfinite(r["phi"]):
            out.append([r["description"], r["status"], "-", "-", "-", "-", r["reason"] or "-"])
            continue
        if r["pred"] is not None:
            pred = f"{r['pred']:.2f} [{r['pi_low']:.1f}, {r['pi_high']:.1f}]"
            inside = "yes" if r["in_pi"] else "no"
        else:
            pred, inside = "no surface", "-"
        out.append([r["description"], r["status"], f"{r['phi']:.2f} ± {fmt_num(r['phi_sd'])}",
                    f"{r['delta']:+.2f}", pred, inside, r["reason"] or "-"])
    return out


def _replicate_lines(a: dict) -> list[str]:
    """The mean of each set's replicates (confirmKK, confirmKKr02, ...) and its standard error, when a set
    has more than one run."""
    means = a["confirmation"]["replicates"]
    if not means:
        return []
    rows = [[f"set {m['set']}", str(m["n"]), f"{m['phi_mean']:.2f}", f"{m['phi_se']:.2f}", f"{m['phi_se_runs']:.2f}",
             f"{m['delta']:+.2f}", f"{m['run_se_mean']:.2f}"] for m in means]
    return ["Replicates of a set differ only in seed (fill and sampling): their mean, and two standard errors of "
            "that mean: from their spread (sd / sqrt(n); fill-to-fill and sampling together, itself uncertain "
            "with few runs) and from the runs' own SEs (sqrt(sum SE_i^2) / n; sampling alone). Judge the mean "
            "by the larger.", ""] + \
        md_table(["set", "runs", "mean phi [deg]", "SE of mean, spread [deg]", "SE of mean, runs' SEs [deg]",
                  f"mean - {a['target_deg']:g}", "mean run SE [deg]"], rows, "lrrrrrr") + [""]


def section_confirmation(a: dict) -> list[str]:
    target, c = a["target_deg"], a["confirmation"]
    heads = ["run", "status", "YADE phi [deg]", f"phi - {target:g}", "surface prediction [95 % PI]", "in PI",
             "flags"]
    lines = ["## Confirmation runs", ""]
    if not c["confirm"]:
        lines += [f"No confirmation run has been done yet: there is no `runs/{a['preset']}/confirmNN/` folder. "
                  "A calibrated set above is a prediction of the surface, not yet a checked result.", ""]
    else:
        lines += md_table(heads, _confirm_rows(c["confirm"]), "lllrlcl") + [""]
        lines += _replicate_lines(a)
    if c["transfer"]:
        removed = a["paper"]["removed_runs"]
        which = f"EDEM, {runs_text(removed)} excluded" if removed else "EDEM"
        lines += ["### EDEM's calibration carried into YADE (`make transfer`)", "",
                  f"The set(s) calibrated on the refit of the paper's Table 2 ({which}) at "
                  f"{target:g} deg, simulated with this preset's YADE model: the angle YADE gives with the "
                  "parameters EDEM's study would recommend. Prediction = the Table 2 refit's.", ""]
        lines += md_table(heads, _confirm_rows(c["transfer"]), "lllrlcl") + [""]
    return lines


def section_sequential(a: dict, study: Study) -> list[str]:
    """The sequential calibration (``make calibrate``) when it has a record beside the report
    (analysis.report.calibration_report)."""
    rec = a["sequential"]
    if rec is None:
        return []
    names = {f.key: f.name for f in study.factors}
    return (["## Sequential calibration (`make calibrate`)", "",
             "Page: [calibration.md](calibration.md); map of the family, the regime boundary and every run: "
             "[calibration.png](calibration.png).", ""] + calibration_report.markdown(rec, names))


def _diag_row(r: dict) -> list:
    e, b, a = r["effect"], r["baseline"], r["augmented"]
    what = e["kind"] + (f" {', '.join(e['factors'])}" if e.get("factors") else "") \
        + (f" (run {', '.join(map(str, e['runs']))})" if e.get("runs") else "") \
        + (f" at {e['level']:+.3g}" if e.get("level") is not None else "")
    return [r["label"], r["n_runs"], what, fmt_p(e.get("p_value")), f"{b['rmse']:.2f} -> {a['rmse']:.2f}",
            f"{b['loo_rmse']:.2f} -> {a['loo_rmse']:.2f}", f"{b['max_abs']:.2f} -> {a['max_abs']:.2f}"]


def section_diagnosis(a: dict) -> list[str]:
    """``analysis diagnose`` on the YADE runs beside the same search on the paper's Table 2."""
    dg = a["diagnosis"]
    elimination = "the paper's elimination" if a["paper"] else "backward elimination"
    lines = ["## Residual diagnosis: what the quadratic cannot hold", "",
             "`python3 -m analysis diagnose` on the runs the surface is fitted on (run order = the order the runs "
             f"finished): the full quadratic with {elimination}, then a search of its residuals for a "
             "cubic term, a threshold (regime change), drift with run order, an outlier run or an effect the design "
             "aliases with a model term, each by an added-variable t test calibrated by Monte Carlo to a "
             "family-wise error of 5 %; the winner is added only if the leave-one-out RMSE drops. Errors in deg, "
             "before -> after, on the same runs.", ""]
    lines += md_table(["data", "n", "effect found", "p (family-wise)", "RMSE", "leave-one-out RMSE", "max abs residual"],
                      [_diag_row(r) for r in dg["rows"]], "lrllrrr")
    mine = dg["mine"]
    if mine is None:
        why, need, k = dg["why"], dg["need"], dg["k"]
        lines += ["", (f"The YADE runs are not diagnosed yet: {why}." if why else
                       f"The YADE runs are not diagnosed yet: {dg['n_fitted']} usable runs, the search needs at least "
                       f"{need} (the full quadratic in {k} factors has {need - 2} coefficients)."), ""]
        return lines
    e = mine["effect"]
    lines += ["", f"YADE: {e.get('detail', e['kind'])}.", "",
              "Candidates tested (best of each kind): " + "; ".join(
                  f"{c['kind']} {c['best']} p = {fmt_p(c['p_family'])}" for c in mine["candidates"])
              + ". Full record: [diagnosis.json](diagnosis.json).", ""]
    if dg["all_runs"] is not None:
        e = dg["all_runs"]["effect"]
        lines += [f"YADE, all runs: {e.get('detail', e['kind'])}. Record: "
                  "[diagnosis_all_runs.json](diagnosis_all_runs.json).", ""]
    return lines


def section_figures(a: dict, study: Study, F: dict[str, str], out: Path) -> list[str]:
    target = a["target_deg"]
    lines = ["## Figures", ""]
    if "parity" in F:
        lines += [f"![YADE vs EDEM per run]({F['parity']})", "",
                  "YADE vs EDEM per run: labels are run ids, circled = the paper's * runs, marker = status here.", ""]
    if "pareto" in F:
        lines += [f"![Pareto]({F['pareto']})", "", "Standardized effects |t| of the full quadratic (before "
                  f"elimination); dashed = t critical at p = {ALPHA:g}.", ""]
    if "contour" in F:
        pair = a["surface"]["fit"]["most_significant"]
        lines += [f"![contour]({F['contour']})", "", f"Reduced surface over the two dominant factors here "
                  f"({', '.join(pair)}), the others at 0; red = the {target:g} deg contour.", ""]
    if "fit_parity" in F:
        lines += [f"![fit parity]({F['fit_parity']})", "", "Reduced surface vs the YADE angles it was fitted on.", ""]
    if "cross" in F:
        links = ", ".join(f"[run {p['run']}]({os.path.relpath(study.directory / p['folder'], out)})"
                          for p in a["picks"])
        like = ", like the paper's Figure 2" if a["paper"] else ""
        lines += [f"![cross sections]({F['cross']})", "",
                  f"Cross-sections at the end of the run{like}: (a) closest to {target:g} deg, "
                  f"(b) farthest, each drawn from its run's last snapshot (snapshot.csv.gz; the run folder's "
                  f"cross_section.png is drawn the same way where it is missing). Runs: {links or 'none'}.", ""]
    if "diagnosis" in F:
        lines += [f"![residual diagnosis]({F['diagnosis']})", "", "Residuals of the quadratic (open circles) and "
                  "of the quadratic plus the effect the diagnosis found (red) against each coded factor and the run "
                  "order, and their normal QQ plot.", ""]
    if "timeseries" in F:
        lines += [f"![time series]({F['timeseries']})", "", "Free-surface angle (blue) and centre-of-mass angle "
                  "(grey) of every run; shaded: settle (grey), spin-up (orange), measure (green); red = the run's "
                  "mean.", ""]
    return lines


def section_inside_runs(a: dict, F: dict[str, str]) -> list[str]:
    """Runs that carry frames: their animation, flow figure and angle estimators, one table row each."""
    ins = a["inspection"]
    if ins is None:
        return []
    rows = []
    for r in ins["rows"]:
        e = r["estimators"]

        def deg(name):
            v = e.get(name)
            return "-" if v is None else f"{v:.2f}"
        links = ", ".join(f"[{name}]({r['folder']}/{f})" for name, f in r["figures"]) if r["figures"] else \
            f"`python3 -m analysis inspect --run {r['run_folder']}`"
        depth, vel = r["depth_dp"], r["surface_velocity"]
        rows.append([str(r["run"]), deg("free_surface"), deg("end_wall"), deg("projected_image"), deg("time_averaged"),
                     "-" if depth is None else f"{depth:.2f}", "-" if vel is None else f"{vel:.3f}",
                     f"{r['wall']:.2f}", links])
    lines = ["## Inside the runs", "",
             "Runs that carry frames (`frames.npz`): the angle by four estimators on the measuring frames "
             "(`analysis/model/angle_methods.py`; free_surface is the reported one, docs/angle_measurement.md), the "
             "flowing layer's depth at mid-chord in particle diameters, the surface velocity [m/s] and the wall "
             "layer's rotation over the drum's (`analysis/model/flow_field.py`), with each run's velocity figure and "
             "animation where they have been made: they are not kept in git (a few seconds a run to rebuild: "
             "`python3 -m analysis inspect --run runs/<preset>/runNN`, or this report with its figures).", ""]
    lines += md_table(["run", "free_surface", "end_wall", "projected_image", "time_averaged", "layer [d_p]",
                       "surface v", "wall", "figures"], rows, "rrrrrrrrl")
    if "estimators" in F:
        vs = " and EDEM's angle of the same design line (black)" if a["paper"] else ""
        lines += ["", f"![angle estimators per run]({F['estimators']})", "",
                  "Each run's angle by the four estimators (bars: SE of the mean over the measuring frames; the "
                  f"time-averaged interface is one value){vs}."]
    return lines + [""] + _estimator_lines(ins["table"], bool(a["paper"]))


def _estimator_lines(t: dict | None, paper: bool = True) -> list[str]:
    """Each estimator against EDEM on the runs consistent in both codes (with a paper), and its ranking of the runs
    against the reported one's (analysis.stats.estimator_comparison)."""
    if t is None:
        return []
    spread = (f"({t['n_runs']} runs; spread between the estimators {t['spread_min']:.2f}-{t['spread_max']:.2f} "
              f"deg, median {t['spread_median']:.2f}):")
    if not paper:
        rows = [[r["estimator"], fmt_num(r["offset_from_reference_deg"], "+.2f"), fmt_num(r["rank_correlation"], ".3f")]
                for r in t["rows"]]
        return ["Each estimator's mean offset from the reported free_surface reading and Spearman's rank "
                f"correlation with it over every run read {spread}", ""] + \
            md_table(["estimator", "offset from free_surface [deg]", "rank correlation"], rows, "lrr") + [""]
    rows = [[r["estimator"], str(r["n_consistent"]), fmt_num(r["bias_deg"], "+.2f"), fmt_num(r["rmse_deg"]),
             fmt_num(r["offset_from_reference_deg"], "+.2f"), fmt_num(r["rank_correlation"], ".3f")] for r in t["rows"]]
    return ["Each estimator against EDEM on the runs consistent in both codes, its mean offset from the reported "
            f"free_surface reading and Spearman's rank correlation with it over every run read {spread}", ""] + \
        md_table(["estimator", "runs vs EDEM", "bias [deg]", "RMSE [deg]", "offset from free_surface [deg]",
                  "rank correlation"], rows, "lrrrrr") + [""]


def section_provenance(a: dict) -> list[str]:
    pv = a["provenance"]

    def join(v: list[str]) -> str:
        return ", ".join(v) or "-"

    lines = ["## Provenance", ""]
    if pv["n_finished"]:
        dates, wall = pv["dates"], pv["wall_time_s"]
        rows = [["preset", a["preset"]], ["study seed", str(pv["study_seed"])],
                ["run seeds", join(pv["seeds"]).replace(".0", "")],
                ["YADE version", join(pv["yade_versions"])], ["dates", f"{dates[0]} .. {dates[1]}" if dates else "-"],
                ["hosts", join(pv["hosts"])], ["machine", join(pv["machines"])],
                ["threads per run", join(pv["threads"]).replace(".0", "")],
                ["particles", join(pv["particles"]).replace(".0", "")],
                ["time step dt [s]", f"{pv['dt'][0]:.3g} .. {pv['dt'][1]:.3g}"],
                ["steps, total", f"{pv['steps']:,}"],
                ["wall time, total", f"{wall:.0f} s ({wall / 3600:.2f} h) over {pv['n_finished']} runs"]]
        lines += md_table(["item", "value"], rows, "ll")
    else:
        lines += ["No finished run yet."]
    bad = pv["missing_or_failed"]
    if bad:
        lines += ["", "Missing or failed runs:", ""]
        lines += [f"- run {r['run']}: {r['status']}: {r['reason'] or '-'}" for r in bad]
    paper = (" The paper-only comparison (Eq. 13 vs its own Table 2) is in `report/paper/`." if a["paper"] else "")
    lines += ["", f"Collected table: [results.csv](results.csv).{paper}", ""]
    return lines
