"""``make calibrate`` / ``python3 -m analysis calibrate --oracle``: the sequential, regime-aware calibration
(analysis.stats.sequential.Calibrator) fed by YADE through the one launcher, or by an analytic oracle.

- **Oracle mode** (``calibrate_with_oracle``): the oracle is ``f(params, seed) -> {"angle_deg", "se_deg",
  "wall_ratio", "flags"}`` with the study's factor names in physical units; the loop first evaluates the study's own
  design through it (counted as calls), then goes on sequentially; ``DIR/calibration.json`` holds the result.
- **YADE mode** (``calibrate_preset``): every finished run of the preset (its CCD, confirmations, transfers and
  earlier calibration runs) is the initial data; each proposal runs as ``runs/<preset>/calibNN`` (run id 700 + NN,
  so its own seed and fill) through analysis.runs.batch_runner (the preset's lock, signals, progress), measuring
  the study's ``[calibration] measure_time``. The ledger ``runs/<preset>/calibrate.json`` is written before a
  round's runs start and after they end, so an interrupted calibration resumes its round (the runs from their
  checkpoints) and never proposes twice. ``report/<preset>/calibration.json`` lists the confirmed sets with their
  run folders.
"""
from __future__ import annotations

import importlib
import json
import math
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable


import numpy as np

from analysis.errors import InputError, require_counts
from analysis.paths import LAUNCHER
from analysis.runs.request import build_request, start_campaign
from analysis.results.next_measurement import repo_root
from analysis.results.evaluations import (evaluation_of_folder, finished_evaluations, finite, library_evaluations,
                                          physical)
from analysis.runs.batch_runner import folder_states, PipelineLock, run_batch, stop_leftover_jobs
from analysis.stats.design import design_from_study
from analysis.stats.joint import JointCalibrator, JointEvaluation
from analysis.stats.sequential import Calibrator, Evaluation, point_stats, Proposal, SlotState, Space, Standard
from analysis.study.measurements import check_against_presets, is_joint, measurements_of
from analysis.study.observables import OBSERVABLES
from analysis.study import run_files
from analysis.study.preflight import preflight
from analysis.study.definition import load_study, Study
from analysis.study.jobtable import named_run_row
from analysis.study.request import Preset
from analysis.study.schema import is_int, is_number

RUN_BASE = 700            # calibNN: run id 700 + NN
PREFIX = "calib"
LEDGER = "calibrate.json"


def space_of(study: Study) -> Space:
    """The coded space of the study's ``[calibration]``: free factors, the design's largest coded level."""
    cal = study.calibration
    if not cal:
        raise InputError(f"{study.path}: no [calibration] section (free factors and the confirmation standard)")
    bound = float(max(abs(float(v)) for v in study.design["coded_levels"]))
    return Space(tuple(study.factor_keys), (cal["free"][0], cal["free"][1]), bound)


def standard_of(study: Study) -> Standard:
    cal = study.calibration
    return Standard(target=float(study.experiment["dynamic_angle_deg"]), tol=cal["tol_deg"], se_max=cal["se_max_deg"],
                    wall_min=cal["wall_min"], p_min=cal["p_min"], max_replicates=cal["max_replicates"])


# ---- oracle mode -------------------------------------------------------------------------------------------
def load_oracle(spec: str) -> Callable:
    """``MODULE:FUNCTION`` -> the function; one-line InputError otherwise."""
    mod, _, fn = str(spec).partition(":")
    if not mod or not fn:
        raise InputError(f"--oracle {spec!r}: expected MODULE:FUNCTION")
    try:
        f = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise InputError(f"--oracle {spec!r}: cannot load it ({exc})") from None
    if not callable(f):
        raise InputError(f"--oracle {spec!r}: not callable")
    return f


def _oracle_number(call: str, r: dict, key: str, positive: bool = False, unit: bool = False) -> float:
    v = r.get(key)
    if not is_number(v):
        raise InputError(f"{call}: '{key}' = {v!r} is not a number")
    v = float(v)
    if math.isnan(v):
        return v
    if not math.isfinite(v) or (positive and not v > 0) or (unit and not 0.0 <= v <= 1.0):
        raise InputError(f"{call}: '{key}' = {v!r} " + ("must be > 0" if positive else "must lie in [0, 1]"
                                                        if unit else "is not finite"))
    return v


