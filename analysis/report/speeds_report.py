"""make speeds' page and figure: pure rendering of analysis.results.speeds' record (speeds.json)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.report.markdown import fmt_num as _f, md_table  # noqa: E402
from analysis.study import run_files  # noqa: E402



def _cell(p: dict) -> str:
    if "mean_deg" not in p:
        return "failed" if p["n_failed"] else "pending"
    flag = " *" if p.get("flags") else ""
    more = f" ({p['n_pending']} pending)" if p["n_pending"] else ""
    return f"{p['mean_deg']:.2f} +- {p['se_deg']:.2f}, wall {_f(p.get('wall_min'))}{flag}{more}"


def markdown(rec: dict, names: list[str], command: str) -> str:
    """speeds.md: the sets, their angle at every speed, the spread per speed and the speed that tells them apart."""
    base = rec["base"]
    speeds = rec["by_speed"]
    lines = [f"# The confirmed family of `{base}` at other drum speeds", "",
             f"Made {rec.get('made', '-')} by `{command}` from `report/{base}/calibration.json` and the run "
             f"summaries ({rec['runs_ended']} of {rec['runs_planned']} runs ended). Every set gives "
             f"{rec['target_deg']:g} deg at the calibration's speed, so the angle cannot tell them apart there; "
             "each is run again at the other speeds, each run a fill of its own (its own seed, from its run id). "
             "Mean +- SE (deg, the "
             "larger of the replicates' spread and the runs' own SEs), the wall layer's rotation over the drum's, "
             "* = flagged. Figure: [speeds.png](speeds.png).", ""]
    lines += ["## Sets", ""]
    lines += md_table(["set"] + names, [[str(s["set"])] + [format(s["params"][n], ".4g") for n in names]
                                        for s in rec["sets"]]) + [""]
    lines += ["## Angle at each speed", ""]
    header = ["set"] + [f"{s['rpm']:g} rpm (`{s['preset']}`)" for s in speeds]
    rows = [[str(rec["sets"][k]["set"])] + [_cell(s["points"][k]) for s in speeds] for k in range(len(rec["sets"]))]
    sp = ["spread (max - min)"] + [("-" if s["spread"] is None else
                                    f"{s['spread']['spread_deg']:.2f} +- {s['spread']['se_deg']:.2f} "
                                    f"(z {s['spread']['z']:.1f}; set {s['spread']['high_set']} - set "
                                    f"{s['spread']['low_set']})") for s in speeds]
    lines += md_table(header, rows + [sp]) + [""]
    best = rec["most_telling"]
    if best is None:
        lines += ["No other speed measured for every set yet: the speed at which their angles part is not known.",
                  ""]
    else:
        lines += [f"The sets' angles differ most at {best['rpm']:g} rpm: set {best['high_set']} stands "
                  f"{best['spread_deg']:.2f} +- {best['se_deg']:.2f} deg above set {best['low_set']} "
                  f"(z {best['z']:.1f}).", ""]
    nxt = rec.get("next")
    if nxt:
        lines += [f"**The measurement that tells them apart** is not necessarily an angle: every observable at "
                  f"every speed is ranked in [measurements.md](measurements.md). Best: `{nxt['observable']}` at "
                  f"{nxt['rpm']:g} rpm, z {nxt['z']:.1f} (closest two sets z {nxt['closest_pair_z']:.1f}), "
                  f"{nxt['extra_runs']} extra run(s).", ""]
    return "\n".join(lines)


def figure(rec: dict, path: str | Path, names: list[str]) -> str:
    """Angle against drum speed, one line per set (SE bars; labelled with its ``names`` values), the target at
    the calibration's speed."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    speeds = rec["by_speed"]
    n = len(rec["sets"])
    for k in range(n):
        pts = [(s["rpm"], s["points"][k]) for s in speeds if "mean_deg" in s["points"][k]]
        dx = (k - (n - 1) / 2) * 0.35
        ax.errorbar([r + dx for r, _ in pts], [p["mean_deg"] for _, p in pts], yerr=[p["se_deg"] for _, p in pts],
                    fmt="o-", capsize=3, label=f"set {rec['sets'][k]['set']}: " + ", ".join(
                        f"{n} {rec['sets'][k]['params'][n]:.3g}" for n in names))
    base = next(s for s in speeds if s["source"] == "calibration")
    ax.plot([base["rpm"]], [rec["target_deg"]], "k*", ms=12, label=f"experiment {rec['target_deg']:g} deg")
    ax.set_xlabel("drum speed (rpm)")
    ax.set_ylabel("dynamic angle of repose (deg)")
    ax.set_title(f"The confirmed sets of {rec['base']} at other speeds")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    out = run_files.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out


