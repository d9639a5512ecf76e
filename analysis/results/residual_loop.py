"""The physical loop: YADE's residual against the paper's EDEM runs and the experiment, before and after a
model change (one preset per model variant). No YADE import.

Conventions: angles in degrees; residual = YADE phi - EDEM phi of the same design run (Table 2), so a
negative residual means YADE's bed is flatter. Each preset is one variant of the drum model (e.g. ``paper``
= YADE's rolling lever, ``paper_lever`` = Eq. 7's lever from the particle's centre of mass). Runs are
compared only where both variants have a finished run; the centre points (coded 0) stand for the calibrated
set of the paper's refit (within 0.25 coded units of it) when it is compared with the experiment.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
import statsmodels.api as sm

from analysis.results import runs_table as results
from analysis.results.surface_fit import ALPHA, fit_surface
from analysis.stats.paper import printed_surface
from analysis.stats.response_surface import fit_quadratic, read_runs_csv
from analysis.errors import InputError
from analysis.study.definition import load_study
from analysis.study import run_files


def residual_frame(study_dir: str | Path, presets: Sequence[str], flow: bool = True) -> pd.DataFrame:
    """One row per design run: run, x1..xk, edem_phi, edem_sd, edem_inconsistent (the paper's * runs: "complete
    particle slipping at wall and so much cohesion"), and per preset p: phi_p, sd_p, se_p, res_p, and
    inconsistent_p (1 when the run finished but was flagged, e.g. bed slipping on the wall; NaN when missing).
    ``flow``: False leaves out the flow numbers (no run's frames are read)."""
    study = load_study(study_dir)
    t2 = pd.read_csv(study.directory / study.design["table2"], comment="#")
    keys = study.factor_keys
    df = t2[["run"] + keys].copy()
    df["edem_phi"], df["edem_sd"] = t2["phi"].astype(float), t2["phi_sd"].astype(float)
    df["edem_inconsistent"] = t2["inconsistent"].astype(int) if "inconsistent" in t2 else 0
    for p in presets:
        r = results.collect(study_dir, p, flow=flow).set_index("run")
        ok = r["status"].isin(["ok", "inconsistent"]) & np.isfinite(r["phi"])
        for col, src in (("phi", "phi"), ("sd", "phi_sd"), ("se", "phi_se")):
            df[f"{col}_{p}"] = df["run"].map(r.loc[ok, src]).astype(float)
        df[f"res_{p}"] = df[f"phi_{p}"] - df["edem_phi"]
        flagged = (r["status"] == "inconsistent").astype(float).where(ok)
        df[f"inconsistent_{p}"] = df["run"].map(flagged).astype(float)
    return df


def regime_agreement(runs: Sequence[int], paper_slips: Sequence[bool], model_slips: Sequence[bool]) -> dict:
    """The 2 x 2 table of a model's slip flag against the paper's * runs ("complete particle slipping at wall"),
    run by run: the runs that slip in both, turn in both, slip in the paper only and in the model only, how many
    agree and of how many. The * runs are data, as the angles are: a model that makes a bed turn where the paper
    says it slips can match EDEM's angle there without reproducing EDEM's bed."""
    runs = [int(r) for r in runs]
    paper, model = [bool(x) for x in paper_slips], [bool(x) for x in model_slips]
    if not len(runs) == len(paper) == len(model):
        raise ValueError(f"regime_agreement: {len(runs)} runs, {len(paper)} paper flags, {len(model)} model flags")
    cell = {"slip_both": [r for r, p, m in zip(runs, paper, model) if p and m],
            "turn_both": [r for r, p, m in zip(runs, paper, model) if not p and not m],
            "paper_slips_model_turns": [r for r, p, m in zip(runs, paper, model) if p and not m],
            "model_slips_paper_turns": [r for r, p, m in zip(runs, paper, model) if m and not p]}
    return {**cell, "agree": len(cell["slip_both"]) + len(cell["turn_both"]), "of": len(runs)}


def regime_of(df: pd.DataFrame, preset: str, runs: Sequence[int] | None = None) -> dict:
    """:func:`regime_agreement` of ``preset``'s own flags (``inconsistent_<preset>``) on ``runs`` (default:
    every run it finished)."""
    d = df[np.isfinite(df[f"inconsistent_{preset}"])]
    if runs is not None:
        d = d[d["run"].isin(list(runs))]
    return regime_agreement(d["run"], d["edem_inconsistent"] == 1, d[f"inconsistent_{preset}"] == 1)


def regime_markdown(tables: dict[str, dict]) -> list[str]:
    """One 2 x 2 table per model (its slip flag against the paper's * runs), with the run numbers of the slips
    in both and of each disagreement; the turning beds both agree on are counted."""
    def cell(runs: Sequence[int], with_runs: bool = True) -> str:
        if not runs:
            return "0"
        return f"{len(runs)}: {', '.join(map(str, runs))}" if with_runs else str(len(runs))

    lines = []
    for name, t in tables.items():
        lines += ["", f"| `{name}`: **{t['agree']} / {t['of']}** agree | paper * (slips) | paper turns |",
                  "|---|---|---|",
                  f"| model slips | {cell(t['slip_both'])} | {cell(t['model_slips_paper_turns'])} |",
                  f"| model turns | {cell(t['paper_slips_model_turns'])} | {cell(t['turn_both'], False)} |"]
    return lines


def errors(res: np.ndarray) -> dict[str, float]:
    """RMSE, mean (bias) and largest |residual| [deg] of the finite residuals; n."""
    r = np.asarray(res, float)
    r = r[np.isfinite(r)]
    if not len(r):
        return {"n": 0, "rmse": math.nan, "bias": math.nan, "max_abs": math.nan}
    return {"n": int(len(r)), "rmse": float(np.sqrt(np.mean(r ** 2))), "bias": float(np.mean(r)),
            "max_abs": float(np.max(np.abs(r)))}


def regress_residual(df: pd.DataFrame, preset: str, factors: Sequence[str]) -> dict:
    """The residual res_<preset> against each coded factor alone (OLS slope per coded unit, its SE and p,
    Holm-adjusted over the factors), the factors it cannot be told apart from over these runs (|r| > 0.95
    between the factors' columns), and the joint fit of all varying factors when the runs allow it
    (n >= terms + 3). Degrees per coded unit."""
    d = df[np.isfinite(df[f"res_{preset}"])]
    if len(d) < 3:
        raise InputError(f"residual of preset '{preset}': {len(d)} finished runs, at least 3 are needed")
    y = d[f"res_{preset}"].to_numpy(float)
    use = [f for f in factors if d[f].nunique() > 1]
    single = {}
    for f in use:
        fit = sm.OLS(y, sm.add_constant(d[f].to_numpy(float))).fit()
        others = [g for g in use if g != f and abs(np.corrcoef(d[f], d[g])[0, 1]) > 0.95]
        single[f] = {"slope": float(fit.params[1]), "se": float(fit.bse[1]), "p": float(fit.pvalues[1]),
                     "aliased_with": others}
    order = sorted(single, key=lambda f: single[f]["p"])           # Holm step-down
    m, running = len(order), 0.0
    for i, f in enumerate(order):
        running = max(running, min(1.0, (m - i) * single[f]["p"]))
        single[f]["p_holm"] = running
    out = {"n": int(len(d)), "mean": float(y.mean()), "mean_se": float(y.std(ddof=1) / math.sqrt(len(y))),
           "single": single, "constant_factors": [f for f in factors if f not in use], "joint": None}
    X = sm.add_constant(d[use].to_numpy(float), has_constant="add")
    if use and len(d) >= X.shape[1] + 3 and np.linalg.matrix_rank(X) == X.shape[1]:
        fit = sm.OLS(y, X).fit()
        out["joint"] = {n: (float(c), float(s), float(p)) for n, c, s, p in
                        zip(["Intercept"] + use, fit.params, fit.bse, fit.pvalues)}
    return out


def compare(df: pd.DataFrame, before: str, after: str, target_deg: float, factors: Sequence[str]) -> dict:
    """Errors against EDEM on the runs both presets finished, the centre points against the experiment,
    and the paired change per run (after - before: mean, its standard error, t)."""
    both = df[np.isfinite(df[f"phi_{before}"]) & np.isfinite(df[f"phi_{after}"])]
    if not len(both):
        raise InputError(f"presets '{before}' and '{after}' have no finished run in common")
    delta = (both[f"phi_{after}"] - both[f"phi_{before}"]).to_numpy(float)
    centre = both[(both[list(factors)] == 0).all(axis=1)]
    out = {"runs": [int(r) for r in both["run"]],
           "before": {"preset": before, **errors(both[f"res_{before}"].to_numpy())},
           "after": {"preset": after, **errors(both[f"res_{after}"].to_numpy())},
           "change_after_minus_before": {"mean": float(delta.mean()),
                                         "se": float(delta.std(ddof=1) / math.sqrt(len(delta))) if len(delta) > 1
                                         else math.nan, "per_run": dict(zip(map(int, both["run"]), map(float, delta)))}}
    ch = out["change_after_minus_before"]
    ch["t"] = ch["mean"] / ch["se"] if ch["se"] and math.isfinite(ch["se"]) and ch["se"] > 0 else math.nan
    # the runs' own standard errors of their means (time-series SEs), propagated to the mean change: with
    # few runs the scatter of the paired differences (se above) can be far below them
    se_runs = np.hypot(both[f"se_{before}"].to_numpy(float), both[f"se_{after}"].to_numpy(float))
    ch["se_from_run_se"] = float(np.sqrt(np.sum(se_runs ** 2)) / len(se_runs)) if np.all(np.isfinite(se_runs)) \
        else math.nan
    # the angle of a bed that slips on the wall is not a dynamic angle of repose: errors also on the runs that
    # are consistent in EDEM (not *) and in both YADE variants, and whether YADE flags the runs EDEM flagged
    cons = both[(both["edem_inconsistent"] == 0) & (both[f"inconsistent_{before}"] == 0)
                & (both[f"inconsistent_{after}"] == 0)]
    out["consistent_runs"] = {"runs": [int(r) for r in cons["run"]],
                              "before": errors(cons[f"res_{before}"].to_numpy()),
                              "after": errors(cons[f"res_{after}"].to_numpy())}
    out["flag_agreement"] = {
        p: {"agree": int(((both[f"inconsistent_{p}"] == 1) == (both["edem_inconsistent"] == 1)).sum()),
            "of": int(len(both)),
            "yade_flagged": [int(r) for r in both.loc[both[f"inconsistent_{p}"] == 1, "run"]]}
        for p in (before, after)}
    out["flag_agreement"]["edem_flagged"] = [int(r) for r in both.loc[both["edem_inconsistent"] == 1, "run"]]
    out["regime"] = {p: regime_of(both, p) for p in (before, after)}
    if len(both) >= 3:      # the residual's factor slopes before and after, on the same runs
        out["residual_on_common_runs"] = {before: regress_residual(both, before, factors),
                                          after: regress_residual(both, after, factors)}
    if len(centre):
        out["centre_vs_experiment"] = {
            "runs": [int(r) for r in centre["run"]], "target_deg": target_deg,
            "before_deg": float(centre[f"phi_{before}"].mean()), "after_deg": float(centre[f"phi_{after}"].mean()),
            "before_error_deg": float(centre[f"phi_{before}"].mean() - target_deg),
            "after_error_deg": float(centre[f"phi_{after}"].mean() - target_deg),
            "edem_deg": float(centre["edem_phi"].mean())}
    return out


def residual_figure(df: pd.DataFrame, presets: Sequence[str], factor: str, path: str | Path) -> Path:
    """Two panels: YADE vs EDEM per run for each preset, and the residual against one coded factor."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.4))
    marks = ["o", "s", "^", "D"]
    lo, hi = 35.0, 65.0
    for k, p in enumerate(presets):
        d = df[np.isfinite(df[f"phi_{p}"])]
        if not len(d):
            continue
        err = errors(d[f"res_{p}"].to_numpy())
        line = a.errorbar(d["edem_phi"], d[f"phi_{p}"], yerr=d[f"se_{p}"], fmt=marks[k % 4], capsize=3,
                          label=f"{p}: RMSE {err['rmse']:.1f}, bias {err['bias']:+.1f} deg (n={err['n']})")
        colour = line[0].get_color()
        flagged = d[d.get(f"inconsistent_{p}", pd.Series(0, index=d.index)) == 1]
        if len(flagged):         # YADE flagged the run (e.g. the bed slips on the wall): a ring around it
            a.plot(flagged["edem_phi"], flagged[f"phi_{p}"], "o", ms=13, mfc="none", mec=colour, lw=1)
        for r in d.itertuples():
            star = "*" if getattr(r, "edem_inconsistent", 0) == 1 else ""
            a.annotate(f"{r.run}{star}", (r.edem_phi, getattr(r, f"phi_{p}")), fontsize=7, xytext=(3, 2),
                       textcoords="offset points")
        jitter = (k - (len(presets) - 1) / 2) * 0.06
        b.errorbar(d[factor] + jitter, d[f"res_{p}"], yerr=d[f"se_{p}"], fmt=marks[k % 4], capsize=3, label=p)
        if len(flagged):
            b.plot(flagged[factor] + jitter, flagged[f"res_{p}"], "o", ms=13, mfc="none", mec=colour, lw=1)
        lo, hi = min(lo, d["edem_phi"].min(), d[f"phi_{p}"].min()) - 2, max(hi, d["edem_phi"].max()) + 2
    a.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    a.set(xlim=(lo, hi), ylim=(lo, hi), xlabel="EDEM phi (paper, Table 2) [deg]", ylabel="YADE phi [deg]",
          title="YADE vs EDEM, same design runs (bars: SE)\nring: YADE flags the run (bed slips); 5*: a paper * run")
    a.legend(fontsize=7, loc="upper left")
    b.axhline(0, color="k", lw=0.8)
    b.set(xlabel=f"coded {factor}", ylabel="YADE - EDEM [deg]", title=f"residual against {factor}")
    b.legend(fontsize=8)
    fig.tight_layout()
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    run_files.save_figure(fig, p, 110)
    plt.close(fig)
    return p


def transfer_vs_experiment(study_dir: str | Path, before: str, after: str, target_deg: float) -> dict | None:
    """EDEM's calibrated set(s) (``make transfer``: runs/<preset>/transferKK) simulated with both presets,
    against the experiment: per set before/after angle and error [deg]; None when no set ran in both."""
    t = {p: results.confirmation_runs(study_dir, p, target_deg, prefix="transfer") for p in (before, after)}
    if not all(len(v) for v in t.values()):
        return None
    ok = {p: v[np.isfinite(v["phi"]) & (v["status"] != "failed")].set_index("folder") for p, v in t.items()}
    names = sorted(set(ok[before].index) & set(ok[after].index))
    if not names:
        return None
    sets = []
    for n in names:
        rb, ra = ok[before].loc[n], ok[after].loc[n]
        sets.append({"set": n, "params": {k: float(rb[k]) for k in rb.index if k.startswith("x") and k[1:].isdigit()},
                     "before_deg": float(rb["phi"]), "after_deg": float(ra["phi"]),
                     "before_se_deg": float(rb["phi_se"]), "after_se_deg": float(ra["phi_se"]),
                     "before_error_deg": float(rb["phi"] - target_deg), "after_error_deg": float(ra["phi"] - target_deg),
                     "inconsistent_before": int(rb["inconsistent"]), "inconsistent_after": int(ra["inconsistent"])})
    return {"target_deg": target_deg, "what": "set(s) calibrated on the refit of the paper's Table 2 (EDEM) at the "
            "experimental angle, simulated with each YADE variant", "sets": sets}


def surfaces(study_dir: str | Path, before: str, after: str) -> dict:
    """The response surface of each preset's collected runs (results.surface_fit: the paper's procedure) and
    the refit of the paper's Table 2 (EDEM), term by term, beside the paper's printed Eq. 13: {"terms": [{term,
    before, after, edem, eq13} coefficients (deg per coded unit; absent = eliminated, None = that surface not
    fitted)], "fits": {name: {n, r2, r2_pred, rmse} or {why}}}. EDEM's refit leaves out the study's [paper]
    removed_runs, as the paper did."""
    study = load_study(study_dir)
    removed = tuple(study.paper["removed_runs"])
    fits = {}
    for name in (before, after):
        sf = fit_surface(results.collect(study_dir, name), study.factor_keys, paper_removed=removed)
        fits[name] = sf.fit if sf.fit is not None else sf.why
    fits["edem"] = fit_quadratic(read_runs_csv(str(study.table_path()), "phi"), study.factor_keys, "phi",
                                 alpha=ALPHA, exclude=removed)
    ps = printed_surface(study)                     # the paper's printed surface, study.toml [paper.surface]
    printed = ps.terms() if ps is not None else {}
    terms: list[str] = ["Intercept"]
    for f in fits.values():
        if not isinstance(f, str):
            terms += [t for t in f.term_names if t not in terms]
    terms += [t for t in printed if t not in terms]
    rows = [{"term": t, **{k: (None if isinstance(f, str) else float(f.terms.get(t, 0.0)))
                           for k, f in zip(("before", "after", "edem"), fits.values())},
             "eq13": float(printed.get(t, 0.0))} for t in terms]
    summary = {name: ({"why": f} if isinstance(f, str) else
                      {"n": int(f.n), "r2": float(f.r2), "r2_pred": float(f.r2_pred), "rmse": float(f.rmse)})
               for name, f in fits.items()}
    return {"before": before, "after": after, "terms": rows, "fits": summary}


def surfaces_markdown(sfc: dict) -> list[str]:
    """The term-by-term table of :func:`surfaces` (0 = eliminated by the backward elimination)."""
    b, a = sfc["before"], sfc["after"]
    fits = sfc["fits"]
    lines = ["", "## Response surfaces term by term", "",
             "Backward elimination at p > 0.1 (the paper's procedure) on each preset's runs and on the paper's Table 2 "
             "(EDEM, its removed run left out), beside the paper's printed Eq. 13 (interactions as regression "
             "coefficients, twice the printed matrix entry); coefficients in deg per coded unit, 0 = eliminated.", ""]
    why = [f"`{k}`: {v['why']}" for k, v in fits.items() if "why" in v]
    if why:
        return lines + ["Not fitted: " + "; ".join(why), ""]
    lines += [f"| term | YADE `{b}` | YADE `{a}` | EDEM (Table 2 refit) | EDEM (printed Eq. 13) |",
              "|---|---:|---:|---:|---:|"]
    lines += [f"| {r['term']} | {r['before']:+.2f} | {r['after']:+.2f} | {r['edem']:+.2f} | {r['eq13']:+.2f} |"
              for r in sfc["terms"]]
    lines += ["", "| fit | runs | R2 | predicted R2 | RMSE [deg] |", "|---|---:|---:|---:|---:|"]
    lines += [f"| {k} | {v['n']} | {v['r2']:.3f} | {v['r2_pred']:.3f} | {v['rmse']:.2f} |" for k, v in fits.items()]
    return lines


def loop_markdown(res: dict, df: pd.DataFrame) -> str:
    """The loop's result as Markdown: per-run angles before / after / EDEM, errors on the common runs, the
    residual's slopes on them, the centre point against the experiment. ``res`` as written by ``loop``."""
    c = res["compare"]
    b, a = c["before"]["preset"], c["after"]["preset"]
    runs = c["runs"]
    lines = [f"# Physical loop: `{b}` -> `{a}`", "",
             f"Made {res['made']} by `python3 -m analysis loop --study <study> --before {b} --after {a}` from the "
             "run summaries; residual = YADE phi - EDEM phi (Table 2) [deg]; +- = the run's standard deviation over "
             "its measuring phase (SE = its standard error of the mean).", "",
             f"| run | coded x | YADE `{b}` | YADE `{a}` | EDEM | residual before | residual after | change |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    star = lambda flag: "*" if flag == 1 else ""       # noqa: E731  (* = flagged inconsistent, as in Table 2)
    keys = [k for k in df.columns if k.startswith("x") and k[1:].isdigit()]
    for r in runs:
        row = df[df["run"] == r].iloc[0]
        coded = " ".join(f"{row[k]:+.0f}" if float(row[k]).is_integer() else f"{row[k]:+.2f}" for k in keys)
        lines.append(f"| {r} | {coded} | {row[f'phi_{b}']:.2f}{star(row[f'inconsistent_{b}'])} +- {row[f'sd_{b}']:.2f} "
                     f"(SE {row[f'se_{b}']:.2f}) | {row[f'phi_{a}']:.2f}{star(row[f'inconsistent_{a}'])} +- "
                     f"{row[f'sd_{a}']:.2f} (SE {row[f'se_{a}']:.2f}) | {row['edem_phi']:.2f}{star(row['edem_inconsistent'])} | "
                     f"{row[f'res_{b}']:+.2f} | {row[f'res_{a}']:+.2f} | {row[f'phi_{a}'] - row[f'phi_{b}']:+.2f} |")
    ch = c["change_after_minus_before"]
    lines += ["", f"On these {len(runs)} runs: RMSE against EDEM **{c['before']['rmse']:.2f} -> {c['after']['rmse']:.2f} deg**, "
              f"bias {c['before']['bias']:+.2f} -> {c['after']['bias']:+.2f}, largest |residual| "
              f"{c['before']['max_abs']:.2f} -> {c['after']['max_abs']:.2f}; mean change {ch['mean']:+.2f} deg "
              f"(SE {ch['se_from_run_se']:.2f} from the runs' own SEs). * = inconsistent (YADE: flagged, e.g. the bed "
              "slips on the wall; EDEM: the paper's * runs, \"complete particle slipping at wall\")."]
    cr, fa = c.get("consistent_runs"), c.get("flag_agreement")
    if cr is not None:
        lines += ["", f"On the runs consistent in EDEM and in both YADE variants ({', '.join(map(str, cr['runs'])) or 'none'}): "
                  + (f"RMSE against EDEM **{cr['before']['rmse']:.2f} -> {cr['after']['rmse']:.2f} deg**, bias "
                     f"{cr['before']['bias']:+.2f} -> {cr['after']['bias']:+.2f}." if cr["runs"] else "no error to give.")]
    if fa is not None:
        def _l(xs):
            return ", ".join(map(str, xs)) or "none"
        lines += ["", f"Inconsistent runs: EDEM {_l(fa['edem_flagged'])}; YADE `{b}` {_l(fa[b]['yade_flagged'])} "
                  f"(agrees with EDEM's flag on {fa[b]['agree']} of {fa[b]['of']}); YADE `{a}` {_l(fa[a]['yade_flagged'])} "
                  f"(agrees on {fa[a]['agree']} of {fa[a]['of']})."]
    rg = c.get("regime")
    if rg:
        lines += ["", "Regime against the paper's * runs (\"complete particle slipping at wall\"), run by run on these "
                  "runs: a bed that turns where the paper's slips can match EDEM's angle without being EDEM's bed, so "
                  "the regime is scored beside the RMSEs."]
        lines += regime_markdown(rg)
    rc = c.get("residual_on_common_runs")
    if rc:
        lines += ["", "The residual against each factor alone on these runs (deg per coded unit, +- SE, p):", "",
                  f"| factor | before (`{b}`) | after (`{a}`) |", "|---|---:|---:|"]
        for f in rc[b]["single"]:
            sb, sa = rc[b]["single"][f], rc[a]["single"].get(f)
            alias = f" (aliased with {', '.join(sb['aliased_with'])})" if sb["aliased_with"] else ""
            lines.append(f"| {f}{alias} | {sb['slope']:+.2f} +- {sb['se']:.2f} (p {sb['p']:.3f}) | "
                         + (f"{sa['slope']:+.2f} +- {sa['se']:.2f} (p {sa['p']:.3f})" if sa else "-") + " |")
    e = c.get("centre_vs_experiment")
    if e:
        lines += ["", f"Centre point (runs {', '.join(map(str, e['runs']))}) against the experiment's {e['target_deg']:g} deg: "
                  f"**{e['before_deg']:.2f} -> {e['after_deg']:.2f} deg** (error {e['before_error_deg']:+.2f} -> "
                  f"{e['after_error_deg']:+.2f}; EDEM {e['edem_deg']:.2f})."]
    tr = res.get("transfer_vs_experiment")
    for s in (tr or {}).get("sets", []):
        coded = ", ".join(f"{v:+.2f}" for v in s["params"].values())
        lines += ["", f"EDEM's calibrated set `{s['set']}` (coded {coded}; `make transfer`) against the experiment's "
                  f"{tr['target_deg']:g} deg: **{s['before_deg']:.2f} -> {s['after_deg']:.2f} deg** (SE "
                  f"{s['before_se_deg']:.2f}, {s['after_se_deg']:.2f}; error {s['before_error_deg']:+.2f} -> "
                  f"{s['after_error_deg']:+.2f})."]
    if res.get("surfaces"):
        lines += surfaces_markdown(res["surfaces"])
    return "\n".join(lines) + "\n"


def write_loop(study_dir: str, before: str | None, after: str | None, factor: str | None = None,
               out: str | None = None) -> str:
    """``python3 -m analysis loop``: the residual against EDEM and the experiment of ``before`` and ``after``,
    written as ``loop.json``, ``loop.md`` and ``residual.png`` (``factor`` on its residual panel) into ``out``
    (default ``STUDY/report/model_loop/<after>``); the lines to print."""
    import json
    import os
    import time
    from analysis.study.run_files import REPORT_DIGITS, json_safe, write_text_atomic
    from analysis.study.request import require_preset
    study = load_study(study_dir)
    before, after = require_preset(study, before, "--before"), require_preset(study, after, "--after")
    keys = study.factor_keys
    if factor is None:
        factor = study.screen.get("pair_factor") or keys[0]
    if factor not in keys:
        raise InputError(f"--factor {factor!r}: not a coded factor of {study.path} ({', '.join(keys)})")
    df = residual_frame(study_dir, [before, after])
    target = float(study.experiment["dynamic_angle_deg"])
    res = {"made": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "study": study.name, "target_deg": target,
           "residual_definition": "YADE phi - EDEM phi (Table 2), deg",
           "regression_before": regress_residual(df, before, keys),
           "compare": compare(df, before, after, target, keys),
           "transfer_vs_experiment": transfer_vs_experiment(study_dir, before, after, target),
           "surfaces": surfaces(study_dir, before, after),
           "runs": df.dropna(subset=[f"phi_{before}", f"phi_{after}"], how="all").to_dict("records")}
    out = out or os.path.join(study.directory, "report", "model_loop", after)
    os.makedirs(out, exist_ok=True)
    path, md = os.path.join(out, "loop.json"), os.path.join(out, "loop.md")
    safe = json_safe(res, REPORT_DIGITS)
    write_text_atomic(path, json.dumps(safe, indent=1) + "\n")
    fig = residual_figure(df, [before, after], factor, os.path.join(out, "residual.png"))
    write_text_atomic(md, loop_markdown(safe, df))
    c = res["compare"]
    rg = c["regime"]
    lines = [f"loop: runs {c['runs']}: RMSE vs EDEM {c['before']['rmse']:.2f} ({before}) -> "
             f"{c['after']['rmse']:.2f} deg ({after}); change {c['change_after_minus_before']['mean']:+.2f} deg",
             f"loop: regime agreement with the paper's * runs {rg[before]['agree']}/{rg[before]['of']} ({before}) -> "
             f"{rg[after]['agree']}/{rg[after]['of']} ({after})"]
    if "centre_vs_experiment" in c:
        e = c["centre_vs_experiment"]
        lines.append(f"loop: centre point vs experiment {target:g}: {e['before_deg']:.2f} -> {e['after_deg']:.2f} deg")
    for t in (res["transfer_vs_experiment"] or {}).get("sets", []):
        lines.append(f"loop: EDEM's calibrated set {t['set']} vs experiment {target:g}: {t['before_deg']:.2f} -> "
                     f"{t['after_deg']:.2f} deg")
    lines.append(f"loop: wrote {path}, {md} and {fig}")
    return "\n".join(lines)
