"""The cross-check table and figure: EDEM (Table 2), the study's YADE presets and LIGGGHTS cdt at the
cross-check points (``<study>/report/crosscheck/crosscheck.{csv,md,png}``). Regenerable at any time: points or
YADE runs that do not exist yet are blank (marked pending), never guessed.

Which points, axial pairs, notes and YADE presets: the study's ``[crosscheck]`` table (study.toml); a point's
role and a pair's label are read from the design.
"""
from __future__ import annotations

import math
import os
import re
from datetime import datetime

import numpy as np
import pandas as pd

from analysis.crosscheck.liggghts_input import COHESION_MODES, rules
from analysis.errors import InputError
from analysis.results import runs_table
from analysis.stats.design import design_from_study
from analysis.study import run_files
from analysis.study.definition import Study

# LIGGGHTS variants: (column, cohesion, lever, label); the first is the cross-check itself
LIGGGHTS_CODES = (("liggghts_cdt", "matched", "rstar", "LIGGGHTS cdt"),
                  ("liggghts_cdt_cohoff", "off", "rstar", "LIGGGHTS cdt, no cohesion"),
                  ("liggghts_cdt_leveryade", "matched", "yade", "LIGGGHTS cdt, YADE's lever"))
# the parameters' symbols in the table's words
SYMBOLS = {"shear_modulus": "G", "restitution": "e", "static_friction": "mu_s", "rolling_friction": "mu_r",
           "interface_energy": "gamma"}


def yade_presets(study: Study) -> list[tuple[str, str]]:
    """(preset, column label) of the YADE presets set beside LIGGGHTS, in table order."""
    return list(rules(study)["yade"].items())


def short_flags(status: str, reason: str) -> str:
    """Health flags as short words: slip, unsettled, unsteady, unreadable, failed."""
    if status == "failed":
        return "failed"
    reason = reason or ""
    out = [w for key, w in (("slips", "slip"), ("not settled", "unsettled"), ("no steady", "unsteady"),
                            ("unreadable", "unreadable"), ("not measurable", "unreadable")) if key in reason]
    return ",".join(dict.fromkeys(out))


def symbol(study: Study, key: str) -> str:
    """The table's symbol of factor ``key`` (x1..xk): 'G', 'mu_r', ..."""
    name = study.factor(key).name
    return SYMBOLS.get(name, name)


def role(coded: dict, study: Study) -> str:
    """What the design point at ``coded`` (factor key -> coded level) is: 'centre', '<factor> axial low|high' (one
    factor off the centre, beyond +-1), or 'factorial' with the study's [crosscheck] factorial_notes that apply."""
    off = {k: v for k, v in coded.items() if abs(v) > 1e-9}
    if not off:
        return "centre"
    if len(off) == 1 and abs(next(iter(off.values()))) > 1:
        (k, v), = off.items()
        return f"{symbol(study, k)} axial {'high' if v > 0 else 'low'}"
    parts = [n["note"] for n in rules(study)["factorial_notes"] if abs(coded[n["factor"]] - n["level"]) < 1e-9]
    return "factorial" + (": " + ", ".join(parts) if parts else "")


def pair_label(study: Study, design: pd.DataFrame, low: int, high: int) -> str:
    """'mu_r 0.004 -> 0.246 (runs 23 -> 24)': the one factor the two design runs differ in, at its tabulated levels
    (``design``: design_from_study indexed by run); InputError for a pair that is not one factor's."""
    if low not in design.index or high not in design.index:
        raise InputError(f"{study.path}: [crosscheck] axial pair {low} -> {high}: no such design run")
    a, b = design.loc[low], design.loc[high]
    keys = [k for k in study.factor_keys if abs(float(a[k]) - float(b[k])) > 1e-9]
    if len(keys) != 1:
        raise InputError(f"{study.path}: [crosscheck] axial pair {low} -> {high} differs in {len(keys)} factors, "
                         "not one")
    f = study.factor(keys[0])

    def level(coded: float) -> float:
        return f.levels[int(np.argmin([abs(float(coded) - c) for c in f.coded_levels]))]

    return f"{symbol(study, f.key)} {level(a[f.key]):g} -> {level(b[f.key]):g} (runs {low} -> {high})"


