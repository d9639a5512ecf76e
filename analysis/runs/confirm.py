"""Confirmation runs: simulate the calibrated parameter sets again and put them beside the experiment.

``make confirm`` -> ``python3 -m analysis confirm``: fit the response surface to the preset's finished runs
(the report's fit, analysis.results.surface_fit.fit_surface), invert it at the experimental angle (analysis.stats.calibration,
the report's seed and starts, so the sets are the report's tables), take the ``n_sets`` first sets (those
nearest the design centre, then those with the narrowest prediction interval), and run each once with the drum model through the same safe launcher as ``make ccd``
(yade_scripts/yade_job.py, a job table parsed without eval). Set k (1-based) is run id 900 + k (its seed
is study seed + 900 + k) in folder ``runs/<preset>/confirmKK``; ``runs/<preset>/confirm.json`` records
the surface's prediction for each set. The report's "Confirmation runs" section reads those folders.

A finished confirm folder is never recomputed; the sets are fixed in confirm.json at the first call, so
a later call (after more CCD runs changed the surface) completes the same sets unless ``--new`` is given.

``--surface table2`` (``make transfer``) does the same with the sets calibrated on the refit of the
paper's Table 2 (EDEM's results, the study's [paper] removed runs excluded, as in the report): EDEM's
calibration carried into YADE. They run as ``runs/<preset>/transferKK`` (run id 950 + k, plan in
``transfer.json``) and need no YADE CCD, so they can be run on any preset, before and after a model change.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.errors import InputError, require_counts
from analysis.paths import LAUNCHER
from analysis.runs.slurm.scripts import partition_and_account
from analysis.runs.slurm.submit import submit
from analysis.runs.request import build_request, start_campaign
from analysis.runs.batch_runner import folder_states, PipelineLock, run_batch, stop_leftover_jobs
from analysis.results import runs_table as results
from analysis.results.preset_analysis import surfaces
from analysis.stats.calibration import calibrate, refine
from analysis.stats.paper import runs_text
from analysis.study import run_files
from analysis.study.definition import load_study
from analysis.study.jobtable import named_run_row, PARAM_COLUMNS
from analysis.study.preflight import preflight
from analysis.study.presets import check_measure_time
from analysis.study.request import Preset

# surface the sets are calibrated on -> (folder prefix, run id base)
SOURCES: dict[str, tuple[str, int]] = {"preset": ("confirm", 900), "table2": ("transfer", 950)}


def check_source(source: str) -> tuple[str, int]:
    """(folder prefix, run id base) of a ``--surface`` choice; one-line error otherwise."""
    if source not in SOURCES:
        raise InputError(f"--surface {source!r}: choose {' or '.join(SOURCES)}")
    return SOURCES[source]


def _surface(study, df: pd.DataFrame, preset: str, source: str):
    """(fit, description) of the surface the sets are calibrated on (analysis.results.preset_analysis.surfaces: the
    report's); InputError if the preset has none yet, or, for ``table2``, the study has no paper to refit."""
    surface, comparison, _ = surfaces(study, df)
    if source == "table2":
        if comparison is None:
            raise InputError(f"confirm --surface table2: {study.path} has no paper's table and printed surface "
                             "([paper], [paper.surface], [design] table2) to calibrate on")
        removed = tuple(study.paper["removed_runs"])
        return comparison.refit, "refit of the paper's Table 2 (EDEM)" + (f", {runs_text(removed)} excluded"
                                                                          if removed else "")
    if surface.fit is None:
        raise InputError(f"confirm: preset '{preset}' has no response surface yet ({surface.why.rstrip('.')})")
    return surface.fit, f"fitted to the runs of preset '{preset}'"


def _plan_set(study, prefix: str, base: int, k: int, row) -> dict:
    """Set ``k``'s record in the plan: folder name, run id, coded and physical values, distance, pred and PI."""
    cols = study.factor_keys + [f.name for f in study.factors] + ["distance", "pred", "pi_low", "pi_high"]
    return {"name": replicate_name(prefix, k, 1), "run": base + k, **{col: float(row[col]) for col in cols}}


def calibrated_sets(study_dir: str, preset: str, n_sets: int, n_starts: int = 100,
                    source: str = "preset") -> tuple[pd.DataFrame, dict]:
    """The ``n_sets`` calibrated sets nearest the design centre (coded x.., physical, pred, PI) and the fit.

    ``source``: "preset" = the surface fitted to the preset's own runs; "table2" = the refit of the
    paper's Table 2 (EDEM), whatever the preset has run."""
    check_source(source)
    study = load_study(study_dir)
    target = float(study.experiment["dynamic_angle_deg"])
    fit, what = _surface(study, results.collect(study, preset), preset, source)
    cal = calibrate(fit, target, "alpha", n_starts, study.seed, check_runs=(), study=study)
    if not cal.reachable or not len(cal.nearest):
        raise InputError(f"confirm: no parameter set inside |x_i| <= {cal.bound:.3f} is predicted to give "
                         f"{target:g} deg on the surface {what}")
    # set 1..: the local minima of |x| on the level set (nearest the centre), then the level-set points with
    # the narrowest prediction intervals
    sets = pd.concat([cal.nearest, cal.narrowest], ignore_index=True)
    sets = sets.loc[~sets[list(study.factor_keys)].round(3).duplicated()].head(n_sets).reset_index(drop=True)
    meta = {"target_deg": target, "surface": what, "terms": list(fit.term_names), "n_runs_fitted": int(fit.n),
            "search_bound_coded": cal.bound, "n_starts": n_starts, "seed": study.seed}
    return sets, meta


REPLICATE_RUN_STEP = 1000     # replicate r of set k: run id base + k + 1000 (r - 1), so its own seed and fill


def replicate_name(prefix: str, k: int, r: int) -> str:
    """Folder of replicate ``r`` (1-based) of set ``k``: confirm01, confirm01r02, ... (r = 1 keeps the old name)."""
    return f"{prefix}{k:02d}" if r == 1 else f"{prefix}{k:02d}r{r:02d}"


def job_rows(study, sets: pd.DataFrame, study_dir: str, preset: Preset, threads: int,
             source: str = "preset", replicates: int = 1, measure_time: float = 0.0) -> list[dict[str, str]]:
    """Job-table rows of the sets (of the resolved ``preset``): description confirmKK[rRR] (transfer...), run 900 (950) + k (+ 1000 (r - 1)),
    physical values, out; ``measure_time`` > 0 [simulated s]: a column fixing the measuring phase's length
    (yade_scripts/drum.py). Replicates differ only in run id, hence seed, hence fill."""
    prefix, base = check_source(source)
    rows = []
    ref = os.path.relpath(study_dir)
    for r in range(1, replicates + 1):
        for k, s in enumerate(sets.itertuples(index=False), start=1):
            name = replicate_name(prefix, k, r)
            run = base + k + REPLICATE_RUN_STEP * (r - 1)
            params = {c: float(getattr(s, c)) for c in PARAM_COLUMNS if c != "poisson_ratio" and hasattr(s, c)}
            rows.append(named_run_row(study, name, run, params, ref, preset, threads, measure_time))
    return rows


def _load_or_make_plan(study_dir: str, preset: str, n_sets: int, new: bool, source: str = "preset",
                       write: bool = True, measure_time: float | None = None) -> dict:
    """The plan in ``<prefix>.json`` (made at the first call): the sets and the measuring window of all their
    runs (``measure_time_s``, 0 = the preset's). ``measure_time`` None keeps the plan's; another value than the
    plan's is an InputError (the replicates of a set would mix windows) unless ``new``."""
    prefix, base = check_source(source)
    study = load_study(study_dir)
    path = Path(study_dir) / "runs" / preset / f"{prefix}.json"
    if path.is_file() and not new:
        plan = json.loads(path.read_text(encoding="utf-8"))
        planned = float(plan.get("measure_time_s", 0.0))
        if measure_time is not None and float(measure_time) != planned:
            raise InputError(f"confirm: {path} measures its runs for {planned:g} s (0: the preset's window); "
                             f"--measure-time {measure_time:g} would mix windows among the replicates (--new: a new plan)")
        if len(plan["sets"]) >= n_sets:
            return plan
        measure_time = planned
    sets, meta = calibrated_sets(study_dir, preset, n_sets, source=source)
    plan = {**meta, "preset": preset, "made": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "measure_time_s": float(measure_time or 0.0),
            "sets": [_plan_set(study, prefix, base, k, r) for k, (_, r) in enumerate(sets.iterrows(), start=1)]}
    if write:
        path.parent.mkdir(parents=True, exist_ok=True)
        run_files.write_text_atomic(str(path), json.dumps(plan, indent=1) + "\n")
    return plan


def refine_plan(study_dir: str, preset: str, from_set: int, source: str = "preset", out=None) -> dict:
    """Append to the plan one set refined from set ``from_set``'s finished replicates (analysis.stats.calibration.
    refine: one step along the surface's gradient by the measured offset from the target), as the plan's next set
    (confirmKK, run id base + KK; it inherits the plan's measuring window). Run it with ``make confirm
    SETS=KK``. InputError: no plan, no such set, no finished run of it, or the surface changed since the plan."""
    out = sys.stdout if out is None else out
    prefix, base = check_source(source)
    study = load_study(study_dir)
    path = Path(study_dir) / "runs" / preset / f"{prefix}.json"
    if not path.is_file():
        raise InputError(f"confirm --refine: no plan {path} yet (run make confirm first)")
    plan = json.loads(path.read_text(encoding="utf-8"))
    if not 1 <= from_set <= len(plan["sets"]):
        raise InputError(f"confirm --refine {from_set}: the plan has sets 1-{len(plan['sets'])}")
    conf = results.confirmation_runs(study_dir, preset, prefix=prefix)
    means = results.replicate_means(conf) if len(conf) else pd.DataFrame(columns=["set"])
    m = means[means["set"] == from_set]
    if not len(m):
        raise InputError(f"confirm --refine {from_set}: set {from_set} has no finished run with an angle")
    m = m.iloc[0]
    study = load_study(study_dir)
    fit, _ = _surface(study, results.collect(study, preset), preset, source)
    if list(fit.term_names) != list(plan["terms"]):
        raise InputError(f"confirm --refine: the surface is not the plan's any more (terms {plan['terms']}); "
                         "make a new plan with --new")
    old = plan["sets"][from_set - 1]
    x = [float(old[k]) for k in study.factor_keys]
    r = refine(fit, x, float(m["phi_mean"]), float(plan["target_deg"]), float(plan["search_bound_coded"]),
               study=study).iloc[0]
    k = len(plan["sets"]) + 1
    ses = [float(v) for v in (m["phi_se"], m["phi_se_runs"]) if np.isfinite(v)]     # judged by the larger
    new = {**_plan_set(study, prefix, base, k, r), "refined_from": from_set, "measured_deg": float(m["phi_mean"]),
           "measured_n": int(m["n"]), "measured_se_deg": max(ses) if ses else None,
           "offset_deg": float(r["offset"]), "expected_deg": float(r["expected"])}
    plan["sets"].append(new)
    run_files.write_text_atomic(str(path), json.dumps(plan, indent=1) + "\n")
    print(f"[confirm] set {from_set} measured {new['measured_deg']:.2f} deg over {new['measured_n']} run(s), "
          f"the surface {float(old['pred']):.2f}: offset {new['offset_deg']:+.2f} deg", file=out, flush=True)
    print(f"[confirm] set {k} ({new['name']}, refined from set {from_set}): "
          + ", ".join(f"{f.name} {new[f.name]:.4g}" for f in study.factors)
          + f"; surface {new['pred']:.2f}, expected with the offset {new['expected_deg']:.2f} deg. "
          f"Run it: make confirm PRESET={preset} SETS={k} [REPLICATES=n]", file=out, flush=True)
    return new


def run_confirmations(study_dir: str, preset: str, n_sets: int = 1, jobs: int = 1, threads: int = 1,
                      new: bool = False, report: bool = True, poll_s: float = 30.0, out=None,
                      source: str = "preset", replicates: int = 1, launcher=LAUNCHER, scheduler: str = "local",
                      partition: str | None = None, account: str | None = None, dry_run: bool = False,
                      wait: bool = False, collect_only: bool = False, measure_time: float | None = None) -> int:
    """Plan (or reuse) the sets, run the unfinished ones (each ``replicates`` times, one seed each), rewrite the
    report; 0 ok, 1 a run failed. ``scheduler`` "local": through the batch runner of ``make ccd``
    (analysis.runs.batch_runner: the preset's lock, signals, process group); "slurm": as one SLURM array and a
    collect job (analysis.runs.slurm.submit.submit, the path of ``make ccd SCHEDULER=slurm``; ``dry_run`` prints the
    scripts, ``wait`` blocks for the collect job). ``collect_only``: compute nothing, report what is there (what
    the SLURM collect job runs). ``measure_time`` [simulated s]: each run's measuring window (0: the preset's;
    None: the plan's), fixed in the plan. ``launcher``: the local job executable (tests pass a stand-in)."""
    out = sys.stdout if out is None else out
    require_counts(sets=n_sets, jobs=jobs, threads=threads, replicates=replicates)
    if scheduler not in ("local", "slurm"):
        raise InputError(f"--scheduler {scheduler!r}: unknown scheduler (allowed: local, slurm)")
    if scheduler != "slurm" and (dry_run or wait or partition or account):
        raise InputError("--dry-run, --wait, --partition, --account: only with --scheduler slurm")
    if measure_time is not None:
        check_measure_time(measure_time)
    prefix, _ = check_source(source)
    req = build_request(study_dir, preset)
    study = req.study
    runs_dir = Path(study_dir) / "runs" / preset
    plan = _load_or_make_plan(study_dir, preset, n_sets, new, source, write=not dry_run, measure_time=measure_time)
    sets = pd.DataFrame(plan["sets"][:n_sets])
    window = float(plan.get("measure_time_s", 0.0))
    rows = job_rows(study, sets, study_dir, req.preset, threads, source, replicates, window)
    folders = [(int(row["run"]), str(runs_dir / row["description"])) for row in rows]

    def unfinished() -> list[int]:
        return [r for r, folder in folders if not run_files.is_complete(folder)]
    pending = set(unfinished())
    todo = [row for row in rows if int(row["run"]) in pending]
    print(f"[confirm] preset {preset}: {len(sets)} set(s) x {replicates} replicate(s) calibrated on the surface "
          f"{plan.get('surface', '')}, measuring {f'{window:g} s' if window else 'as the preset'}, "
          f"{len(rows) - len(todo)} already run, {len(todo)} to run",
          file=out, flush=True)
    for k, r in enumerate(sets.itertuples(index=False), start=1):
        print(f"[confirm] set {k} ({r.name}): surface predicts {r.pred:.2f} deg [{r.pi_low:.1f}, {r.pi_high:.1f}] "
              "at " + ", ".join(f"{f.name} {getattr(r, f.name):.4g}" for f in study.factors), file=out, flush=True)
    if scheduler == "slurm" and not collect_only:
        partition, account = partition_and_account(partition, account)
        collect = (f"confirm --study {os.path.abspath(study_dir)} --preset {preset} --sets {n_sets} "
                   f"--replicates {replicates} --surface {source} --threads {threads} --collect-only")
        return submit(req, rows, lambda verify: folder_states(folders, verify=verify),
                      unfinished, threads,
                      partition, account, dry_run, wait, poll_s, out, name=prefix, collect_args=collect,
                      verb="confirm" if source == "preset" else "transfer")
    if todo and not collect_only:
        preflight(runs_dir, len(todo), int(req.preset.settings["n_particles"]),
                  also_writes=[study.directory / "report" / preset] if report else [])
        with PipelineLock(str(runs_dir)):
            stop_leftover_jobs(str(runs_dir), out, label="confirm")
            start_campaign(req, out, "confirm")
            run_batch(str(runs_dir), f"{prefix}.table", todo, lambda: folder_states(folders), jobs, threads,
                      poll_s, out, label="confirm", launcher=launcher)
    failed = []
    for row in rows:
        name = row["description"]
        s = run_files.read_summary(str(runs_dir / name))
        if s is None or s.get("status") == "failed":
            failed.append(name)
            print(f"[confirm] {name} FAILED: see {runs_dir / 'logs' / (name + '.log')}", file=out, flush=True)
        else:
            phi = (s.get("angle") or {}).get("mean_deg")
            print(f"[confirm] {name}: YADE {phi:.2f} deg (experiment {plan['target_deg']:g})", file=out, flush=True)
    if report:
        from analysis.report.document import write_report
        print(f"[confirm] report: {write_report(study_dir, preset)}", file=out, flush=True)
    return 1 if failed else 0


def confirm_command(study_dir: str, preset: str, refine: int | None = None, source: str = "preset", **run) -> int:
    """``python3 -m analysis confirm``: with ``refine`` K, add to the plan a set refined from set K and run nothing
    (:func:`refine_plan`), else run the sets (:func:`run_confirmations` with the keyword arguments ``run``)."""
    from analysis.study.request import require_preset
    preset = require_preset(load_study(study_dir), preset)
    if refine is not None:
        refine_plan(study_dir, preset, refine, source=source)
        return 0
    return run_confirmations(study_dir, preset, source=source, **run)
