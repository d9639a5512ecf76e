"""The loop screen's page and figure: pure rendering of analysis.results.screen's record (screen.json)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from analysis.report.markdown import fmt_num, md_table  # noqa: E402
from analysis.results.residual_loop import regime_markdown  # noqa: E402
from analysis.study import run_files  # noqa: E402


def _f(v: Any, fmt: str = "+.2f") -> str:
    """fmt_num, signed by default: most of the page's numbers are changes."""
    return fmt_num(v, fmt)


def markdown(rec: dict, command: str) -> str:
    """screen.md: the points and why, one table per candidate (each point), and the ranking."""
    b = rec["baseline"]
    lines = [f"# Loop screen: candidates against `{b}`", "",
             f"Made {rec.get('made', '-')} by `{command}` from the run summaries. Residual = YADE phi - EDEM phi "
             f"(Table 2) [deg]; change = candidate - `{b}` at the same design run and seed, +- the SE of the two "
             f"runs' means combined; * = flagged (YADE: e.g. the bed slips on the wall; EDEM: the paper's * runs).",
             ""]
    if rec["points"]:
        lines += ["Decisive points chosen from the baseline's residual:", ""]
        lines += md_table(["run", "why"], [[str(p["run"]), p["why"]] for p in rec["points"]], align="rl") + [""]
    rows = []
    for c in rec["candidates"]:
        if c["pending"]:
            rows.append([f"`{c['preset']}`", ", ".join(map(str, c["points"])), "pending: runs "
                         + ", ".join(map(str, c["pending"])), "", "", "", "", "", ""])
            continue
        pr, pa, pt = c["predicted"], c["predicted_all"], c["points_rmse"]
        rows.append([f"`{c['preset']}`", ", ".join(map(str, c["points"])),
                     f"{_f(c['level']['mean'])} +- {_f(c['level']['se'], '.2f')}",
                     f"{_f(pt['before'], '.2f')} -> {_f(pt['after'], '.2f')} ({_f(pt['change'])} +- "
                     f"{_f(pt['change_se'], '.2f')})",
                     f"{_f(pr['rmse_now'], '.2f')} -> **{_f(pr['rmse'], '.2f')}** +- {_f(pr['rmse_se'], '.2f')}",
                     f"{_f(pa['rmse_now'], '.2f')} -> **{_f(pa['rmse'], '.2f')}** +- {_f(pa['rmse_se'], '.2f')}",
                     _regime_cell(c["regime"]), _f(c["cost_core_h"], ".2f"), _f(c["cost_over_baseline"], ".2f")])
    lines += ["## Ranking", "", "Level = mean change at the candidate's points whose bed turns (no YADE flag) in "
              "both variants; a bed that crosses the slip boundary is listed below the table, not averaged in. "
              "RMSE at the points = against EDEM, "
              "on the points consistent in both codes and both variants. Predicted = the RMSE of the full design, "
              "with the measured change where the candidate ran, its level at the turning beds it did not run, "
              "and no change at the slipping beds it did not run (SE: every measured change redrawn within its "
              "SE); consistent-run = on the runs consistent in EDEM and in the model (a bed the candidate makes "
              "turn joins them), all-run = on every run but the paper's removed ones, flags ignored (it counts "
              "the slipping beds' misses). Predicted regime agreement = the runs whose slip flag agrees with the "
              "paper's * runs (\"complete particle slipping at wall\"), the candidate's own flag where it ran and "
              "the baseline's elsewhere.", ""]
    lines += md_table(["candidate", "points", "level (deg)", "RMSE at the points", "predicted consistent-run RMSE",
                       "predicted all-run RMSE", "predicted regime agreement", "cost (core-h)", "cost / baseline's"],
                      rows) + [""]
    done = [c for c in rec["candidates"] if not c["pending"]]
    if done:
        lines += ["Regime against the paper's * runs: the baseline's own, and each candidate's predicted for the "
                  "full design (a bed made to turn where the paper's slips may match EDEM's angle without being "
                  "EDEM's bed, so the regime is scored beside the RMSEs):"]
        tables = {b: done[0]["regime"]["baseline"]}
        tables.update({c["preset"]: c["regime"]["predicted"] for c in done})
        lines += regime_markdown(tables) + [""]
    lines += _contrast_lines(rec)
    for c in rec["candidates"]:
        if not c["pending"] and c.get("regime_changes"):
            moved = [q for q in c["per_point"] if q["run"] in c["regime_changes"]]
            lines += [f"`{c['preset']}` moves run(s) across the slip boundary: " + "; ".join(
                f"run {q['run']} from {'slipping' if q['flag_before'] else 'turning'} at {q['baseline_deg']:.2f} to "
                f"{'slipping' if q['flag_after'] else 'turning'} at {q['candidate_deg']:.2f} deg (residual "
                f"{_f(q['residual_before'])} -> {_f(q['residual_after'])})" for q in moved) + "."]
            pr, pa = c["predicted"], c["predicted_all"]
            if pr.get("joined") or pr.get("left"):
                lines += [f"Its consistent runs: {', '.join(map(str, pr['joined'])) or 'none'} joined, "
                          f"{', '.join(map(str, pr['left'])) or 'none'} left."]
            lines += [""]
    for c in rec["candidates"]:
        if not c["pending"] and c["predicted_all"].get("unmeasured_slipping"):
            lines += [f"`{c['preset']}` has not run the slipping bed(s) "
                      f"{', '.join(map(str, c['predicted_all']['unmeasured_slipping']))}: the all-run prediction "
                      "keeps the baseline's miss there.", ""]
    rec_ = rec.get("recommendation")
    if rec_:
        lines += [_verdict(rec_), ""]
        for h in rec_.get("held_back", []):
            if h["preset"] != rec_["preset"]:
                lines += [f"`{h['preset']}` is held back: predicted gain {h['gain_deg']:+.2f} / "
                          f"{h['gain_all_deg']:+.2f} deg, but regime agreement {h['regime_baseline']} -> "
                          f"{h['regime_predicted']} of {h['regime_of']} (lost: runs {', '.join(map(str, h['lost']))}).",
                          ""]
    if rec["pending"]:
        lines += [f"Pending (not ranked): {', '.join('`' + p + '`' for p in rec['pending'])}.", ""]
    for c in rec["candidates"]:
        if c["pending"]:
            continue
        lines += [f"## `{c['preset']}` point by point", ""]
        lines += md_table(
            ["run", "EDEM", f"`{b}`", "candidate", "residual before", "residual after", "change", "core-h"],
            [[str(q["run"]), f"{q['edem_deg']:.2f}" + ("*" if q["edem_flag"] else ""),
              f"{q['baseline_deg']:.2f}" + ("*" if q["flag_before"] else ""),
              f"{q['candidate_deg']:.2f}" + ("*" if q["flag_after"] else ""), _f(q["residual_before"]),
              _f(q["residual_after"]), f"{_f(q['change'])} +- {q['change_se']:.2f}", _f(q["cost_core_h"], ".2f")]
             for q in c["per_point"]]) + [""]
    return "\n".join(lines)