def centre_runs(design: pd.DataFrame, study: Study) -> list[int]:
    """The design's centre runs (every factor at coded 0), in run order."""
    at_centre = np.all(np.abs(design[study.factor_keys].to_numpy(float)) < 1e-9, axis=1)
    return [int(r) for r in design.index[at_centre]]


def liggghts_summary(study: Study, run: int, cohesion: str, lever: str = "rstar") -> tuple[dict | None, str]:
    """(summary or None, state) of a LIGGGHTS point: state 'done', 'running' (a .partial folder) or 'pending'."""
    assert cohesion in COHESION_MODES
    label = (f"run{run:02d}" + ("" if cohesion == "matched" else f"_coh{cohesion}")
             + ("" if lever == "rstar" else f"_lever{lever}"))
    folder = os.path.join(str(study.directory), "crosscheck", "liggghts_cdt", label)
    s = run_files.read_summary(folder)
    if s is not None:
        return s, "done"
    return None, "running" if os.path.isdir(folder + ".partial") else "pending"


def points_with_results(study: Study) -> tuple[int, ...]:
    """The study's [crosscheck] points, then any other design point with a finished LIGGGHTS folder (``runNN``),
    in run order."""
    points = rules(study)["points"]
    root = os.path.join(str(study.directory), "crosscheck", "liggghts_cdt")
    found = {int(m.group(1)) for name in (os.listdir(root) if os.path.isdir(root) else [])
             if (m := re.fullmatch(r"run(\d+)", name)) and run_files.read_summary(os.path.join(root, name))}
    return tuple(points) + tuple(sorted(found - set(points)))


def _interval(summary: dict) -> tuple[float, float] | None:
    """(start, end) [POSIX s] of a finished run: its summary's date (written at the end) less its wall time."""
    try:
        end = datetime.strptime(summary["date"], "%Y-%m-%dT%H:%M:%S%z").timestamp()
        return end - float(summary["wall_time_s"]), end
    except (KeyError, TypeError, ValueError):
        return None


SIDE_BY_SIDE_OVERLAP = 0.95     # share of the LIGGGHTS point's wall time that the YADE run must cover


def side_by_side(yade: dict, liggghts: dict) -> dict | None:
    """Wall-time comparison of a YADE run and the LIGGGHTS point of the same design point that ran at the same
    time on the same machine (one core each; the YADE run covers >= 95 % of the LIGGGHTS point's wall time), or
    None. Seconds are wall seconds; "simulated" = the run's simulated time at its end (its own phase rules)."""
    a, b = _interval(yade), _interval(liggghts)
    if a is None or b is None or yade.get("run") != liggghts.get("run") or b[1] <= b[0]:
        return None
    overlap = max(0.0, min(a[1], b[1]) - max(a[0], b[0])) / (b[1] - b[0])
    if overlap < SIDE_BY_SIDE_OVERLAP:
        return None
    ys, ls = float(yade["phases"]["end_s"]), float(liggghts["phases"]["end_s"])
    yw, lw = float(yade["wall_time_s"]), float(liggghts["wall_time_s"])
    return {"run": int(yade["run"]), "yade_preset": yade.get("preset"), "overlap": overlap,
            "yade_wall_s": yw, "liggghts_wall_s": lw, "yade_simulated_s": ys, "liggghts_simulated_s": ls,
            "yade_steps": int(yade["steps"]), "liggghts_steps": int(liggghts["steps"]),
            "ratio_per_run": yw / lw, "ratio_per_simulated_s": (yw / ys) / (lw / ls),
            "ratio_per_step": (yw / int(yade["steps"])) / (lw / int(liggghts["steps"])),
            "liggghts_nice": liggghts.get("nice"), "yade_date": yade.get("date"), "liggghts_date": liggghts.get("date")}


def side_by_side_pairs(study: Study, points) -> list[dict]:
    """side_by_side() for every point whose LIGGGHTS run (matched cohesion, its own lever) ran beside the
    YADE run of one of the study's YADE presets."""
    out = []
    for run in points:
        lig, _ = liggghts_summary(study, run, "matched")
        for preset, _ in yade_presets(study):
            y = run_files.read_summary(os.path.join(str(study.directory), "runs", preset, f"run{run:02d}"))
            pair = side_by_side(y, lig) if y is not None and lig is not None else None
            if pair:
                out.append(pair)
    return out


