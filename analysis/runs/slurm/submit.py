"""``make ccd SCHEDULER=slurm``: submit the study's pending runs as one job array, then a collect job.

:func:`run_slurm`: build the request and validate exactly as the local path (analysis.runs.request.build_request,
analysis.runs.pipeline.check_options) -> find the
runs without a valid finished folder (pipeline.runs_to_compute: damaged or stale runs are moved aside
first) -> write ``runs/<preset>/preset.json`` and a job table of the requested runs, centre points first, to ``runs/<preset>/slurm/jobs.table``
-> fill the two scripts (analysis.runs.slurm.scripts) into ``runs/<preset>/slurm/`` -> ``sbatch --parsable
array.sbatch`` with ``--array`` = the table lines of the pending runs only -> ``sbatch --parsable
--dependency=afterany:<array job> collect.sbatch``. The collect job runs ``python3 -m analysis ccd
--collect-only``, i.e. pipeline.finish_ccd, the same code as the end of the local ``make ccd``. Logs:
``runs/<preset>/logs/`` (``runNN.log`` per run as locally, ``slurm-<job>_<task>.out``, ``collect-<job>.log``
and ``.rc``). Every submission is appended to the ledger (analysis.runs.slurm.ledger); a new submission is
refused while one of those jobs is still queued or running.
"""
from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Callable

from analysis.errors import InputError
from analysis.paths import LAUNCHER
from analysis.runs import pipeline
from analysis.runs.batch_runner import PipelineLock, RunState
from analysis.runs.slurm import ledger
from analysis.runs.slurm.commands import array_spec, client, ended, queued, sbatch
from analysis.runs.slurm.scripts import build_scripts, partition_and_account
from analysis.runs.slurm.status import status_lines
from analysis.runs.status import count_line
from analysis.runs.request import build_request, design_rows, start_campaign
from analysis.study.jobtable import read_jobtable, write_jobtable
from analysis.study.request import Request


def run_slurm(study_dir: str, preset: str, threads: int = 1, runs: list[int] | None = None,
              partition: str | None = None, account: str | None = None, dry_run: bool = False,
              wait: bool = False, poll_s: float = 15.0, out=sys.stdout) -> int:
    """Submit the pending runs as an array + the collect job (or print the scripts: ``dry_run``).

    Returns 0 once submitted (``wait``: the collect job's exit status, 0 ok, 1 some run failed)."""
    partition, account = partition_and_account(partition, account)
    if not math.isfinite(poll_s) or poll_s <= 0:
        raise InputError(f"--poll {poll_s!r}: must be a number of seconds > 0")
    req = build_request(study_dir, preset, runs)
    pipeline.check_options(1, threads, study_dir)
    pipeline._check_shell_safe("working folder", os.getcwd())
    rows = design_rows(req, threads)     # centre points first, as locally

    def track(verify: bool) -> list[RunState]:
        return pipeline.run_states(study_dir, preset, list(req.runs), verify=verify)

    def pending_after_set_aside() -> list[int]:
        return pipeline.runs_to_compute(req, out)

    return submit(req, rows, track, pending_after_set_aside, threads, partition, account,
                  dry_run, wait, poll_s, out, runs_opt=runs)


def submit(req: Request, rows: list[dict], track: Callable[[bool], list[RunState]],
           to_compute: Callable[[], list[int]], threads: int, partition: str | None, account: str | None,
           dry_run: bool, wait: bool, poll_s: float, out, runs_opt: list[int] | None = None,
           name: str = "jobs", collect_args: str | None = None, verb: str = "ccd",
           launcher: str | os.PathLike = LAUNCHER) -> int:
    """Submit the job-table ``rows`` whose run ids ``to_compute()`` returns as one array, then the collect job
    (or print the scripts: ``dry_run``), under the preset's lock, refusing while a job of this preset is still
    queued. ``track(verify)``: the states of every run reported on. The runner of ``make ccd``, ``make confirm``
    and ``make transfer`` with SCHEDULER=slurm; ``req``: the campaign's request, whose preset.json is written with
    the job table. 0 once submitted (``wait``: the collect job's exit status). ``launcher``: what each array task
    runs (default the safe launcher)."""
    study, study_dir, preset = req.study, req.study_dir, req.preset.name
    runs_dir = req.runs_dir
    label = verb
    if dry_run:
        pending = [s.run for s in track(True) if s.status != "done"]
        sc = build_scripts(req, rows, pending, threads, runs_opt, partition, account,
                           name, collect_args, verb, launcher)
        _print_plan(sc, study, preset, len(rows), pending, out, dry=True, label=label)
        return 0
    client(["sbatch", "--version"], "sbatch")
    with PipelineLock(runs_dir):
        subs = ledger.submissions(runs_dir)
        live = queued(ledger.job_ids(subs))
        if live:
            jobs = sorted({j for j, _ in live})
            raise InputError(f"{runs_dir}: SLURM job(s) {', '.join(jobs)} of this study and preset are still queued "
                             f"or running; wait for them (make ccd-status SCHEDULER=slurm) or scancel them first")
        pending = to_compute()
        sc = build_scripts(req, rows, pending, threads, runs_opt, partition, account,
                           name, collect_args, verb, launcher)
        os.makedirs(sc["slurm_dir"], exist_ok=True)
        os.makedirs(sc["logs"], exist_ok=True)
        start_campaign(req, out, label)           # the settings the array's tasks read
        write_jobtable(sc["table"], rows)
        read_jobtable(sc["table"])            # the launcher refuses anything else; fail here, early
        for key in ("array", "collect"):
            with open(sc[f"{key}_script"], "w", encoding="utf-8") as f:
                f.write(sc[key])
        _print_plan(sc, study, preset, len(rows), pending, out, dry=False, label=label)
        array_job = sbatch([sc["array_script"]], "array job") if pending else None
        entry = {"time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "array_job": array_job, "collect_job": None,
                 "lines": {str(r): sc["lines"][r] for r in pending}, "threads": threads, "partition": partition,
                 "account": account, "table": os.path.basename(sc["table"])}
        dep = [f"--dependency=afterany:{array_job}"] if array_job else []
        try:
            collect_job = sbatch([*dep, sc["collect_script"]], "collect job")
        except InputError as exc:                 # the array is in: record it, so status and resubmission see it
            ledger.record(runs_dir, entry)
            raise InputError(f"{exc} (array job {array_job} was submitted; when it ends, collect with "
                             f"'python3 -m analysis {collect_args or 'ccd ... --collect-only'}')") from None
        entry["collect_job"] = collect_job
        ledger.record(runs_dir, entry)
    if array_job:
        print(f"[{label}] submitted array job {array_job} (tasks {array_spec(list(sc['lines'].values()))}) and "
              f"collect job {collect_job} (after any end of {array_job})", file=out, flush=True)
    else:
        print(f"[{label}] nothing to compute; submitted collect job {collect_job}", file=out, flush=True)
    runs_arg = f" RUNS={','.join(str(r) for r in runs_opt)}" if runs_opt else ""
    print(f"[{label}] follow: make ccd-status SCHEDULER=slurm STUDY={study_dir} PRESET={preset}{runs_arg}   "
          f"(or squeue --me); logs: {sc['logs']}/", file=out, flush=True)
    if not wait:
        return 0
    return wait_collect(lambda: track(False), runs_dir, collect_job, sc["logs"], poll_s, out, label)


