"""The loop's screen: candidate model variants (presets) measured at a few decisive design runs
against the baseline preset, before any full design is spent on them. No YADE import.

Residual = YADE phi - EDEM phi of the same design run (Table 2), as in analysis.results.residual_loop. A
candidate's change at a point is its angle minus the baseline's at the same run (same seed), with the SE of
the two runs' means combined. What the screen cannot measure it does not guess: the change at a turning bed it
did not simulate is taken as the candidate's level (its mean change at its points where the bed turns in both
variants: a bed the candidate moves across the slip boundary changes by far more than the turning beds the level
stands for, and is reported on its own, not averaged in); at a slipping bed it did not simulate, no change. From
that, two RMSEs against EDEM the full design would give are predicted: on the runs consistent in EDEM and the
model (the loop's metric), and on all runs (the one that sees a slipping bed's miss); their SEs come from
redrawing every measured change within its SE. Beside them, the regime agreement the full design would give:
how many runs' slip flags agree with the paper's * runs, with the candidate's own flag where it ran and the
baseline's elsewhere. The angle of a bed made to turn where the paper's slips is not evidence for the model, so
a candidate that loses more regime agreement than the study allows is not recommended unless the study says why.
A study may also name factorial contrasts of EDEM's table (mean angle of some runs minus that of others, e.g. the
restitution's effect at high friction) that a candidate earns a full design by reproducing: EDEM's sign and at least
a given share of its size, measured on the candidate's own runs.
"""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.results.residual_loop import regime_agreement, regime_of, residual_frame

DRAWS = 2000          # redraws of the measured angles for the SEs of the RMSE and its prediction
SEED = 20261218


@dataclass(frozen=True)
class Candidate:
    """A preset screened at ``points`` (design run ids)."""
    preset: str
    points: tuple[int, ...]


@dataclass(frozen=True)
class Contrast:
    """EDEM's effect ``name``: the mean angle of the ``plus`` runs minus that of the ``minus`` runs; a candidate
    reproduces it with EDEM's sign and at least ``min_fraction`` of its size."""
    name: str
    plus: tuple[int, ...]
    minus: tuple[int, ...]
    min_fraction: float = 0.5

    @property
    def weights(self) -> dict[int, float]:
        w = {r: 1.0 / len(self.plus) for r in self.plus}
        w.update({r: -1.0 / len(self.minus) for r in self.minus})
        return w


def contrast_of(rows: pd.DataFrame, column: str, se_column: str | None, c: Contrast) -> tuple[float, float]:
    """``c`` of one column of the residual frame (indexed by run): its value and SE (the runs independent; nan
    without an SE column)."""
    w = c.weights
    value = float(sum(k * rows.at[r, column] for r, k in w.items()))
    se = math.sqrt(sum((k * rows.at[r, se_column]) ** 2 for r, k in w.items())) if se_column else math.nan
    return value, se


def measure_contrasts(df: pd.DataFrame, baseline: str, contrasts: Sequence[Contrast],
                      cand: Candidate | None = None) -> list[dict]:
    """Each contrast for EDEM, the baseline and (``cand``) the candidate, from the candidate's own points only: a
    contrast with a run it did not screen is not measured (``missing``). ``reproduced``: EDEM's sign and at
    least ``min_fraction`` of its size."""
    rows = df.set_index("run")
    out = []
    for c in contrasts:
        runs = list(c.weights)
        edem, _ = contrast_of(rows, "edem_phi", None, c)
        row = {"name": c.name, "plus": list(c.plus), "minus": list(c.minus), "min_fraction": c.min_fraction,
               "edem": edem}
        have_base = all(r in rows.index and math.isfinite(rows.at[r, f"phi_{baseline}"]) for r in runs)
        row["baseline"], row["baseline_se"] = (contrast_of(rows, f"phi_{baseline}", f"se_{baseline}", c)
                                               if have_base else (math.nan, math.nan))
        if cand is not None:
            p = cand.preset
            missing = [r for r in runs if r not in cand.points or r not in rows.index
                       or not math.isfinite(rows.at[r, f"phi_{p}"])]
            row["missing"] = missing
            row["value"], row["se"] = ((math.nan, math.nan) if missing
                                       else contrast_of(rows, f"phi_{p}", f"se_{p}", c))
            row["reproduced"] = bool(not missing and edem != 0.0 and math.copysign(1.0, row["value"])
                                     == math.copysign(1.0, edem) and abs(row["value"]) >= c.min_fraction * abs(edem))
        out.append(row)
    return out


