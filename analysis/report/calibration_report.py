"""The sequential calibration's page and figure: pure rendering of what analysis.runs.calibrate computed.

``markdown(record, names)`` renders ``calibration.json`` (the confirmed family, the rounds with their proposals,
surrogate and outcome, the surrogate's leave-one-out check beside the quadratic's); ``family_figure`` draws the
surrogate's target contour, the regime boundary and every run over the two free factors.
"""
from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.report.markdown import fmt_num as _f, md_table  # noqa: E402
from analysis.study import run_files  # noqa: E402



def markdown(rec: dict, names: dict[str, str], units: dict[str, str] | None = None) -> list[str]:
    """Lines of the calibration section (``names``: factor key -> parameter name)."""
    std = rec["standard"]
    free = rec["free"]
    cols = [names[k] for k in free]
    what = ("every measurement above met: replicated mean within its band, SE of the mean <= its se_max"
            if rec.get("measurements") else
            f"replicated mean within {std['tol']:g} deg of {rec['target_deg']:g}, SE of the mean <= {std['se_max']:g}")
    lines = [f"Standard: {what} (the larger of the replicates' spread and the runs' own SEs), no flag, every "
             f"replicate's wall layer turning at >= {std['wall_min']:g} of the drum's; proposals where the surrogate "
             f"gives P(wall ratio >= {std['wall_min']:g}) >= {std['p_min']:g}. Stopped: **{rec['stopped']}** after "
             f"{rec['new_evaluations']} new run(s) in {len(rec['rounds'])} round(s).", ""]
    cost = rec.get("cost")
    if cost and cost["runs"]:
        mins = sorted(cost["minutes"].values())
        lines += [f"Cost so far: {cost['runs']} finished calibration run(s), **{cost['core_hours']:.1f} core-hours** "
                  f"({mins[0]:.0f}-{mins[-1]:.0f} min a run, median {statistics.median(mins):.0f}; wall time x threads "
                  "from each run's summary).", ""]
    conf = rec.get("confirmed") or []
    lines += [f"### Confirmed sets: {len(conf)} of {len(rec['slots'])}", ""]
    if conf:
        rows = [[str(c["slot"])] + [_f(c["params"][n], ".4g") for n in cols]
                + [_f(c["mean_deg"]), _f(c["se_deg"]), f"{_f(c['mean_deg'] - rec['target_deg'], '+.2f')}",
                   _f(c["wall_ratio"]), str(c["calls"]), ", ".join(f"`{r}`" for r in c.get("runs", []))]
                for c in conf]
        lines += md_table(["slot"] + cols + ["mean [deg]", "SE", "offset", "min wall ratio", "runs", "folders"],
                          rows, "l" + "r" * (len(cols) + 5) + "l") + [""]
    else:
        lines += ["None yet.", ""]
    chk = rec.get("surrogate_check")
    if chk:
        lines += ["### The surrogate, measured: leave-one-out on every finished run", "",
                  f"Each finished run of the preset left out in turn, both models refitted on the rest and asked for "
                  f"it. On the {chk['n_turning']} runs whose bed turns with the drum (wall ratio >= "
                  f"{chk['turning_ratio']:g}):", ""]
        lines += md_table(["model", "fitted to", "LOO RMSE [deg]", "worst miss [deg]"],
                          [[m["model"], m["fitted_to"], _f(m["rmse"]), f"{_f(m['worst'], '+.2f')} ({m['worst_run']})"]
                           for m in chk["models"]], "llrl") + [""]
        w = chk["wall"]
        lines += [f"Regime, from the wall ratio as a continuous quantity: LOO RMSE of the wall ratio {_f(w['rmse'])}; "
                  f"the slip flag (ratio < {chk['turning_ratio']:g}) predicted right on {w['flag_right']} of "
                  f"{w['n']} runs.", ""]
    lines += ["### Rounds", ""]
    rows = []
    for r in rec["rounds"]:
        got = {o["name"]: o for o in r.get("outcome", [])}
        for p in r["proposals"]:
            o = got.get(p["name"])
            why = "; ".join(o["flags"]) if o is not None else ""
            meas = "running or not run" if o is None else (
                (why if why.startswith("failed") else "failed: " + why) if o["angle"] is None else
                f"{_f(o['angle'])} +- {_f(o['se'])}, wall {_f(o['wall'])}" + (" (flagged)" if o["flags"] else ""))
            phys = p.get("params") or {}
            rows.append([str(r["round"]), p["name"], str(p["slot"] + 1)] + [_f(phys.get(n), ".4g") for n in cols]
                        + [p["why"], f"{_f(p['pred'])} +- {_f(p['pred_sd'])}", _f(p["wall_pred"]),
                           _f(p["p_turning"]), meas])
    lines += md_table(["round", "run", "slot"] + cols + ["why", "surrogate [deg]", "wall (pred.)",
                                                          f"P(wall >= {std['wall_min']:g})", "measured [deg]"],
                      rows, "lll" + "r" * len(cols) + "lrrrl") + [""]
    if rec["rounds"]:
        s = rec["rounds"][-1]["surrogate"]
        ls = ", ".join(f"{k} {v:g}" for k, v in s["angle"]["length_scales"].items())
        lw = ", ".join(f"{k} {v:g}" for k, v in s["wall"]["length_scales"].items())
        lines += [f"Last round's surrogate: angle GP on {s['angle']['n_runs']} turning runs (length scales, coded: "
                  f"{ls}; white noise sd {s['angle']['white_sd']:g} deg), wall GP on {s['wall']['n_runs']} runs "
                  f"(logit; {lw}). Proposal step {max(r.get('propose_s', 0) for r in rec['rounds']):.1f} s at most "
                  "per round.", ""]
    return lines