def oracle_evaluation(study: Study, oracle: Callable, name: str, x, seed: int, call_no: int = 0,
                      joint: bool = False) -> Evaluation:
    """One oracle call. Its answer must be a dict with numbers angle_deg, se_deg (> 0), wall_ratio (in [0, 1]) and
    a list flags, and (``joint``) "observables": {name: {"value", "se"}} of the known observables; NaN numbers
    with a flag are a failed run (kept, as a YADE run that failed). Anything else, or an exception, is refused in
    one line (InputError) naming the call and the cause: a calibration fed malformed data would only fail later,
    far from the cause."""
    call = f"oracle call {call_no} ({name})"
    try:
        r = oracle(physical(study, x), seed)
    except Exception as exc:                  # the oracle's own failure: one line, not a traceback
        raise InputError(f"{call}: raised {type(exc).__name__}: {exc}") from None
    if not isinstance(r, dict):
        raise InputError(f"{call}: returned {type(r).__name__} {str(r)[:60]!r}, not a dict with angle_deg, se_deg, "
                         "wall_ratio and flags")
    missing = [k for k in ("angle_deg", "se_deg", "wall_ratio") if k not in r]
    if missing:
        raise InputError(f"{call}: its answer has no '{missing[0]}'")
    angle = _oracle_number(call, r, "angle_deg")
    se = _oracle_number(call, r, "se_deg", positive=True)
    wall = _oracle_number(call, r, "wall_ratio", unit=True)
    fl = r.get("flags") or []
    if not isinstance(fl, (list, tuple)):
        raise InputError(f"{call}: 'flags' = {fl!r} is not a list")
    flags = [str(f) for f in fl]
    if not all(math.isfinite(v) for v in (angle, se, wall)):
        if not flags:
            raise InputError(f"{call}: NaN in its answer with no flag saying why (a failed run names its cause)")
        angle = se = wall = math.nan
    if not joint:
        return Evaluation(name, [float(v) for v in x], angle, se, wall, flags)
    obs_in = r.get("observables", {})
    if not isinstance(obs_in, dict):
        raise InputError(f"{call}: 'observables' = {obs_in!r} is not a dict of name -> {{value, se}}")
    obs = {}
    for k, v in obs_in.items():
        if k not in OBSERVABLES:
            raise InputError(f"{call}: unknown observable {k!r} (known: {', '.join(OBSERVABLES)})")
        if not isinstance(v, dict) or "value" not in v:
            raise InputError(f"{call}: observable {k} = {v!r} is not a dict with 'value' (and 'se')")
        val = _oracle_number(f"{call} observable {k}", v, "value")
        own = _oracle_number(f"{call} observable {k}", v, "se", positive=True) if v.get("se") is not None \
            else math.nan
        obs[k] = [val, own]
    return JointEvaluation(name, [float(v) for v in x], angle, se, wall, flags, obs=obs)


def make_calibrator(study: Study, space: Space, std: Standard, n_sets: int, evaluate, seed: int, evals, log,
                    **kw) -> Calibrator:
    """The loop for the study: the angle-only one for the one-measurement shorthand, the joint one
    (analysis.stats.joint) when study.toml lists its measurements."""
    if not is_joint(study):
        return Calibrator(space, std, n_sets, evaluate, lambda k: f"{PREFIX}{k:02d}", seed=seed, evals=evals,
                          log=log, **kw)
    ms = tuple(measurements_of(study))
    if any(m.observable == "dynamic_angle_deg" and m.preset is None for m in ms):   # the angle first: its
        ms = tuple(sorted(ms, key=lambda m: not (m.observable == "dynamic_angle_deg" and m.preset is None)))
    return JointCalibrator(space, std, n_sets, evaluate, lambda k: f"{PREFIX}{k:02d}", seed=seed, evals=evals,
                           log=log, measurements=ms, extent_max=float(study.calibration["identified_extent"]), **kw)


def calibrate_with_oracle(study_dir: str, oracle_spec: str, out_dir: str, budget: int = 40, batch: int = 2,
                          seed: int = 0, out=None, n_sets: int | None = None) -> dict:
    """The loop on an oracle; writes and returns ``calibration.json``'s content (see the module doc). ``n_sets``:
    the sets to confirm (default the study's [calibration] n_sets; 1 = a one-target calibration, for a side by
    side with a tool that calibrates one set)."""
    out = sys.stdout if out is None else out
    study = load_study(study_dir)
    space, std = space_of(study), standard_of(study)
    oracle = load_oracle(oracle_spec)
    calls = [0]
    joint = is_joint(study)
    for m in measurements_of(study):
        if m.preset is not None:
            raise InputError(f"{study.path}: [[experiment.measurement]] {m.label}: an oracle has one operating "
                             "condition; a measurement at another preset needs YADE runs (make calibrate)")

    def call(name: str, x) -> Evaluation:
        calls[0] += 1
        return oracle_evaluation(study, oracle, name, x, seed * 100003 + calls[0], calls[0], joint)

    design = design_from_study(study)
    initial = [call(f"design{int(r['run']):02d}", [float(r[k]) for k in study.factor_keys])
               for _, r in design.iterrows()]

    def evaluate(proposals, round_no):
        return [call(p.name, p.x) for p in proposals]

    if n_sets is None:
        n_sets = int(study.calibration["n_sets"])
    if not is_int(n_sets) or not 1 <= n_sets <= 9:
        raise InputError(f"--sets {n_sets!r}: must be an integer in 1..9")
    cal = make_calibrator(study, space, std, n_sets, evaluate, seed, initial,
                          lambda s: print(s, file=out, flush=True))
    print(f"[calibrate] oracle {oracle_spec}: the study's design, {len(initial)} calls", file=out, flush=True)
    stop = cal.run(budget, batch)
    result = result_record(study, cal, stop, oracle_calls=calls[0])
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    run_files.write_text_atomic(str(Path(out_dir) / "calibration.json"),
                                run_files.report_json(result))
    print(f"[calibrate] stopped: {stop}; {len(result['confirmed'])} confirmed set(s), {calls[0]} oracle calls"
          + (f"; identified: {str(result['identified']).lower()}" if "identified" in result else "")
          + (f" ({result['stop_detail']})" if result.get("stop_detail") else ""), file=out, flush=True)
    return result