def parse_candidate(spec: str, auto_points: Sequence[int]) -> Candidate:
    """``NAME`` (the screen's points) or ``NAME@R1,R2,...`` (its own points, e.g. a costly candidate's)."""
    name, _, runs = spec.partition("@")
    name = name.strip()
    if not name:
        raise InputError(f"--candidate {spec!r}: give a preset name, optionally @runs (e.g. paper_eq7_jkr@16,12,27)")
    if not runs:
        return Candidate(name, tuple(auto_points))
    try:
        pts = tuple(int(r) for r in runs.split(","))
    except ValueError:
        raise InputError(f"--candidate {spec!r}: runs after @ must be integers separated by commas") from None
    if len(set(pts)) != len(pts):
        raise InputError(f"--candidate {spec!r}: a run is given twice")
    return Candidate(name, pts)


def _consistent(df: pd.DataFrame, preset: str) -> pd.Series:
    return (df["edem_inconsistent"] == 0) & (df[f"inconsistent_{preset}"] == 0)


def select_points(df: pd.DataFrame, baseline: str, keys: Sequence[str], rules: dict,
                  removed: Sequence[int] = ()) -> list[dict]:
    """The decisive runs from the baseline's residual, each with why: its ``worst`` largest |residual| among
    the runs consistent in both codes, both axial ends of ``pair_factor``, the first centre point, and its
    ``slipping`` flagged runs with the largest |residual| (not the paper's ``removed`` runs). In that order,
    without repeats."""
    res = f"res_{baseline}"
    have = df[np.isfinite(df[res])]
    out: list[dict] = []

    def add(run: int, why: str) -> None:
        if all(p["run"] != run for p in out):
            out.append({"run": int(run), "why": why})

    cons = have[_consistent(have, baseline)]
    for r in cons.reindex(cons[res].abs().sort_values(ascending=False, kind="stable").index)["run"][:rules["worst"]]:
        add(r, f"largest miss of {baseline}")
    f = rules.get("pair_factor")
    if f:
        others = [k for k in keys if k != f]
        axial = have[(have[others] == 0).all(axis=1) & (have[f] != 0)].sort_values(f)
        if len(axial) >= 2:
            add(axial["run"].iloc[0], f"{f} low end")
            add(axial["run"].iloc[-1], f"{f} high end")
    if rules.get("centre", True):
        centre = have[(have[list(keys)] == 0).all(axis=1)]
        if len(centre):
            add(int(centre["run"].min()), "centre point")
    flagged = have[(have[f"inconsistent_{baseline}"] == 1) & ~have["run"].isin(list(removed))]
    for r in flagged.reindex(flagged[res].abs().sort_values(ascending=False, kind="stable").index)["run"][
            :rules["slipping"]]:
        add(r, f"bed {baseline} flags (slips)")
    return out


def _rmse(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2))) if len(x) else math.nan