def _contrast_lines(rec: dict) -> list[str]:
    """The study's contrasts of EDEM's table: EDEM's, the baseline's and each candidate's on its own runs."""
    if not rec.get("contrasts"):
        return []
    done = [c for c in rec["candidates"] if not c["pending"]]
    out = ["Contrasts of EDEM's table (study.toml [screen] contrasts: the mean angle of the plus runs minus that of "
           "the minus runs, +- SE from the runs' own): a candidate that reproduces one, EDEM's sign and at least "
           "its share of the size, earns a full design as a gain would; measured only where it screened every run "
           "of the contrast.", ""]
    head = ["contrast", "runs (plus; minus)", "EDEM", "reproduced at", f"`{rec['baseline']}`"] + [
        f"`{c['preset']}`" for c in done]
    rows = []
    for k, base in enumerate(rec["contrasts"]):
        row = [base["name"], f"{', '.join(map(str, base['plus']))}; {', '.join(map(str, base['minus']))}",
               _f(base["edem"]), f"{'<=' if base['edem'] < 0 else '>='} {_f(base['min_fraction'] * base['edem'])}",
               f"{_f(base['baseline'])} +- {_f(base['baseline_se'], '.2f')}"]
        for c in done:
            m = c.get("contrasts", [])[k] if len(c.get("contrasts", [])) > k else None
            if m is None or m["missing"]:
                row.append("not run: " + ", ".join(map(str, m["missing"])) if m else "-")
            else:
                row.append(f"{'**' if m['reproduced'] else ''}{_f(m['value'])} +- {_f(m['se'], '.2f')}"
                           f"{'** (reproduced)' if m['reproduced'] else ''}")
        rows.append(row)
    return out + md_table(head, rows) + [""]


