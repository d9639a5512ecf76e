"""``make ccd``: the study's design run through yade-batch, resumable, loud on failure (no YADE).

Steps: build the request (analysis.runs.request: the study, the preset resolved once, the design, the run ids)
-> find the runs without a finished folder -> write the preset's ``preset.json`` and a job table of those runs
only -> run ``yade-batch`` (through yade_scripts/batch.py, status page on
loopback) with the safe launcher yade_scripts/yade_job.py, J jobs x T threads -> print progress
(runs done/total, each running job's simulated time against its target, ETA) -> check every run's
own summary (yade-batch exits 0 even when a job fails) -> collect the results CSV -> report.

Locks, process groups, signals and progress: analysis.runs.batch_runner, the runner ``make confirm`` and
``make transfer`` use too.
Finished runs are checked file by file (analysis.study.run_check); a damaged or stale one is moved
aside to ``runNN.bad-<time>/`` and computed again, never used.
"""
from __future__ import annotations

import math
import os
import re
import sys
import time

from analysis.errors import InputError, require_counts
from analysis.paths import ROOT
from analysis.study.preflight import preflight
from analysis.runs.batch_runner import PipelineLock, RunState, folder_states, run_batch, stop_leftover_jobs
from analysis.runs.request import build_request, design_rows, start_campaign
from analysis.study import run_check, run_files
from analysis.study.presets import run_folder
from analysis.study.request import Request


def run_states(study_dir: str, preset: str, runs: list[int], verify: bool = False) -> list[RunState]:
    """Where each design run stands, from its folder alone (analysis.runs.batch_runner.folder_states)."""
    return folder_states([(r, run_folder(study_dir, preset, r)) for r in runs], verify=verify)


SAFE_PATH_RE = re.compile(r"^[A-Za-z0-9_./+-]+$")


def _check_shell_safe(what: str, path: str) -> None:
    """yade-batch puts the table, launcher and script paths unquoted into a shell command line."""
    if not SAFE_PATH_RE.match(os.path.abspath(path)):
        raise InputError(f"{what} {path!r}: the path holds characters yade-batch would pass unquoted to the "
                         f"shell (allowed: letters, digits and _ . / + -)")


def check_options(jobs: int, threads: int, study_dir: str) -> None:
    """Validate the run-time options of a pipeline before anything starts (the request itself is checked by
    analysis.runs.request.build_request)."""
    require_counts(jobs=jobs, threads=threads)
    for what, path in (("--study", study_dir), ("project folder", str(ROOT))):
        _check_shell_safe(what, path)


def run_ccd(study_dir: str, preset: str, jobs: int = 2, threads: int = 1, poll_s: float = 15.0,
            runs: list[int] | None = None, report: bool = True, out=sys.stdout) -> int:
    """The whole pipeline; returns the exit status (0 ok, 1 some run failed, 2 bad input)."""
    req = build_request(study_dir, preset, runs)
    check_options(jobs, threads, study_dir)
    rows = design_rows(req, threads)          # centre points first
    if not math.isfinite(poll_s) or poll_s <= 0:
        raise InputError(f"--poll {poll_s!r}: must be a number of seconds > 0")
    runs_dir = req.runs_dir
    all_runs = list(req.runs)
    pending = [s.run for s in run_states(study_dir, preset, all_runs) if s.status != "done"]
    preflight(runs_dir, len(pending), int(req.preset.settings["n_particles"]),
              also_writes=[os.path.join(study_dir, "results", preset), os.path.join(study_dir, "report", preset)]
              if report else [])
    with PipelineLock(runs_dir):
        stop_leftover_jobs(runs_dir, out)
        todo = runs_to_compute(req, out)
        done0 = len(all_runs) - len(todo)
        print(f"[ccd] study {req.study.name}, preset {preset}: {len(all_runs)} runs, {done0} already finished, "
              f"{len(todo)} to run ({jobs} jobs x {threads} threads)", file=out, flush=True)
        if todo:
            start_campaign(req, out)          # the settings the queued jobs read, whatever study.toml says later
            todo_rows = [r for r in rows if int(r["run"]) in todo]
            rc = run_batch(runs_dir, "jobs.table", todo_rows, lambda: run_states(study_dir, preset, all_runs),
                           jobs, threads, poll_s, out)
            if rc not in (0, None):
                print(f"[ccd] yade-batch exited with status {rc}", file=out, flush=True)
        return finish_ccd(study_dir, preset, all_runs, report, out)


def runs_to_compute(req: Request, out) -> list[int]:
    """Run ids of the request without a valid finished folder (damaged or stale ones are moved aside first)."""
    set_aside_bad_runs(req, out)
    return [s.run for s in run_states(req.study_dir, req.preset.name, list(req.runs)) if s.status != "done"]