def family_figure(path: str | Path, grid_a: np.ndarray, grid_b: np.ndarray, angle: np.ndarray, p_ok: np.ndarray,
                  wall: np.ndarray, target: float, p_min: float, wall_min: float, labels: Sequence[str],
                  runs: Sequence[dict], confirmed: Sequence[dict]) -> Path:
    """The calibration's map over the two free factors (physical units on the axes): the surrogate's angle, its
    target contour (red), the regime boundary P(wall >= wall_min) = p_min (dashed) and the median wall = 0.5 line
    (dotted), every run (``runs``: dicts a, b, kind in ccd/confirm/transfer/calib, slipping), the confirmed sets."""
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    angle, p_ok, wall = (np.round(v, 6) for v in (angle, p_ok, wall))
    cs = ax.contourf(grid_a, grid_b, angle, levels=np.arange(30, 72, 3), cmap="viridis", extend="both")
    fig.colorbar(cs, ax=ax, label="surrogate angle [deg] (turning regime)")
    ax.contour(grid_a, grid_b, angle, levels=[target], colors="red", linewidths=2.0)
    ax.contour(grid_a, grid_b, p_ok, levels=[p_min], colors="white", linewidths=1.4, linestyles="--")
    ax.contour(grid_a, grid_b, wall, levels=[0.5], colors="0.85", linewidths=1.0, linestyles=":")
    ax.plot([], [], color="red", lw=2, label=f"surrogate = {target:g} deg")
    ax.plot([], [], color="white", lw=1.4, ls="--", label=f"P(wall >= {wall_min:g}) = {p_min:g}")
    ax.plot([], [], color="0.85", lw=1.0, ls=":", label="wall ratio 0.5 (slip flag)")
    style = {"ccd": dict(marker="x", color="k", s=18, label="CCD (projected)"),
             "confirm": dict(marker="s", facecolor="none", edgecolor="k", s=30, label="confirmations"),
             "transfer": dict(marker="D", facecolor="none", edgecolor="k", s=30, label="EDEM's set"),
             "calib": dict(marker="o", color="orange", edgecolor="k", s=34, label="calibration runs")}
    for kind, st in style.items():
        pts = [r for r in runs if r["kind"] == kind]
        if pts:
            ax.scatter([r["a"] for r in pts], [r["b"] for r in pts], zorder=3, clip_on=False, **st)
    slip = [r for r in runs if r.get("slipping")]
    if slip:
        ax.scatter([r["a"] for r in slip], [r["b"] for r in slip], marker="o", facecolor="none", edgecolor="red",
                   s=70, zorder=3, clip_on=False, label="bed slipped (flag)")
    return _finish_map(fig, ax, path, grid_a, grid_b, labels, confirmed, 220, "confirmed sets",
                       "Sequential calibration: the target set where the bed turns with the drum")