def result_record(study: Study, cal: Calibrator, stop: str, oracle_calls: int | None = None,
                  run_paths: Callable[[str], str] | None = None, check: dict | None = None) -> dict:
    """calibration.json: the confirmed sets (params, mean, SE, min wall ratio, calls/runs), the stop reason,
    the rounds."""
    confirmed = []
    for i in cal.confirmed():
        s = cal.slots[i]
        ev = cal.at(s.point)
        ps = point_stats(ev)
        rec = {"slot": i + 1, "params": physical(study, s.point),
               "coded": {k: round(float(v), 6) for k, v in zip(study.factor_keys, s.point)},
               "mean_deg": ps.mean, "se_deg": ps.se, "se_spread_deg": ps.se_spread, "se_runs_deg": ps.se_runs,
               "wall_ratio": ps.wall_min, "calls": len(ev)}
        if run_paths is not None:
            rec["runs"] = [run_paths(e.name) for e in ev]
        confirmed.append(rec)
    rounds = [{**r, "proposals": [{**p, "params": physical(study, p["x"])} for p in r["proposals"]]}
              for r in cal.rounds]
    rec = {"stopped": stop, "target_deg": cal.std.target, "standard": asdict(cal.std), "free": list(cal.space.free),
           "new_evaluations": cal.new_count(), "confirmed": confirmed,
           "slots": [asdict(s) for s in cal.slots], "rounds": rounds}
    if isinstance(cal, JointCalibrator):
        rec.update(joint_record(study, cal))
        for c in confirmed:
            st = cal.point_stats_all(cal.slots[c["slot"] - 1].point)
            c["measurements"] = {lab: {"mean": ps.mean, "se": ps.se, "n": ps.n} for lab, ps in st.items()}
    if check is not None:
        rec["surrogate_check"] = check
    if oracle_calls is not None:
        rec = {"oracle_calls": int(oracle_calls), **rec}
    return rec


def joint_record(study: Study, cal: JointCalibrator) -> dict:
    """What a joint calibration adds to calibration.json: the measurements, whether they identify one set, the
    95 % region (its extent in each free factor, physical and coded) from every evaluation so far, the mode."""
    post = cal.identified_now()
    fa, fb = (study.factor(k) for k in cal.space.free)
    cols, rows = np.where(post.region.T)
    ax = post.axis
    region = {fa.name: [float(fa.to_physical(ax[cols].min())), float(fa.to_physical(ax[cols].max()))],
              fb.name: [float(fb.to_physical(ax[rows].min())), float(fb.to_physical(ax[rows].max()))]}
    return {"identified": bool(post.identified and cal.mode == "identify"),
            "mode": cal.mode, "stop_detail": cal.stop_detail,
            "measurements": [{"observable": m.observable, "value": m.value, "se": m.se, "tol": m.tol,
                              "se_max": m.se_max, "preset": m.preset} for m in cal.measurements],
            "region": {"level": 0.95, "extent_coded": dict(zip(cal.space.free, post.extent)),
                       "range": region, "pieces": post.pieces,
                       "mode": {fa.name: float(fa.to_physical(post.mode[0])),
                                fb.name: float(fb.to_physical(post.mode[1]))},
                       "identified_extent": cal.extent_max},
            "surrogates": cal.joint.describe(list(cal.space.keys)),
            **({"next_measurement": family_next(cal)} if cal.mode == "family" else {}),
            **({"point": _point_record(study, cal)} if cal.mode == "identify" and cal.slots[0].point else {})}