def measure_candidate(df: pd.DataFrame, baseline: str, cand: Candidate, cost: dict[int, float],
                      base_cost: dict[int, float], rng: np.random.Generator, removed: Sequence[int] = (),
                      contrasts: Sequence[Contrast] = ()) -> dict:
    """One candidate's row of the screen: per point (angles, residuals, change +- SE, flags), its level, the
    RMSE against EDEM at its consistent points before/after, the consistent-run and all-run RMSEs the full
    design is predicted to give (predict_rmse; ``removed``: the paper's removed runs), the study's ``contrasts``
    on its points (measure_contrasts), and its cost [core-h]. ``pending``: the points it has no finished run at
    yet."""
    p, b = cand.preset, baseline
    rows = df.set_index("run")
    pending = [r for r in cand.points if r not in rows.index or not math.isfinite(rows.at[r, f"phi_{p}"])]
    missing_base = [r for r in cand.points if r not in rows.index or not math.isfinite(rows.at[r, f"phi_{b}"])]
    if missing_base:
        raise InputError(f"baseline '{b}' has no finished run {missing_base[0]}: run it first "
                         f"(make ccd PRESET={b} RUNS={','.join(map(str, missing_base))})")
    out = {"preset": p, "points": list(cand.points), "pending": pending}
    if pending:
        return out
    pts = []
    for r in cand.points:
        x = rows.loc[r]
        se = math.hypot(x[f"se_{p}"], x[f"se_{b}"])
        pts.append({"run": int(r), "edem_deg": float(x["edem_phi"]), "baseline_deg": float(x[f"phi_{b}"]),
                    "candidate_deg": float(x[f"phi_{p}"]), "residual_before": float(x[f"res_{b}"]),
                    "residual_after": float(x[f"res_{p}"]), "change": float(x[f"phi_{p}"] - x[f"phi_{b}"]),
                    "change_se": se, "flag_before": bool(x[f"inconsistent_{b}"] == 1),
                    "flag_after": bool(x[f"inconsistent_{p}"] == 1), "edem_flag": bool(x["edem_inconsistent"] == 1),
                    "cost_core_h": cost.get(int(r), math.nan)})
    ch = np.array([q["change"] for q in pts])
    ch_se = np.array([q["change_se"] for q in pts])
    out["per_point"] = pts
    lv = _level_points(pts)
    out["level"] = {"mean": float(ch[lv].mean()), "se": float(np.sqrt(np.sum(ch_se[lv] ** 2)) / len(lv)),
                    "runs": [pts[i]["run"] for i in lv]}
    out["regime_changes"] = [q["run"] for q in pts if q["flag_before"] != q["flag_after"]]
    # at the points consistent in EDEM and in both variants: RMSE before/after, redrawn within the runs' SEs
    ok = [i for i, q in enumerate(pts) if not (q["flag_before"] or q["flag_after"] or q["edem_flag"])]
    before = np.array([pts[i]["residual_before"] for i in ok])
    after = np.array([pts[i]["residual_after"] for i in ok])
    se_b = np.array([rows.at[pts[i]["run"], f"se_{b}"] for i in ok])
    se_a = np.array([rows.at[pts[i]["run"], f"se_{p}"] for i in ok])
    draws_b = before + rng.standard_normal((DRAWS, len(ok))) * se_b
    draws_a = after + rng.standard_normal((DRAWS, len(ok))) * se_a
    d_rmse = np.sqrt(np.mean(draws_a ** 2, axis=1)) - np.sqrt(np.mean(draws_b ** 2, axis=1)) if ok else np.array([])
    out["points_rmse"] = {"runs": [pts[i]["run"] for i in ok], "before": _rmse(before), "after": _rmse(after),
                          "change": _rmse(after) - _rmse(before) if ok else math.nan,
                          "change_se": float(d_rmse.std(ddof=1)) if len(ok) else math.nan}
    out["predicted"], out["predicted_all"] = predict_rmse(df, b, pts, lv, rng, removed)
    out["regime"] = predict_regime(df, b, pts)
    out["contrasts"] = measure_contrasts(df, b, contrasts, cand)
    out["cost_core_h"] = float(np.nansum([q["cost_core_h"] for q in pts]))
    base = float(np.nansum([base_cost.get(q["run"], math.nan) for q in pts]))
    out["cost_over_baseline"] = out["cost_core_h"] / base if base > 0 else math.nan
    return out


def _level_points(pts: list[dict]) -> list[int]:
    """Indices of the points that set a candidate's level: those whose bed turns (no YADE flag) in both variants;
    all of them when there is none."""
    same = [i for i, q in enumerate(pts) if not (q["flag_before"] or q["flag_after"])]
    return same or list(range(len(pts)))


def _predict(runs: np.ndarray, res: np.ndarray, base_slips: np.ndarray, pts: list[dict], lv: list[int],
             draws: np.ndarray, res_now: np.ndarray | None = None) -> dict:
    """RMSE of ``res`` (the baseline's residual at ``runs``) and what it would be with the candidate: the measured
    change where it ran, its level (the mean change at the points ``lv``) at a turning bed it did not run, and no
    change claimed at a slipping bed it did not run (a bed may cross the slip boundary: only a run says how far).
    ``draws`` (draws, points): the measured changes redrawn within their SEs, for the SE of the prediction.
    ``res_now``: the residual the RMSE now is of, when its set of runs is not ``runs`` (default ``res``)."""
    ch = np.array([q["change"] for q in pts])
    where = {q["run"]: k for k, q in enumerate(pts)}
    level, level_d = ch[lv].mean(), draws[:, lv].mean(axis=1)
    shift = np.zeros(len(runs))
    shift_d = np.zeros((draws.shape[0], len(runs)))
    for j, r in enumerate(runs):
        if int(r) in where:
            shift[j], shift_d[:, j] = ch[where[int(r)]], draws[:, where[int(r)]]
        elif not base_slips[j]:
            shift[j], shift_d[:, j] = level, level_d
    pred = np.sqrt(np.mean((res + shift_d) ** 2, axis=1)) if len(runs) else np.array([math.nan, math.nan])
    now, value = _rmse(res if res_now is None else res_now), _rmse(res + shift)
    return {"runs": [int(r) for r in runs], "rmse_now": now, "rmse": value, "rmse_se": float(pred.std(ddof=1)),
            "gain": now - value, "measured_runs": sorted(int(r) for r in runs if int(r) in where),
            "unmeasured_slipping": sorted(int(r) for j, r in enumerate(runs) if base_slips[j] and int(r) not in where)}


