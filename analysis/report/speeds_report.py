"""make speeds' page and figure: pure rendering of analysis.results.speeds' record (speeds.json)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from analysis.report.markdown import md_table  # noqa: E402
from analysis.study import run_files  # noqa: E402


def _f(v: Any, fmt: str = ".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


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
        lines += ["No other speed measured for every set yet: the speed that tells the sets apart is not known.", ""]
    else:
        clear = best["z"] >= 2.0
        lines += [f"**The sets differ most at {best['rpm']:g} rpm**: set {best['high_set']} stands "
                  f"{best['spread_deg']:.2f} +- {best['se_deg']:.2f} deg above set {best['low_set']} "
                  f"(z {best['z']:.1f}). " + (
                      f"A measured angle at {best['rpm']:g} rpm is the experiment that chooses among them."
                      if clear else "That is within two SEs: more replicates, or another speed, are needed "
                      "before a measurement there could choose among them."), ""]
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