def _point_record(study: Study, cal: JointCalibrator) -> dict:
    """The identified mode's point as it stands: its parameters and each measurement's replicated mean and SE."""
    p = cal.slots[0].point
    return {"params": physical(study, p), "measurements": {lab: {"mean": ps.mean, "se": ps.se, "n": ps.n}
                                                          for lab, ps in cal.point_stats_all(p).items()}}


def family_next(cal: JointCalibrator) -> dict:
    """For a family the measurements leave: every observable of the confirmed sets' own runs ranked by how clearly
    it tells the sets apart (analysis.results.next_measurement's statistics); the first is the measurement that
    would identify one set. Empty until two sets are confirmed."""
    from analysis.results.next_measurement import set_stats, spread_of
    sets = [(i + 1, cal.at(cal.slots[i].point)) for i in cal.confirmed()]
    if len(sets) < 2:
        return {"ranked": [], "best": None}
    names = sorted({"dynamic_angle_deg", *(k for _, ev in sets for e in ev for k in e.obs)})
    measured = {m.observable for m in cal.measurements if m.preset is None}
    ranked = []
    for n in names:
        vals = [[(v, s) for v, s in (e.value(n) for e in ev if e.ok) if math.isfinite(v)] for _, ev in sets]
        sp = spread_of(set_stats(vals), [k for k, _ in sets])
        if sp is not None:
            ranked.append({"observable": n, "measured": n in measured, **sp})
    ranked.sort(key=lambda r: -r["closest_pair_z"])
    best = next((r for r in ranked if not r["measured"]), None)
    return {"ranked": ranked, "best": best}


# ---- what the report shows ----------------------------------------------------------------------------------
def surrogate_check(study: Study, evals: list[Evaluation], std: Standard, seed: int) -> dict:
    """Leave-one-out on every finished run: the regime surrogate (angle GP on the turning runs, wall GP on all)
    against the quadratic with backward elimination over all runs (the report's surface, the study's removed runs
    left out), both judged on the turning runs; the wall ratio's LOO RMSE and the slip flag's hit rate."""
    from analysis.stats import surrogate as sg
    removed = {f"run{int(r):02d}" for r in study.paper.get("removed_runs", [])}
    ok = [e for e in evals if e.ok]
    X = np.array([e.x for e in ok])
    y, se, w = (np.array([getattr(e, k) for e in ok]) for k in ("angle", "se", "wall"))
    names = [e.name for e in ok]
    loo = sg.loo(X, y, se, w, study.factor_keys, std.turning_ratio, seed)
    keep = np.array([n not in removed for n in names])
    q = np.full(len(ok), np.nan)
    q[keep] = sg.quadratic_loo(X[keep], y[keep], study.factor_keys)
    turn = sg.turning(w, std.turning_ratio)

    def score(model: str, fitted: str, pred: np.ndarray) -> dict:
        e = pred[turn] - y[turn]
        i = int(np.nanargmax(np.abs(e)))
        return {"model": model, "fitted_to": fitted, "rmse": float(np.sqrt(np.nanmean(e ** 2))), "worst": float(e[i]),
                "worst_run": np.array(names)[turn][i]}
    flag_right = int(np.sum((loo["wall"] >= std.turning_ratio) == (w >= std.turning_ratio)))
    return {"n_turning": int(turn.sum()), "n_runs": len(ok), "turning_ratio": std.turning_ratio,
            "models": [score("regime surrogate (GP)", f"{int(turn.sum()) - 1} turning runs", loo["angle"]),
                       score("quadratic, backward elimination", f"{int(keep.sum()) - 1} runs, every regime", q)],
            "wall": {"rmse": float(np.sqrt(np.mean((loo["wall"] - w) ** 2))), "flag_right": flag_right, "n": len(ok)},
            "per_run": [{"run": n, "angle": float(a), "wall": float(ww), "gp": float(g), "gp_sd": float(gs),
                         "quadratic": float(qq), "wall_gp": float(wg)}
                        for n, a, ww, g, gs, qq, wg in zip(names, y, w, loo["angle"], loo["angle_sd"], q, loo["wall"])]}


def _kind(name: str) -> str:
    for k in ("confirm", "transfer", PREFIX):
        if name.startswith(k):
            return k
    return "ccd"


def campaign_cost(runs_dir: Path, names: list[str]) -> dict:
    """The calibration runs' cost from their summaries: finished runs, core-hours (wall time x threads) and the
    minutes of each (a run without a valid summary, failed or not run, counts in neither)."""
    minutes, core_h = {}, 0.0
    for n in names:
        s = run_files.read_summary(str(runs_dir / n))
        if s is None or not isinstance(s.get("wall_time_s"), (int, float)):
            continue
        minutes[n] = round(float(s["wall_time_s"]) / 60.0, 1)
        core_h += float(s["wall_time_s"]) * int(s.get("threads") or 1) / 3600.0
    return {"runs": len(minutes), "core_hours": round(core_h, 2), "minutes": minutes}


