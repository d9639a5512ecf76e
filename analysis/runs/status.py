"""``make ccd-status``: where every run of a request stands, one line each, from its folder and, where a
scheduler ran it, from its job (done / running / pending / failed; the SLURM side:
analysis.runs.slurm.status)."""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

from analysis.runs import pipeline
from analysis.runs.batch_runner import RunState, read_progress
from analysis.runs.request import build_request


@dataclass(frozen=True)
class Task:
    """A scheduler's word on a run's latest job: its state and id, and what the state means."""
    state: str             # the scheduler's own word, e.g. RUNNING
    job: str               # e.g. '1234_2' (array job, task)
    running: bool          # the job is computing the run now
    live: bool             # the job is still queued or running


def status_lines(states: list[RunState], tasks: dict[int, Task] | None = None) -> tuple[list[str], dict]:
    """One line per run (folder state, and its job's while not done) and the counts."""
    tasks = tasks or {}
    counts = {"done": 0, "running": 0, "pending": 0, "failed": 0}
    lines = []
    for st in states:
        task = tasks.get(st.run)
        job = f"  job {task.job} {task.state}" if task else ""
        if st.status == "done":
            kind = st.summary.get("status", "?")
            counts["failed" if kind == "failed" else "done"] += 1
            what = f"done ({kind})" if kind != "failed" else f"FAILED: {st.summary.get('failure')}"
        elif task and task.running or st.status == "running":
            counts["running"] += 1
            what = "running"
            prog = read_progress(st.folder)
            if prog:
                what += (f" ({prog.get('phase')}, t = {prog.get('time', 0):.2f} of <= "
                         f"{prog.get('target_time', 0):.2f} s simulated)")
        elif task and not task.live:
            counts["failed"] += 1
            what = f"FAILED (task {task.state}; no summary; resubmit to compute it)"
        else:
            counts["pending"] += 1
            what = "pending (queued)" if task and task.live else "pending (not submitted)"
        lines.append(f"    {st.name}  {what}{job}")
    return lines, counts


def count_line(counts: dict, total: int, label: str = "ccd") -> str:
    return (f"[{label}] {time.strftime('%H:%M:%S')} runs done {counts['done']}/{total}, running {counts['running']}, "
            f"pending {counts['pending']}, failed {counts['failed']}")


def requested_runs(study_dir: str, preset: str, runs: list[int] | None):
    """(study, run ids) of a status request, validated as the run itself would be."""
    req = build_request(study_dir, preset, runs)
    pipeline.check_options(1, 1, study_dir)
    return req.study, list(req.runs)


def print_status(study, study_dir: str, preset: str, all_runs: list[int], source: str,
                 tasks: dict[int, Task] | None, out) -> int:
    """The header (``source``: where the states come from), the count line and one line per run; 0."""
    lines, counts = status_lines(pipeline.run_states(study_dir, preset, all_runs), tasks)
    print(f"[ccd] study {study.name}, preset {preset}: {source}", file=out)
    print(count_line(counts, len(all_runs)), file=out)
    print("\n".join(lines), file=out, flush=True)
    return 0


def local_status(study_dir: str, preset: str, runs: list[int] | None = None, out=sys.stdout) -> int:
    """The run folders alone (the local scheduler): done / running / pending / failed per run."""
    study, all_runs = requested_runs(study_dir, preset, runs)
    return print_status(study, study_dir, preset, all_runs, "local run folders", None, out)
