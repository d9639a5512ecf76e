"""Which measurement to make next: for a family of confirmed sets that one measurement cannot tell apart, every
observable at every operating condition whose runs exist, ranked by how clearly it separates the sets.

For each observable (analysis.study.observables) and each condition (the calibration's own runs at its speed, and
the ``[speeds]`` presets' family runs): each set's mean and SE from its replicates (the larger of the spread's SE
and the runs' own SEs where a run gives one), the spread between the sets (max - min of their means), the SE of
that difference and their ratio z, and the cost of measuring it: 0 extra runs for an observable of the runs the
calibration already made, one run a set for another speed (the family's runs there must be made first). Ranked by
z, highest first; the best next measurement is the cheapest one a lab can make that tells every set from every other
(the closest two sets' means at least PAIR_Z SEs apart; else the highest z). Computed from runs already made; nothing runs here.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from analysis.results.evaluations import evaluation_of_folder
from analysis.results.speeds import family_sets, run_name, set_number, speed_of
from analysis.study.definition import Study
from analysis.study.observables import OBSERVABLES

PAIR_Z = 2.0         # every two sets' means at least this many SEs apart: the measurement tells each from each
LAB = {"dynamic_angle_deg": True, "com_angle_deg": True, "flowing_layer_depth_dp": True,
       "flowing_layer_depth_m": False, "surface_velocity_m_s": True, "wall_rotation_ratio": False}
# flowing_layer_depth_m repeats the depth in other units; the wall layer's rotation is the regime check, which a
# lab sees (the bed turns) but rarely measures as a number


def repo_root(study: Study) -> Path:
    """The repository holding the study (run folders in calibration records are relative to it)."""
    p = study.directory.resolve()
    for q in [p, *p.parents]:
        if (q / ".git").exists():
            return q
    return p.parent.parent


def set_values(folders: list[Path], study: Study, name: str) -> list[tuple[float, float]]:
    """(value, the run's own SE or NaN) of observable ``name`` in each finished run of one set at one condition."""
    out = []
    for f in folders:
        e = evaluation_of_folder(study, f, joint=True)
        if e is not None and e.ok:
            v, s = e.value(name)
            if math.isfinite(v):
                out.append((v, s))
    return out


def set_stats(per_set: list[list[tuple[float, float]]]) -> list[dict]:
    """Each set's n, mean and SE at one condition. The fill-to-fill sd is pooled over the sets' replicates (a
    set of two runs alone says little of its own spread); a set's SE is the larger of pooled sd / sqrt(n) and its
    runs' own SEs combined, where they give one. SE NaN when no set has two runs."""
    dev, dof = 0.0, 0
    for vals in per_set:
        if len(vals) > 1:
            y = np.array([v for v, _ in vals])
            dev += float(((y - y.mean()) ** 2).sum())
            dof += len(vals) - 1
    pooled = math.sqrt(dev / dof) if dof else math.nan
    out = []
    for vals in per_set:
        n = len(vals)
        if not n:
            out.append({"n": 0, "mean": math.nan, "se": math.nan})
            continue
        own = np.array([s for _, s in vals])
        se_runs = float(math.sqrt(float((own ** 2).sum())) / n) if np.all(np.isfinite(own)) else math.nan
        se = max((v for v in (pooled / math.sqrt(n), se_runs) if math.isfinite(v)), default=math.nan)
        out.append({"n": n, "mean": float(np.mean([v for v, _ in vals])), "se": se, "pooled_sd": pooled,
                    "pooled_dof": dof})
    return out


def spread_of(points: list[dict], numbers: list[int]) -> dict | None:
    """max - min of the sets' means, the SE of that difference and z; None unless every set has a mean and SE."""
    if not points or any(not (p["n"] and math.isfinite(p["se"])) for p in points):
        return None
    hi = max(range(len(points)), key=lambda i: points[i]["mean"])
    lo = min(range(len(points)), key=lambda i: points[i]["mean"])
    d = points[hi]["mean"] - points[lo]["mean"]
    se = math.hypot(points[hi]["se"], points[lo]["se"])
    order = sorted(range(len(points)), key=lambda i: points[i]["mean"])
    pair_z = [(points[j]["mean"] - points[i]["mean"]) / math.hypot(points[i]["se"], points[j]["se"])
              for i, j in zip(order, order[1:])]
    return {"spread": d, "se": se, "z": d / se if se > 0 else math.inf, "high_set": numbers[hi],
            "low_set": numbers[lo], "closest_pair_z": min(pair_z) if pair_z else math.inf}


def conditions(study: Study, sets: list[dict], numbers: list[int], base: str) -> list[dict]:
    """The operating conditions with runs of the family: the calibration's own (its confirmed sets' folders) and
    each [speeds] preset's family runs."""
    root = repo_root(study)
    out = [{"preset": base, "rpm": speed_of(study, base) if base in study.presets else float(study.drum["speed_rpm"]),
            "extra_runs": 0, "folders": [[root / r for r in s.get("runs", [])] for s in sets]}]
    sec = study.speeds or {}
    for preset in sec.get("presets", []):
        d = study.directory / "runs" / preset
        out.append({"preset": preset, "rpm": speed_of(study, preset), "extra_runs": len(sets),
                    "folders": [[d / run_name(k, r) for r in range(1, int(sec.get("replicates", 1)) + 1)]
                                for k in numbers]})
    return out


def rank(study: Study, base: str | None = None) -> dict:
    """The ranked list (see the module doc) for the confirmed family of ``base``'s calibration (default: the
    [speeds] base)."""
    base = base or (study.speeds or {}).get("base")
    sets = family_sets(study)
    numbers = [set_number(s, k) for k, s in enumerate(sets, start=1)]
    entries = []
    for cond in conditions(study, sets, numbers, base):
        for name, obs in OBSERVABLES.items():
            points = set_stats([set_values(fs, study, name) for fs in cond["folders"]])
            sp = spread_of(points, numbers)
            entries.append({"observable": name, "unit": obs.unit, "preset": cond["preset"], "rpm": cond["rpm"],
                            "extra_runs": cond["extra_runs"], "lab": LAB.get(name, True),
                            "sets": [{"set": k, **p} for k, p in zip(numbers, points)],
                            **({"spread": sp} if sp else {"spread": None})})
    measured_at_base = ("dynamic_angle_deg", base)
    ranked = sorted((e for e in entries if e["spread"] is not None and (e["observable"], e["preset"]) !=
                     measured_at_base), key=lambda e: (-e["spread"]["z"], e["extra_runs"]))
    lab = [e for e in ranked if e["lab"]]
    decisive = [e for e in lab if e["spread"]["closest_pair_z"] >= PAIR_Z]
    best = min(decisive, key=lambda e: (e["extra_runs"], -e["spread"]["z"])) if decisive else (lab[0] if lab else None)
    return {"base": base, "n_sets": len(sets),
            "sets": [{"set": k, "params": s["params"]} for k, s in zip(numbers, sets)],
            "calibrated_on": {"observable": "dynamic_angle_deg", "preset": base},
            "ranked": [{k: v for k, v in e.items()} for e in ranked],
            "unranked": [{"observable": e["observable"], "preset": e["preset"]} for e in entries
                         if e["spread"] is None],
            "best": None if best is None else {"observable": best["observable"], "preset": best["preset"],
                                               "rpm": best["rpm"], "extra_runs": best["extra_runs"],
                                               **best["spread"]}}