def _finish_map(fig, ax, path: str | Path, grid_a: np.ndarray, grid_b: np.ndarray, labels: Sequence[str],
                confirmed: Sequence[dict], star_size: float, star_label: str, title: str) -> Path:
    """What both calibration maps end with: the confirmed set(s) as stars, the box, axis labels, legend and
    title; the figure saved and closed."""
    if confirmed:
        ax.scatter([c["a"] for c in confirmed], [c["b"] for c in confirmed], marker="*", color="gold",
                   edgecolor="k", s=star_size, zorder=4, clip_on=False, label=star_label)
    ax.set_xlim(grid_a.min(), grid_a.max())
    ax.set_ylim(grid_b.min(), grid_b.max())
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.legend(fontsize=7, loc="upper right", framealpha=0.85)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    run_files.save_figure(fig, path, 120)
    plt.close(fig)
    return Path(path)


# ---- the joint calibration's page and map -------------------------------------------------------------------
def joint_markdown(rec: dict, names: dict[str, str]) -> list[str]:
    """Lines of a joint calibration's section: its measurements and how the confirmed set meets them, whether
    they identify one set, the 95 % region, each observable's surrogate."""
    ms, reg = rec["measurements"], rec["region"]
    ident = rec["identified"]
    free = [names[k] for k in rec["free"]]
    lines = [f"Aimed at {len(ms)} measurements at once. **Identified: {str(ident).lower()}** "
             f"({'one set: the 95 % region is one piece no wider than' if ident else 'the 95 % region is not one piece no wider than'} "
             f"{reg['identified_extent']:g} coded units in each free factor; the loop "
             f"{('confirmed its mode' if rec.get('confirmed') else 'replicates its mode') if rec['mode'] == 'identify' else 'traced the family along the angle'}).", ""]
    conf = (rec.get("confirmed") or [rec.get("point")])[0]
    what = "confirmed set" if rec.get("confirmed") else "the mode's runs so far"
    rows = []
    for m in ms:
        lab = m["observable"] + (f"@{m['preset']}" if m.get("preset") else "")
        got = (conf or {}).get("measurements", {}).get(lab) if conf else None
        band = max(m["tol"], 2.0 * math.sqrt(m["se"] ** 2 + got["se"] ** 2)) if got else None
        rows.append([f"`{lab}`", _f(m["value"], ".4g"), _f(m["se"], ".3g"), _f(m["tol"], ".3g"),
                     _f(m["se_max"], ".3g"),
                     f"{_f(got['mean'], '.4g')} +- {_f(got['se'], '.2g')} ({got['n']})" if got else "-",
                     (_f(got["mean"] - m["value"], "+.3g") + f" (band {_f(band, '.3g')})") if got else "-"])
    lines += md_table(["observable", "measured", "SE", "tol", "se_max", f"{what}: mean +- SE (n)",
                       "offset"], rows, "lrrrrrr") + [""]
    if conf and not rec.get("confirmed"):
        lines += ["The mode's point: " + ", ".join(f"{n} {conf['params'][n]:.4g}" for n in free) + ".", ""]
    ext = reg["extent_coded"]
    lines += [f"95 % region ({reg['pieces']} piece(s)): " + "; ".join(
        f"{names[k]} {reg['range'][names[k]][0]:.4g}-{reg['range'][names[k]][1]:.4g} ({ext[k]:.2f} coded)"
        for k in rec["free"]) + "; mode " + ", ".join(f"{n} {reg['mode'][n]:.4g}" for n in free) + ".", ""]
    if rec.get("stop_detail"):
        lines += [f"Stopped because {rec['stop_detail']}.", ""]
    nxt = rec.get("next_measurement") or {}
    if nxt.get("ranked"):
        b = nxt.get("best")
        lines += [("**The measurement that would identify one set:** " + (
            f"`{b['observable']}` (the confirmed sets' means {b['spread']:.4g} +- {b['se']:.2g} apart, z "
            f"{b['z']:.1f}; the closest two z {b['closest_pair_z']:.1f}), from the runs already made."
            if b else "none of the runs' other observables tells the sets apart.")), ""]
        lines += md_table(["observable", "measured here", "spread", "z", "closest pair z"],
                          [[f"`{r['observable']}`", "yes" if r["measured"] else "no",
                            f"{r['spread']:.4g} +- {r['se']:.2g}", _f(r["z"], ".1f"), _f(r["closest_pair_z"], ".1f")]
                           for r in nxt["ranked"]], "llrrr") + [""]
    sur = rec.get("surrogates") or {}
    if sur:
        lines += md_table(["surrogate", "turning runs", "fill-to-fill sd", "length scales (coded)"],
                          [[f"`{k}`", str(v["n_runs"]), _f(v["scatter_sd"], ".3g"),
                            ", ".join(f"{a} {b:g}" for a, b in v["length_scales"].items())] for k, v in sur.items()],
                          "lrrl") + [""]
    return lines