def _print_plan(sc: dict, study, preset: str, n_runs: int, pending: list[int], out, dry: bool,
                label: str = "ccd") -> None:
    done = n_runs - len(pending)
    print(f"[{label}] study {study.name}, preset {preset}: {n_runs} runs, {done} already finished, "
          f"{len(pending)} to submit ({sc['resources'].cpus} cpu(s), {sc['resources'].mem}, "
          f"{sc['resources'].time_limit} per task)", file=out, flush=True)
    if not dry:
        return
    print(f"[{label}] dry run: nothing is written or submitted. 'make {label} SCHEDULER=slurm' would write the job table "
          f"{sc['table']} and these two scripts, then run:", file=out)
    if pending:
        print(f"    sbatch --parsable {sc['array_script']}", file=out)
        print(f"    sbatch --parsable --dependency=afterany:<array job id> {sc['collect_script']}", file=out)
    else:
        print(f"    sbatch --parsable {sc['collect_script']}      (no run to compute: collect only)", file=out)
    for key in ("array", "collect"):
        print(f"\n# ---- {sc[key + '_script']}\n{sc[key]}", file=out, end="")
    out.flush()


def wait_for_live(runs_dir: str, track: Callable[[], list[RunState]], poll_s: float, out, label: str) -> bool:
    """If a submission of this preset (its ledger) is still queued or running, say so and block until it has
    ended (through its collect job when it has one); False when nothing was live. A loop that resumes after its
    own process stopped (``make calibrate SCHEDULER=slurm`` again) waits for its round instead of submitting it
    twice."""
    subs = ledger.submissions(runs_dir)
    live = queued(ledger.job_ids(subs))
    if not live:
        return False
    last = subs[-1]
    jobs = ", ".join(sorted({j for j, _ in live}))
    print(f"[{label}] SLURM job(s) {jobs} of this preset (submitted {last.get('time', '?')}) are still queued or "
          f"running: waiting for them", file=out, flush=True)
    if last.get("collect_job"):
        wait_collect(track, runs_dir, last["collect_job"], os.path.join(runs_dir, "logs"), poll_s, out, label)
    while queued(ledger.job_ids(subs)):
        time.sleep(min(2.0, poll_s))
    return True


def wait_collect(track: Callable[[], list[RunState]], runs_dir: str, collect_job: str, logs: str, poll_s: float,
                 out, label: str = "ccd") -> int:
    """Block until the collect job has ended, printing progress; print its log; its exit status."""
    last, t_print = "", 0.0
    while True:
        live = queued({collect_job})
        if not live:
            break
        if time.time() - t_print >= poll_s:
            states = track()
            lines, counts = status_lines(states, runs_dir)
            msg = "\n".join([str(counts)] + [ln for ln in lines if "running" in ln])
            if msg != last:
                print("\n".join([count_line(counts, len(states), label)] + [ln for ln in lines if "running" in ln]),
                      file=out, flush=True)
                last = msg
            t_print = time.time()
        time.sleep(min(2.0, poll_s))
    log = os.path.join(logs, f"collect-{collect_job}.log")
    try:
        print(f"[{label}] collect job {collect_job} ended; its log ({log}):\n" + Path(log).read_text(errors="replace"),
              file=out, end="", flush=True)
    except OSError:
        print(f"[{label}] collect job {collect_job} ended without a log at {log}", file=out, flush=True)
    try:
        return int(Path(logs, f"collect-{collect_job}.rc").read_text().strip())
    except (OSError, ValueError):
        state = ended(collect_job).get(None, ("unknown", ""))
        print(f"[{label}] collect job {collect_job}: {state[0]} (exit code {state[1] or '?'}) before writing its "
              f"status", file=out, flush=True)
        return 1