def write_outputs(study: Study, cal: Calibrator, stop: str, rep: Path, runs_dir: Path, check: dict | None) -> dict:
    """report/<preset>/calibration.{json,md,png}: the record, its page and the family's map."""
    from analysis.report import calibration_report as cr
    root = repo_root(study)
    result = result_record(study, cal, stop, run_paths=lambda n: str((runs_dir / n).resolve().relative_to(root)),
                           check=check)
    result["cost"] = campaign_cost(runs_dir, [p["name"] for r in cal.rounds for p in r["proposals"]])
    rep.mkdir(parents=True, exist_ok=True)
    run_files.write_text_atomic(str(rep / "calibration.json"), run_files.report_json(result))
    names = {f.key: f.name for f in study.factors}
    md = [f"# Sequential calibration: preset {runs_dir.name}", "",
          "Made by `make calibrate` (analysis.runs.calibrate); figure: [calibration.png](calibration.png); record: "
          "[calibration.json](calibration.json).", ""]
    if isinstance(cal, JointCalibrator):
        md += ["## Several measurements at once", ""] + cr.joint_markdown(run_files.json_safe(result), names) + \
              ["## The loop", ""]
    md += cr.markdown(run_files.json_safe(result), names)
    run_files.write_text_atomic(str(rep / "calibration.md"), "\n".join(md) + "\n")
    if isinstance(cal, JointCalibrator):
        _joint_map(study, cal, result, rep / "calibration.png")
        return result
    sur = cal.surrogate or cal.fit()
    fa, fb = (study.factor(k) for k in cal.space.free)
    g = np.linspace(-cal.space.bound, cal.space.bound, 101)
    A, B = np.meshgrid(g, g)
    X = np.array([cal.space.point(a, b) for a, b in zip(A.ravel(), B.ravel())])
    pr = sur.predict(X)
    runs = [{"a": float(fa.to_physical(e.x[study.factor_keys.index(fa.key)])),
             "b": float(fb.to_physical(e.x[study.factor_keys.index(fb.key)])), "kind": _kind(e.name),
             "slipping": bool(e.ok and e.wall < cal.std.turning_ratio)} for e in cal.evals if e.ok]
    conf = [{"a": c["params"][fa.name], "b": c["params"][fb.name]} for c in result["confirmed"]]
    cr.family_figure(rep / "calibration.png", fa.to_physical(A), fb.to_physical(B), pr["angle"].reshape(A.shape),
                     sur.p_turning(X, cal.std.wall_min).reshape(A.shape), pr["wall"].reshape(A.shape),
                     cal.std.target, cal.std.p_min, cal.std.wall_min,
                     [f"{fa.name} [{fa.unit}]", f"{fb.name} [{fb.unit}]"], runs, conf)
    return result


def _joint_map(study: Study, cal: JointCalibrator, result: dict, path: Path) -> None:
    """calibration.png of a joint calibration: the region over the surrogates' contours, every run."""
    from analysis.report import calibration_report as cr
    post = cal.identified_now()
    fa, fb = (study.factor(k) for k in cal.space.free)
    A, B = np.meshgrid(post.axis, post.axis)
    X = np.array([cal.space.point(a, b) for a, b in zip(A.ravel(), B.ravel())])
    fields, targets = {}, {}
    for m in cal.measurements:
        fields[m.label] = cal.joint.predict(m, X)[0].reshape(A.shape)
        targets[m.label] = m.value
    ia, ib = study.factor_keys.index(fa.key), study.factor_keys.index(fb.key)
    runs = [{"a": float(fa.to_physical(e.x[ia])), "b": float(fb.to_physical(e.x[ib])),
             "kind": "library" if "/" in e.name else _kind(e.name)} for e in cal.evals if e.ok]
    conf = [{"a": c["params"][fa.name], "b": c["params"][fb.name]} for c in result["confirmed"]]
    cr.joint_figure(path, fa.to_physical(A), fb.to_physical(B), fields, targets, post.region, post.p_turning,
                    cal.std.p_min, cal.std.wall_min, [f"{fa.name} [{fa.unit}]", f"{fb.name} [{fb.unit}]"], runs, conf)


# ---- YADE mode ----------------------------------------------------------------------------------------------
def calib_row(study: Study, name: str, run: int, x, study_dir: str, preset: Preset, threads: int,
              measure_time: float) -> dict[str, str]:
    """The job-table row of one calibration run of the resolved ``preset`` (physical values, out folder, its
    measuring window)."""
    return named_run_row(study, name, run, physical(study, x), os.path.relpath(study_dir), preset, threads,
                         measure_time)