def joint_figure(path: str | Path, grid_a: np.ndarray, grid_b: np.ndarray, fields: dict[str, np.ndarray],
                 targets: dict[str, float], region: np.ndarray, p_ok: np.ndarray, p_min: float, wall_min: float,
                 labels: Sequence[str], runs: Sequence[dict], confirmed: Sequence[dict]) -> Path:
    """The joint calibration's map over the two free factors (physical units): the angle's and the depth's
    surrogate contours (thin), each measured value's contour (thick), the 95 % region (hatched), the regime
    boundary, the library's and the study's own runs, the confirmed set."""
    colours = {"dynamic_angle_deg": "red", "flowing_layer_depth_dp": "tab:blue", "surface_velocity_m_s": "tab:green",
               "com_angle_deg": "tab:purple"}
    fig, ax = plt.subplots(figsize=(6.6, 5.2))
    for name, z in fields.items():
        z = np.round(z, 6)
        c = colours.get(name, "0.3")
        if name in ("dynamic_angle_deg", "flowing_layer_depth_dp"):
            cs = ax.contour(grid_a, grid_b, z, levels=8, colors=c, linewidths=0.6, alpha=0.55)
            ax.clabel(cs, fontsize=6, fmt="%.3g")
        if name in targets:
            ax.contour(grid_a, grid_b, z, levels=[targets[name]], colors=c, linewidths=2.2)
            ax.plot([], [], color=c, lw=2.2, label=f"{name} = {targets[name]:g} (surrogate)")
    ax.contourf(grid_a, grid_b, region.astype(float), levels=[0.5, 1.5], colors="none", hatches=["////"])
    ax.contour(grid_a, grid_b, region.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    ax.plot([], [], color="k", lw=1.2, label="95 % region (hatched)")
    ax.contour(grid_a, grid_b, np.round(p_ok, 6), levels=[p_min], colors="0.4", linewidths=1.2, linestyles="--")
    ax.plot([], [], color="0.4", lw=1.2, ls="--", label=f"P(wall >= {wall_min:g}) = {p_min:g}")
    lib = [r for r in runs if r["kind"] == "library"]
    own = [r for r in runs if r["kind"] != "library"]
    if lib:
        ax.scatter([r["a"] for r in lib], [r["b"] for r in lib], marker="x", color="0.35", s=16, zorder=3,
                   clip_on=False, label="library runs (projected)")
    if own:
        ax.scatter([r["a"] for r in own], [r["b"] for r in own], marker="o", color="orange", edgecolor="k", s=36,
                   zorder=3, clip_on=False, label="this study's runs")
    return _finish_map(fig, ax, path, grid_a, grid_b, labels, confirmed, 240, "confirmed set",
                       "Joint calibration: where every measurement is met at once")
