"""The calibration's confirmed family at other drum speeds (``make speeds``): which speed tells
the sets apart.

The sets of ``report/<base>/calibration.json`` all give the experiment's angle at the base preset's speed; the
angle cannot tell them apart there. Each is run again at each ``[speeds] presets`` preset (which differs from the
base in ``speed_rpm`` only) as ``runs/<preset>/familyKK`` (replicate r: ``familyKKrRR``), run id
960 + 10 j + k (+ 1000 (r - 1)) for the j-th preset (0-based): each run its own seed and fill. K is the set's
calibration slot (set_number), not its place in the list: the list grows while the calibration goes on (slot 2
may be confirmed before slot 1), and a run made for one set must never be read as another's; a finished run
whose parameters are not its set's is one line (check_params). At each speed the record gives each
set's mean and SE (analysis.stats.sequential.point_stats: the larger of the replicates' spread and the runs' own
SEs), and the spread between the sets, max - min of their means, with the SE of that difference (and their
ratio z); the speed with the largest spread is the measurement that would tell the sets apart best.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from analysis.errors import InputError
from analysis.results.evaluations import evaluation_of_folder
from analysis.stats.sequential import point_stats
from analysis.study import run_files
from analysis.study.definition import Study
from analysis.study.presets import preset_keys

PREFIX = "family"
RUN_BASE = 960
REPLICATE_RUN_STEP = 1000


def run_name(k: int, r: int = 1) -> str:
    """Folder of replicate ``r`` (1-based) of set ``k``: family01, family01r02, ..."""
    return f"{PREFIX}{k:02d}" if r == 1 else f"{PREFIX}{k:02d}r{r:02d}"


def run_id(k: int, r: int = 1, j: int = 0) -> int:
    """Run id (hence seed) of replicate ``r`` of set ``k`` at the ``j``-th [speeds] preset (0-based; at most 3
    presets of at most 9 sets, so 961-999 and no other campaign's ids)."""
    return RUN_BASE + 10 * j + k + REPLICATE_RUN_STEP * (r - 1)


def set_number(s: dict, k: int) -> int:
    """A confirmed set's number: its calibration slot (stable while more sets are confirmed), else its place k."""
    slot = s.get("slot")
    return int(slot) if isinstance(slot, int) and 1 <= slot <= 9 else k


def check_params(folder: Path, params: dict) -> None:
    """InputError when the finished run in ``folder`` was made for other parameters than ``params``."""
    summary = run_files.read_summary(str(folder))
    made = (summary or {}).get("params") or {}
    for name, want in params.items():
        got = made.get(name)
        if isinstance(got, (int, float)) and not math.isclose(got, float(want), rel_tol=1e-6, abs_tol=1e-12):
            raise InputError(f"{folder}: made for {name} {got:.6g}, not its set's {float(want):.6g} "
                             "(a set's runs are named by its calibration slot); move the folder away and rerun")


def speeds_section(study: Study) -> dict:
    """The study's [speeds] table (base preset, presets at other speeds, replicates); one line when it is missing."""
    if not study.speeds:
        raise InputError(f"{study.path}: no [speeds] section (base preset and the presets at other speeds)")
    return study.speeds


def speed_of(study: Study, preset: str) -> float:
    """The drum speed [rpm] a preset runs at (its speed_rpm, its like chain's, else the study's [drum] speed_rpm)."""
    return float(preset_keys(study.presets, preset, study.path).get("speed_rpm", study.drum["speed_rpm"]))


def family_sets(study: Study) -> list[dict]:
    """The confirmed sets of the base preset's calibration (report/<base>/calibration.json): slot, params, mean,
    SE, wall ratio. InputError when the calibration has confirmed none yet."""
    base = speeds_section(study)["base"]
    path = study.directory / "report" / base / "calibration.json"
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: no calibration of preset {base!r} yet (make calibrate PRESET={base})") from None
    except (ValueError, UnicodeDecodeError):
        raise InputError(f"{path}: not a calibration record (not JSON)") from None
    sets = rec.get("confirmed") or []
    if not sets:
        raise InputError(f"{path}: the calibration of preset {base!r} has confirmed no set yet "
                         f"(stopped: {rec.get('stopped', '?')}); make calibrate PRESET={base} goes on")
    return sets


def _point(study: Study, folders: list[Path], params: dict) -> dict:
    """A set's replicates at one speed: runs done / failed / pending, mean, SE, min wall ratio, flags."""
    for f in folders:
        check_params(f, params)
    evals = [e for e in (evaluation_of_folder(study, f) for f in folders) if e is not None]
    ps = point_stats(evals) if evals else None
    rec = {"runs": [f.name for f in folders], "n_done": sum(e.ok for e in evals),
           "n_failed": sum(not e.ok for e in evals), "n_pending": len(folders) - len(evals)}
    if ps is not None and ps.n:
        rec.update(mean_deg=ps.mean, se_deg=ps.se, wall_min=ps.wall_min,
                   flags=sorted({f for e in evals for f in e.flags}))
    return rec


def _spread(points: list[dict], numbers: list[int]) -> dict | None:
    """max - min of the sets' means at one speed and the SE of that difference; None until every set has a mean."""
    if not points or any("mean_deg" not in p for p in points):
        return None
    hi = max(range(len(points)), key=lambda i: points[i]["mean_deg"])
    lo = min(range(len(points)), key=lambda i: points[i]["mean_deg"])
    d = points[hi]["mean_deg"] - points[lo]["mean_deg"]
    se = math.hypot(points[hi]["se_deg"], points[lo]["se_deg"])
    return {"spread_deg": d, "se_deg": se, "z": d / se if se > 0 else math.inf, "high_set": numbers[hi],
            "low_set": numbers[lo]}


def speeds_record(study: Study) -> dict:
    """The family at every speed: the base (from the calibration) and each [speeds] preset (from its runs)."""
    sec = speeds_section(study)
    sets = family_sets(study)
    numbers = [set_number(s, k) for k, s in enumerate(sets, start=1)]
    base_rpm = speed_of(study, sec["base"])
    by_speed = [{"preset": sec["base"], "rpm": base_rpm, "source": "calibration",
                 "points": [{"runs": [Path(r).name for r in s.get("runs", [])], "n_done": int(s.get("calls", 0)),
                             "n_failed": 0, "n_pending": 0, "mean_deg": s["mean_deg"], "se_deg": s["se_deg"],
                             "wall_min": s["wall_ratio"], "flags": []} for s in sets]}]
    for preset in sec["presets"]:
        runs_dir = study.directory / "runs" / preset
        by_speed.append({"preset": preset, "rpm": speed_of(study, preset), "source": "runs",
                         "points": [_point(study, [runs_dir / run_name(k, r) for r in range(1, sec["replicates"] + 1)],
                                           s["params"]) for k, s in zip(numbers, sets)]})
    by_speed.sort(key=lambda s: s["rpm"])
    for s in by_speed:
        s["spread"] = _spread(s["points"], numbers)
    measured = [s for s in by_speed if s["source"] == "runs" and s["spread"] is not None]
    best = max(measured, key=lambda s: s["spread"]["spread_deg"], default=None)
    n_runs = len(sets) * len(sec["presets"]) * sec["replicates"]
    done = sum(p["n_done"] + p["n_failed"] for s in by_speed if s["source"] == "runs" for p in s["points"])
    return {"base": sec["base"], "target_deg": float(study.experiment["dynamic_angle_deg"]),
            "sets": [{"set": k, "slot": s.get("slot"), "params": s["params"]} for k, s in zip(numbers, sets)],
            "by_speed": by_speed, "runs_planned": n_runs, "runs_ended": done,
            "most_telling": None if best is None else {"preset": best["preset"], "rpm": best["rpm"], **best["spread"]}}