def _load_ledger(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError):
        raise InputError(f"{path}: not a calibration ledger (not JSON); move it away to start anew") from None


def resumed_state(study: Study, runs_dir: Path, space: Space, measure: float, settings: dict | None = None
                  ) -> tuple[list[Evaluation], list[SlotState], list[dict], list[Proposal]]:
    """The state a calibration goes on from: every finished run of the preset as an evaluation (a failed
    calibration run from its ledger outcome), the study's library runs (``settings``: the resolved preset's, which
    they must share), the ledger's slots and rounds, and the last round's proposals not measured yet (an
    interrupted round: the runs of it that did finish go into its outcome now)."""
    ledger_path = runs_dir / LEDGER
    ledger = _load_ledger(ledger_path)
    joint = is_joint(study)
    kind = JointEvaluation if joint else Evaluation
    evals = finished_evaluations(study, runs_dir, joint)
    if settings is not None:
        evals = library_evaluations(study, settings, joint) + evals
    slots, rounds = [], []
    if ledger:
        if ledger.get("free") != list(space.free) or float(ledger.get("measure_time_s", -1)) != measure:
            raise InputError(f"{ledger_path}: made for free factors {ledger.get('free')} and a {ledger.get('measure_time_s')}-s "
                             f"window, the study now asks {list(space.free)} and {measure:g} s; move it away to start anew")
        slots = [SlotState(**s) for s in ledger["slots"]]
        rounds = ledger["rounds"]
        asked = {p["name"]: (p["slot"], r["round"]) for r in rounds for p in r["proposals"]}
        for e in evals:
            if e.name in asked:
                e.slot, e.round = asked[e.name]
        have = {e.name for e in evals}
        for r in rounds:                      # a run that failed left no folder: its outcome stays in the ledger
            for o in r.get("outcome", []):
                if o["name"] not in have:
                    evals.append(kind(**{**o, "angle": math.nan, "se": math.nan, "wall": math.nan}))
                    have.add(o["name"])
    pending = []
    if rounds:
        done = {e.name: e for e in evals}
        last = rounds[-1]
        pending = [Proposal(**p) for p in last["proposals"] if p["name"] not in done]
        have = {o["name"] for o in last.get("outcome", [])}
        last["outcome"] = last.get("outcome", []) + [asdict(done[p["name"]]) for p in last["proposals"]
                                                     if p["name"] in done and p["name"] not in have]
    return evals, slots, rounds, pending


def _check_counts(batch: int, threads: int, budget: int) -> None:
    require_counts(batch=batch, threads=threads)
    if not is_int(budget) or budget < 0:
        raise InputError(f"--budget {budget!r}: must be an integer >= 0")


def _slurm_round(req, rows: list[dict], folders: list[tuple[int, str]], threads: int, partition: str | None,
                 account: str | None, poll_s: float, out, launcher) -> None:
    """One round's runs as a SLURM array (one task a run) and a collect job that refreshes the report, waited
    for; a round submitted by an earlier process that is still queued or running is waited for, not
    submitted again."""
    from analysis.runs.slurm.submit import submit, wait_for_live
    runs_dir = str(req.runs_dir)

    def unfinished() -> list[int]:
        return [r for r, f in folders if not run_files.is_complete(f)]
    wait_for_live(runs_dir, lambda: folder_states(folders), poll_s, out, "calibrate")
    if not unfinished():
        return
    collect = f"calibrate --study {os.path.abspath(req.study_dir)} --preset {req.preset.name} --collect-only"
    submit(req, rows, lambda verify: folder_states(folders, verify=verify), unfinished, threads, partition, account,
           False, True, poll_s, out, name="calibrate", collect_args=collect, verb="calibrate", launcher=launcher)