def _rng(preset: str) -> np.random.Generator:
    """The redraws of one candidate: seeded by its name, so its SEs do not move when another candidate joins the
    page or the order changes."""
    return np.random.default_rng([SEED, zlib.crc32(preset.encode())])


def predict_rmse(df: pd.DataFrame, baseline: str, pts: list[dict], lv: list[int], rng: np.random.Generator,
                 removed: Sequence[int] = ()) -> tuple[dict, dict]:
    """The two RMSEs against EDEM that the full design is predicted to give with the candidate (see _predict).

    ``consistent``: on the runs consistent in EDEM and in the model. Now = the baseline's own set; with the
    candidate, a run it measured counts by its own flag (a bed it makes turn joins, one it makes slip leaves:
    listed as ``joined`` / ``left``), an unmeasured run by the baseline's.
    ``all``: on every design run with an EDEM angle except the paper's ``removed`` ones, flags ignored: the
    metric that counts a slipping bed's miss, which the consistent-run RMSE cannot see.
    Both from the same redraws of the measured changes."""
    d = df[np.isfinite(df[f"res_{baseline}"]) & np.isfinite(df["edem_phi"])]
    runs = d["run"].to_numpy(int)
    res = d[f"res_{baseline}"].to_numpy(float)
    slips = (d[f"inconsistent_{baseline}"] == 1).to_numpy()
    edem_ok = (d["edem_inconsistent"] == 0).to_numpy()
    ch_se = np.array([q["change_se"] for q in pts])
    draws = np.array([q["change"] for q in pts]) + rng.standard_normal((DRAWS, len(pts))) * ch_se
    after = {q["run"]: q["flag_after"] for q in pts}
    in_now = edem_ok & ~slips
    in_after = edem_ok & np.array([not after[int(r)] if int(r) in after else not s for r, s in zip(runs, slips)])
    cons = _predict(runs[in_after], res[in_after], slips[in_after], pts, lv, draws, res_now=res[in_now])
    cons["joined"] = [int(r) for r in runs[in_after & ~in_now]]
    cons["left"] = [int(r) for r in runs[in_now & ~in_after]]
    keep = ~np.isin(runs, list(removed))
    return cons, _predict(runs[keep], res[keep], slips[keep], pts, lv, draws)


def predict_regime(df: pd.DataFrame, baseline: str, pts: list[dict]) -> dict:
    """The regime agreement with the paper's * runs that the full design is predicted to give with the candidate
    (its own flag at the runs it measured, the baseline's elsewhere: a run it did not measure is not claimed to
    change regime), on every run the baseline finished; the baseline's own, the runs lost (the baseline agreed,
    the candidate does not) and gained, and ``loss`` = baseline's agreement - the candidate's."""
    base = regime_of(df, baseline)
    d = df[np.isfinite(df[f"inconsistent_{baseline}"])]
    measured = {q["run"]: q["flag_after"] for q in pts}
    flags = [measured.get(int(r), bool(f == 1)) for r, f in zip(d["run"], d[f"inconsistent_{baseline}"])]
    pred = regime_agreement(d["run"], d["edem_inconsistent"] == 1, flags)
    agreed = lambda t: set(t["slip_both"] + t["turn_both"])        # noqa: E731
    return {"baseline": base, "predicted": pred, "loss": base["agree"] - pred["agree"],
            "lost": sorted(agreed(base) - agreed(pred)), "gained": sorted(agreed(pred) - agreed(base))}


