"""``make ccd-status SCHEDULER=slurm``: each run from its folder (done / failed / inconsistent) and, while it
is not done, the state of its latest array task: squeue for queued and running tasks, then ``scontrol show
job`` and ``sacct`` for ended ones (analysis.runs.slurm.commands)."""
from __future__ import annotations

import os
import sys

from analysis.runs import status
from analysis.runs.batch_runner import RunState
from analysis.runs.slurm.commands import LIVE, RUNNING, ended, queued
from analysis.runs.slurm.ledger import job_ids, submissions


def task_states(runs_dir: str) -> dict[int, status.Task]:
    """run id -> the SLURM state of its latest submitted array task."""
    subs = submissions(runs_dir)
    live = queued(job_ids(subs))
    out: dict[int, status.Task] = {}
    cache: dict[str, dict] = {}
    for s in reversed(subs):
        job = s.get("array_job")
        if not job:
            continue
        for run_s, line in s.get("lines", {}).items():
            run = int(run_s)
            if run in out:
                continue
            state = live.get((job, line))
            if state is None:
                if job not in cache:
                    cache[job] = ended(job)
                state = cache[job].get(line, ("unknown (purged by SLURM, no accounting)", ""))[0]
            out[run] = status.Task(state, f"{job}_{line}", running=state in RUNNING, live=state in LIVE)
    return out


def status_lines(states: list[RunState], runs_dir: str) -> tuple[list[str], dict]:
    """One line per run, with its array task while not done, and the counts."""
    return status.status_lines(states, task_states(runs_dir))


def slurm_status(study_dir: str, preset: str, runs: list[int] | None = None, out=sys.stdout) -> int:
    """Print where every run stands (folders, and squeue/scontrol/sacct); 0."""
    study, all_runs = status.requested_runs(study_dir, preset, runs)
    runs_dir = os.path.join(study_dir, "runs", preset)
    tasks = task_states(runs_dir)
    subs = submissions(runs_dir)
    jobs = ", ".join(f"array {s.get('array_job') or '-'} + collect {s.get('collect_job')}" for s in subs[-3:])
    source = f"SLURM submissions {len(subs)}{' (latest: ' + jobs + ')' if subs else ''}"
    return status.print_status(study, study_dir, preset, all_runs, source, tasks, out)