def build_table(study: Study, points=None) -> pd.DataFrame:
    """One row a point (default: the study's [crosscheck] points): its design values and role, EDEM's angle, each
    YADE preset's and each LIGGGHTS variant's angle, SE, flags and cost."""
    points = rules(study)["points"] if points is None else points
    design = design_from_study(study).set_index("run")
    edem = pd.read_csv(study.table_path()).set_index("run")
    presets = yade_presets(study)
    yade = {p: runs_table.collect(study.directory, p, flow=False).set_index("run") for p, _ in presets
            if (study.directory / "runs" / p).is_dir()}
    rows = []
    for run in points:
        d = design.loc[run]
        coded = {k: float(d[k]) for k in study.factor_keys}
        row = {"run": run, "role": role(coded, study), **{f.name: float(d[f.name]) for f in study.factors},
               "edem": float(edem.loc[run, "phi"]), "edem_flags": "*" if int(edem.loc[run, "inconsistent"]) else ""}
        for p, _ in presets:
            t = yade.get(p)
            r = t.loc[run] if t is not None and run in t.index else None
            ok = r is not None and math.isfinite(float(r["phi"]))
            row[f"{p}"] = float(r["phi"]) if ok else math.nan
            row[f"{p}_se"] = float(r["phi_se"]) if ok else math.nan
            row[f"{p}_flags"] = short_flags(str(r["status"]), str(r["reason"])) if ok else "pending"
            row[f"{p}_com"] = float(r["com_angle"]) if ok else math.nan
        for j, (key, coh, lever, _) in enumerate(LIGGGHTS_CODES):
            s, state = liggghts_summary(study, run, coh, lever)
            if j > 0 and state == "pending":     # the variants are run at one or two points only
                state = ""
            a = (s or {}).get("angle") or {}
            ok = s is not None and a.get("mean_deg") is not None
            row[key] = float(a["mean_deg"]) if ok else math.nan
            row[f"{key}_se"] = float(a["se_deg"]) if ok and a.get("se_deg") is not None else math.nan
            row[f"{key}_flags"] = (short_flags(s["status"], "; ".join(s.get("flags") or [])) if s is not None
                                   else state)
            if s is not None:
                row[f"{key}_com"] = (s.get("com_angle") or {}).get("mean_deg")
                row[f"{key}_com_sd"] = (s.get("com_angle") or {}).get("std_deg")
                row[f"{key}_wall_ratio"] = s.get("wall_rotation_ratio")
                row[f"{key}_cpu_s_per_sim_s"] = s.get("turning_cpu_s_per_simulated_s")
                row[f"{key}_wall_s"] = s.get("wall_time_s")
                row[f"{key}_cpu_s"] = s.get("cpu_time_s")
                row[f"{key}_end_s"] = (s.get("phases") or {}).get("end_s")
                row[f"{key}_date"] = s.get("date")
        rows.append(row)
    return pd.DataFrame(rows)


def _angle_cell(v, se=None, flags="") -> str:
    """'52.10 ± 0.31 (flags)'; the flags alone, or '-', without an angle."""
    if v is None or not math.isfinite(v):
        return flags or "-"
    txt = f"{v:.2f}" + (f" ± {se:.2f}" if se is not None and math.isfinite(se) else "")
    return txt + (f" ({flags})" if flags else "")


def pair_effects(df: pd.DataFrame, low: int, high: int, cols: list[str]) -> dict:
    """Angle at ``high`` minus at ``low`` [deg] for each column, NaN when either is missing."""
    t = df.set_index("run")
    out = {}
    for c in cols:
        if low in t.index and high in t.index:
            out[c] = float(t.loc[high, c]) - float(t.loc[low, c])
        else:
            out[c] = math.nan
    return out


def comparisons(df: pd.DataFrame, ref: str, other: str) -> dict:
    """Mean difference other - ref, RMSE and count over the points where both have an angle."""
    both = df[np.isfinite(df[ref]) & np.isfinite(df[other])]
    d = both[other] - both[ref]
    if d.empty:
        return {"n": 0, "mean": math.nan, "rmse": math.nan, "runs": []}
    return {"n": int(len(d)), "mean": float(d.mean()), "rmse": float(np.sqrt((d ** 2).mean())),
            "runs": [int(r) for r in both["run"]]}