def _regime_cell(g: dict) -> str:
    """'27 -> **21** / 28 (-6)': the baseline's regime agreement and the candidate's predicted one."""
    return (f"{g['baseline']['agree']} -> **{g['predicted']['agree']}** / {g['predicted']['of']} "
            f"({-g['loss']:+d})")


def _verdict(r: dict) -> str:
    """The recommendation's sentence: the best candidate's gains, its regime agreement and what follows."""
    on = r.get("on")
    if on == "contrast":
        why = f"it reproduces EDEM's {', '.join(r.get('reproduced', []))}"
    else:
        why = f"the {({'consistent': 'consistent-run', 'all': 'all-run'}).get(on)} gain reaches {r['min_gain_deg']:g} deg"
    regime = (f"regime agreement {r.get('regime_baseline', '-')} -> {r.get('regime_predicted', '-')} of "
              f"{r.get('regime_of', '-')}")
    allowed = r.get("max_regime_loss", 1)
    if r["full_design"] and r.get("regime_reason"):
        verdict = (f"**run the full design with it** ({why}), although its {regime} loses more than {allowed} run; "
                   f"the study's reason: {r['regime_reason']}")
    elif r["full_design"]:
        verdict = f"**run the full design with it** ({why}; {regime}, at most {allowed} lost)"
    elif on is not None:
        verdict = (f"**no full design**: {why}, but its {regime} loses {r['regime_loss']} runs, more than the "
                   f"{allowed} allowed; it may run only with a reason that outweighs them (study.toml [screen] "
                   f"regime_reasons)")
    else:
        verdict = (f"**no full design**: both gains are below {r['min_gain_deg']:g} deg"
                   + (", and it reproduces none of the study's contrasts" if r.get("contrasts_checked") else "")
                   + f" ({regime})")
    return (f"Best: `{r['preset']}`, predicted gain {r['gain_deg']:+.2f} deg on the consistent-run RMSE and "
            f"{_f(r.get('gain_all_deg'))} deg on the all-run RMSE: {verdict}.")


def figure(rec: dict, path: str | Path) -> str:
    """Residual against EDEM at each point: the baseline, and each measured candidate with its SE."""
    done = [c for c in rec["candidates"] if not c["pending"]]
    runs = sorted({q["run"] for c in done for q in c["per_point"]})
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    ax.axhline(0.0, color="0.6", lw=0.8)
    if runs:
        xs = {r: k for k, r in enumerate(runs)}
        base = {q["run"]: q["residual_before"] for c in done for q in c["per_point"]}
        ax.plot([xs[r] for r in runs], [base[r] for r in runs], "ks", label=f"{rec['baseline']} (baseline)")
        for k, c in enumerate(done):
            dx = 0.12 * (k + 1)
            ax.errorbar([xs[q["run"]] + dx for q in c["per_point"]], [q["residual_after"] for q in c["per_point"]],
                        yerr=[q["change_se"] for q in c["per_point"]], fmt="o", capsize=3, label=c["preset"])
        ax.set_xticks(range(len(runs)), [str(r) for r in runs])
        ax.set_xlabel("design run")
    ax.set_ylabel("YADE - EDEM angle (deg)")
    ax.set_title("Loop screen: residual at the decisive points")
    if runs:
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    out = run_files.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out