def calibrate_preset(study_dir: str, preset: str, budget: int = 16, batch: int = 2, jobs: int | None = None,
                     threads: int = 1, poll_s: float = 30.0, out=None, launcher=LAUNCHER, check: bool = True,
                     scheduler: str = "local", partition: str | None = None, account: str | None = None) -> str:
    """The loop on YADE runs of ``preset`` (see the module doc); returns the stop reason. ``check``: at the end,
    the surrogate's leave-one-out check on every finished run (about a minute; the report shows it).
    ``scheduler``: "local" (yade-batch here, ``jobs`` at a time) or "slurm" (each round one job array, waited for;
    ``partition``/``account`` as make ccd's)."""
    out = sys.stdout if out is None else out
    _check_counts(batch, threads, budget)
    if scheduler not in ("local", "slurm"):
        raise InputError(f"calibrate --scheduler {scheduler!r}: must be local or slurm")
    if scheduler == "slurm":
        from analysis.runs.slurm.commands import client
        from analysis.runs.slurm.scripts import partition_and_account
        partition, account = partition_and_account(partition, account)
        client(["sbatch", "--version"], "sbatch")
    req = build_request(study_dir, preset)      # the settings of every round, whatever study.toml says later
    study = req.study
    n_particles = int(req.preset.settings["n_particles"])
    space, std = space_of(study), standard_of(study)
    runs_dir = study.directory / "runs" / preset
    preflight(runs_dir, min(batch, budget), n_particles, also_writes=[study.directory / "report" / preset])
    ledger_path = runs_dir / LEDGER
    measure = float(study.calibration["measure_time"])
    joint = is_joint(study)
    if joint:
        check_against_presets(measurements_of(study), preset, lambda n: build_request(study_dir, n).preset.settings,
                              measure, f"{study.path}: [[experiment.measurement]]")
        others = sorted({m.preset for m in measurements_of(study) if m.preset})
        if others:
            raise InputError(f"{study.path}: [[experiment.measurement]] at preset {others[0]}: make calibrate runs "
                             f"one operating condition ({preset}); a measurement at another speed ranks the "
                             "family's sets (report/<preset>/measurements.md) but is not yet run by the loop")
    evals, slots, rounds, pending = resumed_state(study, runs_dir, space, measure, req.preset.as_dict())

    def save(cal: Calibrator) -> None:
        runs_dir.mkdir(parents=True, exist_ok=True)
        rec = {"preset": preset, "free": list(space.free), "measure_time_s": measure, "standard": asdict(std),
               "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "slots": [asdict(s) for s in cal.slots],
               "rounds": cal.rounds}
        run_files.write_text_atomic(str(ledger_path), json.dumps(run_files.json_safe(rec), indent=1) + "\n")
        write_outputs(study, cal, "running", study.directory / "report" / preset, runs_dir, None)

    def evaluate(proposals, round_no):
        rows = [calib_row(study, p.name, RUN_BASE + int(p.name[len(PREFIX):]), p.x, study_dir, req.preset, threads,
                          measure) for p in proposals]
        folders = [(int(r["run"]), str(runs_dir / r["description"])) for r in rows]
        todo = [r for r, (_, f) in zip(rows, folders) if not run_files.is_complete(f)]
        if todo:
            preflight(runs_dir, len(todo), n_particles, also_writes=[study.directory / "report" / preset])
            if scheduler == "slurm":
                _slurm_round(req, rows, folders, threads, partition, account, poll_s, out, launcher)
            else:
                with PipelineLock(str(runs_dir)):
                    stop_leftover_jobs(str(runs_dir), out, label="calibrate")
                    start_campaign(req, out, "calibrate")
                    run_batch(str(runs_dir), "calibrate.table", todo, lambda: folder_states(folders),
                              jobs or len(todo), threads, poll_s, out, label="calibrate", launcher=launcher)
        got = []
        kind = JointEvaluation if joint else Evaluation
        for p in proposals:
            e = evaluation_of_folder(study, runs_dir / p.name, joint)
            got.append(e if e is not None else kind(p.name, p.x, math.nan, math.nan, math.nan,
                                                    ["failed: no valid summary (see logs/" + p.name + ".log)"]))
        return got

    cal = make_calibrator(study, space, std, int(study.calibration["n_sets"]), evaluate, study.seed, evals,
                          lambda s: print(s, file=out, flush=True), slots=slots, rounds=rounds, on_change=save)
    if joint and rounds:
        cal.mode = rounds[-1].get("mode", "")
    print(f"[calibrate] preset {preset}: {len(evals)} finished run(s) reused, {cal.new_count()} of them the "
          f"calibration's; budget {budget} new run(s), batch {batch}, measuring {measure:g} s a run"
          + (", each round a SLURM array" if scheduler == "slurm" else ""), file=out, flush=True)
    if pending:
        print(f"[calibrate] resuming round {rounds[-1]['round']}: {', '.join(p.name for p in pending)}",
              file=out, flush=True)
    stop = cal.run(budget, batch, resume=pending)
    rep = study.directory / "report" / preset
    if check:
        print("[calibrate] the surrogate's leave-one-out check on every finished run ...", file=out, flush=True)
    result = write_outputs(study, cal, stop, rep, runs_dir,
                           surrogate_check(study, cal.evals, std, study.seed) if check else None)
    print(f"[calibrate] stopped: {stop}; {len(result['confirmed'])} of {len(cal.slots)} set(s) confirmed, "
          f"{cal.new_count()} new run(s) of {budget}; {rep / 'calibration.json'}", file=out, flush=True)
    return stop