def code_columns(df: pd.DataFrame, study: Study) -> list[tuple[str, str]]:
    cols = [("edem", "EDEM (Table 2)")] + yade_presets(study)
    for j, (key, _, _, lab) in enumerate(LIGGGHTS_CODES):
        if key in df and (j == 0 or np.isfinite(df[key]).any()):
            cols.append((key, lab))
    return cols


def side_by_side_lines(pairs: list[dict]) -> list[str]:
    """The markdown section of side_by_side_pairs() (empty without a pair)."""
    if not pairs:
        return []
    out = ["", "## Cost side by side: a YADE run and the LIGGGHTS point of the same design point at the same time",
           "", "One core each, on this 2-core machine, the LIGGGHTS point inside the YADE run's wall-clock interval "
           "(share covered in the last column); each run ends by its own phase rules, so the whole-run ratio "
           "mixes code speed and run length, the per-simulated-second ratio does not.", "",
           "| point | YADE preset | YADE wall s (simulated s, steps) | LIGGGHTS wall s (simulated s, steps) | "
           "ratio per run | per simulated s | per step | LIGGGHTS nice | covered |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for p in pairs:
        out.append(f"| {p['run']} | {p['yade_preset']} | {p['yade_wall_s']:.0f} ({p['yade_simulated_s']:.2f}, "
                   f"{p['yade_steps']}) | {p['liggghts_wall_s']:.0f} ({p['liggghts_simulated_s']:.2f}, "
                   f"{p['liggghts_steps']}) | {p['ratio_per_run']:.2f} | {p['ratio_per_simulated_s']:.2f} | "
                   f"{p['ratio_per_step']:.2f} | {p['liggghts_nice']} | {100 * p['overlap']:.0f} % |")
    return out


def markdown(df: pd.DataFrame, study: Study) -> str:
    cols = code_columns(df, study)
    design = design_from_study(study).set_index("run")
    pairs = [(pair_label(study, design, p["low"], p["high"]), p) for p in rules(study)["axial_pairs"]]
    head = ("| run | point | G MPa | e | mu_s | mu_r | gamma | " + " | ".join(lab for _, lab in cols) + " |")
    out = ["# Cross-check: the drum in EDEM, YADE and LIGGGHTS at the same design points",
           "",
           "Generated by `python3 -m analysis crosscheck table` (analysis/crosscheck/table.py); see docs/crosscheck.md.",
           "Angles: mean free-surface angle of the measuring phase ± its standard error (deg; EDEM: Table 2's",
           "angle, its +- is not an SE). Flags: `*` EDEM's inconsistent runs; `slip` bed slips on the wall (wall",
           "layer < 0.5 of the drum's rotation), `unsettled`, `unsteady`; `pending` = no finished run yet,",
           "`running` = a LIGGGHTS point under way (its partial state is never read as a result).",
           "", head, "|" + "---|" * (7 + len(cols))]
    for _, r in df.iterrows():
        cells = [str(int(r["run"])), r["role"], f"{r['shear_modulus'] / 1e6:.3g}", f"{r['restitution']:.3g}",
                 f"{r['static_friction']:.3g}", f"{r['rolling_friction']:.3g}", f"{r['interface_energy']:.3g}"]
        for key, _ in cols:
            if key == "edem":
                cells.append(f"{r['edem']:.2f}" + (" *" if r["edem_flags"] else ""))
            else:
                cells.append(_angle_cell(r[key], r.get(f"{key}_se"), r.get(f"{key}_flags", "")))
        out.append("| " + " | ".join(cells) + " |")
    keys = [k for k, _ in cols]
    out += ["", "## Differences", "", "| against EDEM | points | mean (code - EDEM) | RMSE |", "|---|---:|---:|---:|"]
    for key, lab in cols[1:]:
        c = comparisons(df, "edem", key)
        if c["n"]:
            out.append(f"| {lab} | {c['n']} ({', '.join(map(str, c['runs']))}) | {c['mean']:+.2f} | {c['rmse']:.2f} |")
    # the same points for every code: those where the [crosscheck] common YADE presets and LIGGGHTS cdt all have an
    # angle, all of them and those EDEM did not flag (*)
    trio = rules(study)["common"] + ["liggghts_cdt"] if rules(study)["common"] else []
    common = (df[np.all([np.isfinite(df[k]) for k in trio], axis=0)] if trio and all(k in df for k in trio)
              else df.iloc[:0])
    for name, sub in (("all common points", common), ("common points EDEM did not flag", common[common["edem_flags"] == ""])):
        if sub.empty:
            continue
        runs = ", ".join(str(int(r)) for r in sub["run"])
        out += ["", f"RMSE against EDEM on the same {len(sub)} points ({name}: {runs}): " + "; ".join(
            f"{lab} {comparisons(sub, 'edem', key)['rmse']:.2f} (mean {comparisons(sub, 'edem', key)['mean']:+.2f})"
            for key, lab in cols[1:] if key in trio) + " deg"]
    out += ["", "| LIGGGHTS cdt against | points | mean (LIGGGHTS - other) | RMSE |", "|---|---:|---:|---:|"]
    for key, lab in cols:
        if key.startswith("liggghts"):
            continue
        c = comparisons(df, key, "liggghts_cdt")
        if c["n"]:
            out.append(f"| {lab} | {c['n']} ({', '.join(map(str, c['runs']))}) | {c['mean']:+.2f} | {c['rmse']:.2f} |")
    out += ["", "## Effects of the axial pairs (deg, high minus low level)", "",
            "| pair | " + " | ".join(lab for _, lab in cols) + " |", "|---|" + "---:|" * len(cols)]
    t = df.set_index("run")

    def se_of(run, k):
        c = f"{k}_se"
        return float(t.loc[run, c]) if c in t and run in t.index else math.nan

    for name, pair in pairs:
        lo, hi = pair["low"], pair["high"]
        e = pair_effects(df, lo, hi, keys)
        cells = []
        for k in keys:
            se = math.hypot(se_of(lo, k), se_of(hi, k))
            cells.append("-" if not math.isfinite(e[k]) else f"{e[k]:+.2f}" + (f" ± {se:.2f}" if math.isfinite(se) else ""))
        out.append(f"| {name} | " + " | ".join(cells) + " |")
        com = [f"{k}_com" for k in keys if f"{k}_com" in df]
        if pair["com_angle"] and com:
            ec = pair_effects(df, lo, hi, com)
            out.append("| same, COM angle | " + " | ".join(
                "-" if f"{k}_com" not in ec or not math.isfinite(ec[f"{k}_com"]) else f"{ec[f'{k}_com']:+.2f}"
                for k in keys) + " |")
    centres = [r for r in centre_runs(design, study) if r in t.index]
    if len(centres) >= 2:
        cen = {k: float(np.mean([t.loc[r, k] for r in centres])) for k in keys}
        runs = ", ".join(map(str, centres[:-1])) + f" and {centres[-1]}"
        out.append(f"| centre, mean of runs {runs} (angle) | " + " | ".join(
            "-" if not math.isfinite(cen[k]) else f"{cen[k]:.2f}" for k in keys) + " |")
    out += ["", "## LIGGGHTS points: bed and cost (one process each, beside the CCD's YADE jobs; nice 19 unless the side-by-side section below says otherwise)", "",
            "| point | variant | COM angle (sd) | wall layer / drum | simulated s | wall s | CPU s | CPU s per simulated s (turning) | finished |",
            "|---|---|---:|---:|---:|---:|---:|---:|---|"]
    for key, _, _, lab in LIGGGHTS_CODES:
        if f"{key}_wall_s" not in df:
            continue
        for _, r in df[np.isfinite(df[f"{key}_wall_s"].astype(float))].iterrows():
            def n(col: str, fmt: str) -> str:
                v = pd.to_numeric(r[f"{key}_{col}"], errors="coerce")
                return format(float(v), fmt) if pd.notna(v) and math.isfinite(float(v)) else "-"
            angle = pd.to_numeric(r[key], errors="coerce")
            failed = "" if pd.notna(angle) and math.isfinite(float(angle)) else " (failed: no angle)"
            out.append(f"| {int(r['run'])} | {lab} | {n('com', '.2f')} ({n('com_sd', '.2f')}) | "
                       f"{n('wall_ratio', '.2f')} | {n('end_s', '.2f')} | {n('wall_s', '.0f')} | "
                       f"{n('cpu_s', '.0f')} | {n('cpu_s_per_sim_s', '.1f')} | {r[f'{key}_date']}{failed} |")
    out += side_by_side_lines(side_by_side_pairs(study, [int(r) for r in df["run"]]))
    return "\n".join(out) + "\n"


# (colour, marker) of the study's YADE presets, in table order (beyond them: grey crosses)
YADE_STYLES = (("tab:blue", "o"), ("tab:cyan", "v"), ("tab:green", "D"))


def figure(df: pd.DataFrame, study: Study, path: str) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = code_columns(df, study)
    styles = {"edem": ("k", "s"), "liggghts_cdt": ("tab:red", "^"), "liggghts_cdt_cohoff": ("tab:orange", "<"),
              "liggghts_cdt_leveryade": ("tab:purple", ">"),
              **{p: st for (p, _), st in zip(yade_presets(study), YADE_STYLES)}}
    fig, ax = plt.subplots(figsize=(13, 5.2))
    x = np.arange(len(df))
    width = 0.8 / len(cols)
    for j, (key, lab) in enumerate(cols):
        colour, marker = styles.get(key, ("grey", "x"))
        xs = x - 0.4 + (j + 0.5) * width
        v = df[key].to_numpy(dtype=float)
        se = df[f"{key}_se"].to_numpy(dtype=float) if f"{key}_se" in df else np.full(len(df), np.nan)
        flags = df[f"{key}_flags"].astype(str).to_numpy() if f"{key}_flags" in df else np.array([""] * len(df))
        flagged = np.array([bool(f) and f not in ("nan", "") for f in flags])
        ok = np.isfinite(v)
        ax.errorbar(xs[ok], v[ok], yerr=np.nan_to_num(se[ok]), fmt="none", ecolor=colour, capsize=2, lw=1)
        solid = ok & ~flagged
        hollow = ok & flagged
        ax.plot(xs[solid], v[solid], marker, color=colour, ls="none", label=lab)
        ax.plot(xs[hollow], v[hollow], marker, mec=colour, mfc="none", ls="none",
                label=None if solid.any() else lab)
    ax.set_xticks(x)
    ax.set_xticklabels([f"run {int(r)}\nmu_s {s:.2g}\nmu_r {m:.2g}\nG {g / 1e6:.0f} MPa" for r, s, m, g in
                        zip(df["run"], df["static_friction"], df["rolling_friction"], df["shear_modulus"])],
                       fontsize=7)
    ax.set_ylim(0, 70)
    ax.set_ylabel("dynamic angle of repose (deg)")
    ax.set_title(f"Same drum, same points: EDEM, YADE ({len(yade_presets(study))} presets), LIGGGHTS cdt\n"
                 "hollow = flagged (EDEM *, slip, unsettled, unsteady); bars = SE; no marker = not run yet", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    run_files.save_figure(fig, path, 130)
    plt.close(fig)
    return path


def write_table(study: Study, points=None, out_dir: str | None = None) -> dict:
    """crosscheck.{csv,md,png} in ``out_dir`` (default <study>/report/crosscheck) at ``points`` (default
    points_with_results: the study's [crosscheck] points and any other point LIGGGHTS has finished)."""
    out_dir = out_dir or os.path.join(str(study.directory), "report", "crosscheck")
    df = build_table(study, points_with_results(study) if points is None else points)
    text = markdown(df, study)        # a bad [crosscheck] pair is refused here, before any file is written
    os.makedirs(out_dir, exist_ok=True)
    paths = {"csv": os.path.join(out_dir, "crosscheck.csv"), "md": os.path.join(out_dir, "crosscheck.md"),
             "png": os.path.join(out_dir, "crosscheck.png")}
    df.to_csv(paths["csv"], index=False, float_format="%.4f")
    run_files.write_text_atomic(paths["md"], text)
    figure(df, study, paths["png"])
    return paths