def finish_ccd(study_dir: str, preset: str, all_runs: list[int], report: bool, out) -> int:
    """After the jobs (local or SLURM): check every summary, list inconsistent and failed runs, collect the
    results CSV and write the report; the exit status (0 ok, 1 some run failed or is missing)."""
    runs_dir = os.path.join(study_dir, "runs", preset)
    states = run_states(study_dir, preset, all_runs, verify=True)
    failed = [s for s in states if s.status != "done" or s.summary.get("status") == "failed"]
    inconsistent = [s for s in states if s.status == "done" and s.summary.get("status") == "inconsistent"]
    for s in inconsistent:
        print(f"[ccd] run{s.run:02d} inconsistent: {'; '.join(s.summary.get('flags', []))}", file=out)
    for s in failed:
        why = s.summary.get("failure") if s.summary else _last_log_line(runs_dir, s.run)
        print(f"[ccd] run{s.run:02d} FAILED: {why}", file=out)
    if report:
        _collect_and_report(study_dir, preset, out)
    print(f"[ccd] finished: {len(states) - len(failed)} of {len(states)} runs done, {len(inconsistent)} "
          f"inconsistent, {len(failed)} failed", file=out, flush=True)
    return 1 if failed else 0


def collect_ccd(study_dir: str, preset: str, runs: list[int] | None = None, threads: int = 1,
                report: bool = True, out=sys.stdout) -> int:
    """The end of ``make ccd`` alone (what the SLURM collect job runs): validate, then :func:`finish_ccd`
    under the study/preset's pipeline lock. Computes nothing."""
    req = build_request(study_dir, preset, runs)
    check_options(1, threads, study_dir)
    with PipelineLock(req.runs_dir):
        return finish_ccd(study_dir, preset, list(req.runs), report, out)


def _stale_reason(summary: dict, req: Request, run: int) -> str | None:
    """Why a valid summary does not belong to this request's design line of ``run`` (None if it does)."""
    preset = req.preset.name
    if summary.get("run") != run:
        return f"summary is of run {summary.get('run')!r}"
    if summary.get("preset") != preset:
        return f"summary is of preset {summary.get('preset')!r}"
    params = summary.get("params") or {}
    design_row = req.design_row(run)
    want = {f.name: float(design_row[f.name]) for f in req.study.factors}
    want["poisson_ratio"] = float(req.study.material["poisson_ratio"])
    for k, v in want.items():
        got = params.get(k)
        if not isinstance(got, (int, float)) or not math.isclose(got, v, rel_tol=1e-9, abs_tol=0.0):
            return f"summary {k} = {got!r} but the study now has {v!r}"
    ran_with = summary.get("preset_settings") or {}
    now = req.preset.settings
    changed = sorted(k for k in now if k in ran_with and ran_with[k] != now[k])
    if changed:
        k = changed[0]
        return f"preset '{preset}' changed since the run ({k}: {ran_with[k]!r} -> {now[k]!r})"
    return None


def set_aside_bad_runs(req: Request, out) -> list[int]:
    """Move the request's finished-looking run folders that are damaged or stale to ``runNN.bad-<time>``; their ids."""
    moved = []
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for r in req.runs:
        folder = run_folder(req.study_dir, req.preset.name, r)
        if not os.path.isdir(folder):
            continue
        summ = run_files.read_summary(folder)
        why = run_check.check_run(folder, summ)
        if why is None:
            why = _stale_reason(summ, req, r)
        if why is None:
            continue
        dest, k = f"{folder}.bad-{stamp}", 1
        while os.path.exists(dest):
            dest, k = f"{folder}.bad-{stamp}.{k}", k + 1
        os.replace(folder, dest)
        moved.append(r)
        print(f"[ccd] run{r:02d}: {why}; moved to {os.path.basename(dest)}/, it will be computed again",
              file=out, flush=True)
    return moved


def _last_log_line(runs_dir: str, run: int) -> str:
    path = os.path.join(runs_dir, "logs", f"run{run:02d}.log")
    try:
        text = open(path, encoding="utf-8", errors="replace").read()
        text = text.split("=================== JOB SUMMARY", 1)[0]     # yade-batch's footer
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    except OSError:
        return "no summary and no log (never started?)"
    return f"no summary; log ends: {lines[-1][:200]}" if lines else "no summary; empty log"


def _collect_and_report(study_dir: str, preset: str, out) -> None:
    """results/<preset>/results.csv and the report, from one pass over the preset's run folders."""
    from analysis.report import document as report
    from analysis.results import runs_table as results
    runs = results.collect_preset(study_dir, preset)
    path = os.path.join(study_dir, "results", preset, "results.csv")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    results.write_results(runs.design, path)
    rep = report.write_report(runs.study, preset, runs=runs)
    print(f"[ccd] results: {path}\n[ccd] report:  {rep}", file=out, flush=True)