# ---- which measurement to make next (analysis.results.next_measurement) -------------------------------------
def next_markdown(rec: dict, command: str) -> str:
    """measurements.md: every observable at every condition, ranked by how clearly it tells the family apart."""
    lines = [f"# Which measurement to make next: the confirmed family of `{rec['base']}`", "",
             f"Made {rec.get('made', '-')} by `{command}` from the runs already made: the {rec['n_sets']} confirmed "
             f"sets' own runs at the calibration's speed and their runs at the `[speeds]` presets. All give the "
             "measured angle at the calibration's speed. For each observable (docs/observables.md) and condition: "
             "each set's mean +- SE (fill-to-fill sd pooled over the sets' replicates, over sqrt n), the spread "
             "max - min with its SE and z, the closest two sets' z, and the cost of the measurement in extra runs "
             "of the model (0: an observable of the runs already made; one run a set: another speed). Figure: "
             "[measurements.png](measurements.png).", ""]
    for s in rec["sets"]:
        lines.append(f"- set {s['set']}: " + ", ".join(f"{k} {v:.4g}" for k, v in s["params"].items()
                                                      if k in ("static_friction", "rolling_friction")))
    lines.append("")
    best = rec["best"]
    if best:
        lines += [f"**Best next measurement: `{best['observable']}` at {best['rpm']:g} rpm (`{best['preset']}`)**: "
                  f"spread {best['spread']:.4g} +- {best['se']:.2g} (z {best['z']:.1f}; the closest two sets "
                  f"z {best['closest_pair_z']:.1f}), cost **{best['extra_runs']} extra run(s)**"
                  + (" (it is in the runs the calibration already made)" if best["extra_runs"] == 0 else "") + ".",
                  ""]
    rows = []
    for i, e in enumerate(rec["ranked"], 1):
        sp = e["spread"]
        rows.append([str(i), f"`{e['observable']}`" + ("" if e["lab"] else " (not a lab measurement)"),
                     f"{e['rpm']:g} (`{e['preset']}`)", str(e["extra_runs"])]
                    + [f"{p['mean']:.4g} +- {p['se']:.2g} ({p['n']})" for p in e["sets"]]
                    + [f"{sp['spread']:.4g} +- {sp['se']:.2g}", f"{sp['z']:.1f}", f"{sp['closest_pair_z']:.1f}"])
    lines += md_table(["rank", "observable", "rpm", "extra runs"] + [f"set {s['set']}" for s in rec["sets"]]
                      + ["spread", "z", "closest pair z"], rows,
                      "llrr" + "r" * len(rec["sets"]) + "rrr") + [""]
    if rec["unranked"]:
        lines += ["Not ranked (a set without two runs there): " + ", ".join(
            f"`{u['observable']}` at `{u['preset']}`" for u in rec["unranked"]) + ".", ""]
    return "\n".join(lines)


def next_figure(rec: dict, path: str | Path) -> str:
    """z of every ranked measurement (log scale), coloured by its cost; the closest pair's z as a tick."""
    ranked = [e for e in rec["ranked"] if e["lab"]]
    fig, ax = plt.subplots(figsize=(6.8, 0.32 * len(ranked) + 1.4))
    labels = [f"{e['observable']} @ {e['rpm']:g} rpm" for e in ranked]
    z = [max(e["spread"]["z"], 1e-2) for e in ranked]
    pz = [max(e["spread"]["closest_pair_z"], 1e-2) for e in ranked]
    colours = ["tab:green" if e["extra_runs"] == 0 else "tab:orange" for e in ranked]
    y = np.arange(len(ranked))[::-1]
    ax.barh(y, z, color=colours)
    ax.scatter(pz, y, marker="|", s=160, color="k", zorder=3, label="closest two sets' z")
    ax.axvline(2.0, color="0.4", ls="--", lw=1)
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("z of the spread between the sets (log)")
    ax.bar(0, 0, color="tab:green", label="0 extra runs (same runs)")
    ax.bar(0, 0, color="tab:orange", label="one run a set (another speed)")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"What tells the {rec['n_sets']} confirmed sets of {rec['base']} apart", fontsize=9)
    fig.tight_layout()
    out = run_files.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out