def collect_calibration(study_dir: str, preset: str, out=None) -> int:
    """``calibrate --preset P --collect-only`` (what a SLURM round's collect job runs): the report of the
    calibration as its ledger and run folders stand, with a line per run of the last round; proposes and runs
    nothing and leaves the ledger to the loop. 0 when every run of that round finished, else 1."""
    out = sys.stdout if out is None else out
    req = build_request(study_dir, preset)
    study = req.study
    space, std = space_of(study), standard_of(study)
    runs_dir = study.directory / "runs" / preset
    evals, slots, rounds, pending = resumed_state(study, runs_dir, space, float(study.calibration["measure_time"]),
                                                  req.preset.as_dict())
    if not rounds:
        raise InputError(f"{runs_dir / LEDGER}: no calibration round to collect (run make calibrate first)")
    cal = make_calibrator(study, space, std, int(study.calibration["n_sets"]), lambda p, r: [], study.seed, evals,
                          lambda s: None, slots=slots, rounds=rounds)
    if is_joint(study):
        cal.mode = rounds[-1].get("mode", "")
    last = rounds[-1]
    failed = [o["name"] for o in last["outcome"] if not math.isfinite(finite(o.get("angle")))]
    for o in last["outcome"]:
        state = "FAILED" if o["name"] in failed else f"{o['angle']:.2f} +- {o['se']:.2f} deg, wall {o['wall']:.2f}"
        print(f"[calibrate] round {last['round']}: {o['name']} {state}", file=out, flush=True)
    for p in pending:
        print(f"[calibrate] round {last['round']}: {p.name} not finished (see {runs_dir / 'logs' / p.name}.log)",
              file=out, flush=True)
    state = "confirmed" if not pending and len(cal.confirmed()) == len(cal.slots) else "running"
    rep = study.directory / "report" / preset
    write_outputs(study, cal, state, rep, runs_dir, _kept_check(rep, evals))
    print(f"[calibrate] report: {rep / 'calibration.md'}", file=out, flush=True)
    return 1 if pending or failed else 0


def _kept_check(rep: Path, evals: list[Evaluation]) -> dict | None:
    """The report's leave-one-out check (which the loop computes and the collect does not), kept when it was
    made on the same finished runs; None otherwise (a stale check is dropped, not shown)."""
    try:
        old = json.loads((rep / "calibration.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(old, dict):
        return None
    chk = old.get("surrogate_check")
    names = sorted(e.name for e in evals if e.ok)
    return chk if chk and sorted(r["run"] for r in chk.get("per_run", [])) == names else None


def calibrate_command(data: str | None = None, preset: str | None = None, oracle: str | None = None,
                      study_dir: str | None = None, out_dir: str | None = None, budget: int | None = None,
                      batch: int = 2, jobs: int | None = None, threads: int = 1, scheduler: str = "local",
                      poll_s: float = 30.0, seed: int = 0, partition: str | None = None, account: str | None = None,
                      collect_only: bool = False, n_sets: int | None = None, **surface) -> int:
    """``python3 -m analysis calibrate``, one of three modes: ``oracle`` (the sequential loop on an analytic
    function, needs ``study_dir`` and ``out_dir``), ``preset`` (the loop on YADE runs, ``make calibrate``) or
    ``data`` (invert the surface fitted to a CSV: analysis.stats.calibration.calibrate_csv, with the keyword
    arguments ``surface``). 0 when confirmed (``data``: always), else 1. ``collect_only`` (``preset``): the
    report only (:func:`collect_calibration`)."""
    from analysis.stats.calibration import calibrate_csv
    modes = [m for m, v in (("data", data), ("preset", preset), ("oracle", oracle)) if v]
    if len(modes) != 1:
        raise InputError("calibrate: give exactly one of --data CSV, --preset NAME, --oracle MODULE:FUNCTION")
    if oracle:
        if not study_dir or not out_dir:
            raise InputError("calibrate --oracle: needs --study DIR and --out DIR")
        res = calibrate_with_oracle(study_dir, oracle, out_dir, budget=40 if budget is None else budget,
                                    batch=batch, seed=seed, n_sets=n_sets)
        return 0 if res["stopped"] == "confirmed" else 1
    if preset:
        if not study_dir:
            raise InputError("calibrate --preset: needs --study DIR")
        if collect_only:
            return collect_calibration(study_dir, preset)
        stop = calibrate_preset(study_dir, preset, budget=16 if budget is None else budget, batch=batch, jobs=jobs,
                                threads=threads, poll_s=poll_s, scheduler=scheduler, partition=partition,
                                account=account)
        return 0 if stop == "confirmed" else 1
    print(calibrate_csv(data, seed=seed, study_dir=study_dir, **surface))
    return 0