def run_costs(study_dir: str | Path, preset: str) -> dict[int, float]:
    """Core-hours of each finished design run of ``preset`` (wall time x threads, from its summary)."""
    from analysis.results import runs_table
    r = runs_table.collect(study_dir, preset, flow=False)
    ok = np.isfinite(r["wall_time_s"])
    return {int(run): float(w * (t if math.isfinite(t) else 1.0)) / 3600.0
            for run, w, t in zip(r.loc[ok, "run"], r.loc[ok, "wall_time_s"], r.loc[ok, "threads"])}


def screen(study_dir: str | Path, baseline: str, candidates: Sequence[Candidate], min_gain_deg: float,
           points_why: Sequence[dict] = (), removed: Sequence[int] = (), max_regime_loss: int = 1,
           regime_reasons: dict[str, str] | None = None, contrasts: Sequence[Contrast] = ()) -> dict:
    """The screen's record: every candidate measured (or pending), ranked by the predicted consistent-run
    RMSE (lowest first, ties by name), and the recommendation: a full design for a candidate only if it is
    predicted to take at least ``min_gain_deg`` off the consistent-run RMSE or off the all-run RMSE (the
    second counts the slipping beds, the first cannot), or that reproduces one of the ``contrasts`` (EDEM's
    sign and at least its min_fraction of the size, on the candidate's runs), and to lose at most
    ``max_regime_loss`` runs of regime
    agreement with the paper's * runs, or the study gives in ``regime_reasons`` why it should run anyway (the
    reason is carried to the page); of several, the one with the larger gain. A candidate whose gain qualifies
    but whose regime does not is listed in ``held_back``."""
    if not candidates:
        raise InputError("screen: no candidate preset given")
    names = [c.preset for c in candidates]
    if baseline in names:
        raise InputError(f"screen: the baseline '{baseline}' cannot also be a candidate")
    if len(set(names)) != len(names):
        raise InputError("screen: a candidate is given twice")
    df = residual_frame(study_dir, [baseline, *names], flow=False)
    base_cost = run_costs(study_dir, baseline)
    rows = [measure_candidate(df, baseline, c, run_costs(study_dir, c.preset), base_cost, _rng(c.preset), removed,
                              contrasts) for c in candidates]
    ranked = sorted((r for r in rows if not r["pending"]), key=lambda r: (round(r["predicted"]["rmse"], 9), r["preset"]))
    reasons = dict(regime_reasons or {})
    rec = None
    if ranked:
        def gains(r: dict) -> tuple[float, float]:
            return r["predicted"]["gain"], r["predicted_all"]["gain"]

        def regime_ok(r: dict) -> bool:
            return r["regime"]["loss"] <= max_regime_loss or r["preset"] in reasons
        def reproduces(r: dict) -> list[str]:
            return [k["name"] for k in r["contrasts"] if k["reproduced"]]
        gaining = [r for r in ranked if max(gains(r)) >= min_gain_deg or reproduces(r)]
        qualify = [r for r in gaining if regime_ok(r)]
        best = max(qualify, key=lambda r: max(gains(r))) if qualify else ranked[0]
        g, g_all = gains(best)
        rg = best["regime"]
        on = ("consistent" if g >= min_gain_deg else "all" if g_all >= min_gain_deg
              else "contrast" if reproduces(best) else None)
        rec = {"preset": best["preset"], "gain_deg": g, "gain_all_deg": g_all, "min_gain_deg": min_gain_deg,
               "full_design": bool(on is not None and regime_ok(best)), "on": on,
               "reproduced": reproduces(best), "contrasts_checked": len(contrasts),
               "max_regime_loss": int(max_regime_loss), "regime_baseline": rg["baseline"]["agree"],
               "regime_predicted": rg["predicted"]["agree"], "regime_of": rg["predicted"]["of"],
               "regime_loss": rg["loss"],
               "regime_reason": reasons.get(best["preset"]) if rg["loss"] > max_regime_loss else None,
               "held_back": [{"preset": r["preset"], "gain_deg": gains(r)[0], "gain_all_deg": gains(r)[1],
                              "regime_baseline": r["regime"]["baseline"]["agree"],
                              "regime_predicted": r["regime"]["predicted"]["agree"],
                              "regime_of": r["regime"]["predicted"]["of"], "lost": r["regime"]["lost"]}
                             for r in gaining if not regime_ok(r)]}
    return {"baseline": baseline, "points": list(points_why), "candidates": rows,
            "contrasts": measure_contrasts(df, baseline, contrasts),
            "ranking": [r["preset"] for r in ranked], "pending": [r["preset"] for r in rows if r["pending"]],
            "recommendation": rec}
