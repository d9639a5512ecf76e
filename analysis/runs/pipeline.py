"""``make ccd``: the study's design run through yade-batch, resumable, loud on failure (no YADE).

Steps: validate the study and preset -> find the runs without a finished folder -> write a job
table of those runs only -> run ``yade-batch`` (through yade_scripts/batch.py, status page on
loopback) with the safe launcher yade_scripts/yade_job.py, J jobs x T threads -> print progress
(runs done/total, each running job's simulated time against its target, ETA) -> check every run's
own summary (yade-batch exits 0 even when a job fails) -> collect the results CSV -> report.

A study/preset is locked while a pipeline runs on it (flock on ``runs/<preset>/.pipeline.lock``),
and each run locks its own folder, so a second ``make ccd`` never runs a job twice.

Processes: yade-batch and its jobs run in their own process group, whose id is written to
``runs/<preset>/.batch.pgid``. The pipeline takes the group down with it: on SIGTERM/SIGINT/SIGHUP,
when its parent (``make``) dies (PR_SET_PDEATHSIG), and yade-batch dies with the pipeline even
under ``kill -9`` (PR_SET_PDEATHSIG=SIGKILL). Jobs orphaned by a killed yade-batch are waited for
(they finish their run); jobs orphaned by a ``kill -9`` of the pipeline itself are stopped by the
next pipeline (from ``.batch.pgid``) before it starts anything, so no run is ever computed twice.
Finished runs are checked file by file (analysis.study.run_check); a damaged or stale one is moved
aside to ``runNN.bad-<time>/`` and computed again, never used.
"""
from __future__ import annotations

import ctypes
import fcntl
import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from analysis.study import run_check

from analysis.study import run_files
from analysis.stats.design import design_from_study
from analysis.errors import InputError
from analysis.paths import BATCH, DRUM, LAUNCHER, ROOT
from analysis.study.jobtable import read_jobtable, jobtable_rows, write_jobtable
from analysis.study.presets import preset_settings, run_folder
from analysis.study.definition import load_study



@dataclass
class RunState:
    run: int
    folder: str
    status: str            # 'done' | 'running' | 'pending'
    progress: dict | None = None
    summary: dict | None = None


def run_states(study_dir: str, preset: str, runs: list[int], verify: bool = False) -> list[RunState]:
    """Where each run stands, from its folder alone (``verify``: check every file, analysis.study.run_check)."""
    out = []
    for r in runs:
        folder = run_folder(study_dir, preset, r)
        summ = run_files.read_summary(folder)
        if summ is not None and (not verify or run_check.check_run(folder, summ) is None):
            out.append(RunState(r, folder, "done", summary=summ))
            continue
        prog = None
        try:
            import json
            with open(os.path.join(folder + ".partial", "progress.json"), encoding="utf-8") as f:
                prog = json.load(f)
        except (OSError, ValueError):
            pass
        # a .partial folder with progress is 'running' only while its job holds the run's flock; otherwise the
        # job was interrupted and the run waits (pending); its next job resumes it from its last checkpoint
        # (yade_scripts/drum_run.py), or starts it over when there is none
        live = prog is not None and run_lock_held(folder)
        out.append(RunState(r, folder, "running" if live else "pending", progress=prog if live else None))
    return out


def run_lock_held(folder: str) -> bool:
    """True when a process holds the run's ``<folder>.lock`` flock (yade_scripts/drum_run.py takes it).

    Read from /proc/locks, without touching the lock: a probe that took it, even briefly, could make a
    starting job see the run as taken."""
    try:
        st = os.stat(folder + ".lock")
        key = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
        with open("/proc/locks", encoding="ascii") as f:
            rows = [line.split() for line in f]
    except OSError:
        return False
    for row in rows:
        fields = [x for x in row if x.count(":") == 2]     # the maj:min:inode field
        if "FLOCK" in row and fields and fields[0] == key:
            return True
    return False


def format_progress(states: list[RunState], t_start: float, jobs: int, done_at_start: int) -> str:
    """One progress block: runs done/total, running jobs' simulated time, ETA."""
    done = [s for s in states if s.status == "done"]
    running = [s for s in states if s.status == "running"]
    pending = [s for s in states if s.status == "pending"]
    lines = [f"[ccd] {time.strftime('%H:%M:%S')} runs done {len(done)}/{len(states)}, running {len(running)}, "
             f"pending {len(pending)}"]
    rates = []
    for s in running:
        p = s.progress
        frac = min(1.0, p["time"] / p["target_time"]) if p.get("target_time") else 0.0
        lines.append(f"    run{s.run:02d}: {p['phase']:<8} t = {p['time']:.2f} of <= {p['target_time']:.2f} s simulated, "
                     f"{p['wall_s'] / 60:.1f} min wall")
        if p["time"] > 0.05:
            rates.append(p["wall_s"] / max(frac, 1e-3))
    new_done = [s for s in done if s.summary and s.summary.get("wall_time_s") and
                s.summary.get("date", "") >= time.strftime("%Y-%m-%d", time.localtime(t_start))]
    per_run = None
    if len(done) > done_at_start and new_done:
        per_run = sum(s.summary["wall_time_s"] for s in new_done) / len(new_done)
    elif rates:
        per_run = sum(rates) / len(rates)
    if per_run:
        remaining = len(pending) * per_run
        for s in running:
            p = s.progress
            frac = min(1.0, p["time"] / p["target_time"]) if p.get("target_time") else 0.0
            remaining += max(0.0, per_run * (1 - frac))
        lines.append(f"    ETA ~{remaining / max(1, jobs) / 60:.0f} min (about {per_run / 60:.1f} min per run, "
                     f"{jobs} jobs at a time; runs stop early when steady)")
    return "\n".join(lines)


class PipelineLock:
    """Exclusive flock on ``<runs>/.pipeline.lock``; released when the process ends, however it ends."""

    def __init__(self, runs_dir: str):
        os.makedirs(runs_dir, exist_ok=True)
        self.path = os.path.join(runs_dir, ".pipeline.lock")
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)

    def __enter__(self):
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"{self.path}: another 'make ccd' is running on this study and preset") from None
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


SAFE_PATH_RE = re.compile(r"^[A-Za-z0-9_./+-]+$")
PR_SET_PDEATHSIG = 1


def _prctl_pdeathsig(sig: int) -> None:
    """Ask Linux to send ``sig`` to this process when its parent dies (0 clears it)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _check_shell_safe(what: str, path: str) -> None:
    """yade-batch puts the table, launcher and script paths unquoted into a shell command line."""
    if not SAFE_PATH_RE.match(os.path.abspath(path)):
        raise InputError(f"{what} {path!r}: the path holds characters yade-batch would pass unquoted to the "
                         f"shell (allowed: letters, digits and _ . / + -)")


def check_request(study, design, preset: str, runs: list[int] | None, jobs: int, threads: int,
                  study_dir: str) -> tuple[list[int], list[dict]]:
    """Validate everything a pipeline run needs before anything starts; (run ids, job-table rows)."""
    all_runs = [int(r) for r in design["run"]]
    if runs:
        unknown = sorted(set(runs) - set(all_runs))
        if unknown:
            raise InputError(f"--runs: unknown run id {unknown[0]} (design has {all_runs[0]}..{all_runs[-1]})")
        all_runs = [r for r in all_runs if r in runs]
    for flag, v in (("--jobs", jobs), ("--threads", threads)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"{flag} {v!r}: must be an integer >= 1")
    for what, path in (("--study", study_dir), ("project folder", str(ROOT))):
        _check_shell_safe(what, path)
    rows = jobtable_rows(study, design[design["run"].isin(all_runs)], preset=preset, threads=threads,
                         study_ref=os.path.relpath(study_dir))
    return all_runs, rows


def run_ccd(study_dir: str, preset: str, jobs: int = 2, threads: int = 1, poll_s: float = 15.0,
            runs: list[int] | None = None, report: bool = True, out=sys.stdout) -> int:
    """The whole pipeline; returns the exit status (0 ok, 1 some run failed, 2 bad input)."""
    study = load_study(study_dir)
    preset_settings(study, preset)           # validates the preset before anything starts
    design = design_from_study(study)
    all_runs, rows = check_request(study, design, preset, runs, jobs, threads, study_dir)
    if not math.isfinite(poll_s) or poll_s <= 0:
        raise InputError(f"--poll {poll_s!r}: must be a number of seconds > 0")
    runs_dir = os.path.join(study_dir, "runs", preset)
    with PipelineLock(runs_dir):
        stop_leftover_jobs(runs_dir, out)
        todo = runs_to_compute(study, study_dir, preset, design, all_runs, out)
        done0 = len(all_runs) - len(todo)
        print(f"[ccd] study {study.name}, preset {preset}: {len(all_runs)} runs, {done0} already finished, "
              f"{len(todo)} to run ({jobs} jobs x {threads} threads)", file=out, flush=True)
        if todo:
            # centre points first: they are the reference for the angle, the speed and reproducibility
            centre = {int(r) for r in design.loc[(design[[f"x{i + 1}" for i in range(len(study.factors))]] == 0)
                                                 .all(axis=1), "run"]}
            todo_rows = sorted((r for r in rows if int(r["run"]) in todo), key=lambda r: int(r["run"]) not in centre)
            rc = _run_batch(study_dir, preset, todo_rows, all_runs, jobs, threads, runs_dir, poll_s, done0, out)
            if rc not in (0, None):
                print(f"[ccd] yade-batch exited with status {rc}", file=out, flush=True)
        return finish_ccd(study_dir, preset, all_runs, report, out)


def runs_to_compute(study, study_dir: str, preset: str, design, all_runs: list[int], out) -> list[int]:
    """Run ids without a valid finished folder (damaged or stale ones are moved aside first)."""
    set_aside_bad_runs(study, study_dir, preset, design, all_runs, out)
    return [s.run for s in run_states(study_dir, preset, all_runs) if s.status != "done"]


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
    study = load_study(study_dir)
    preset_settings(study, preset)
    design = design_from_study(study)
    all_runs, _ = check_request(study, design, preset, runs, 1, threads, study_dir)
    with PipelineLock(os.path.join(study_dir, "runs", preset)):
        return finish_ccd(study_dir, preset, all_runs, report, out)


def _stale_reason(summary: dict, design_row, study, preset: str, run: int) -> str | None:
    """Why a valid summary does not belong to this design line (None if it does)."""
    if summary.get("run") != run:
        return f"summary is of run {summary.get('run')!r}"
    if summary.get("preset") != preset:
        return f"summary is of preset {summary.get('preset')!r}"
    params = summary.get("params") or {}
    want = {f.name: float(design_row[f.name]) for f in study.factors}
    want["poisson_ratio"] = float(study.material["poisson_ratio"])
    for k, v in want.items():
        got = params.get(k)
        if not isinstance(got, (int, float)) or not math.isclose(got, v, rel_tol=1e-9, abs_tol=0.0):
            return f"summary {k} = {got!r} but the study now has {v!r}"
    ran_with = summary.get("preset_settings") or {}
    now = preset_settings(study, preset)
    changed = sorted(k for k in now if k in ran_with and ran_with[k] != now[k])
    if changed:
        k = changed[0]
        return f"preset '{preset}' changed since the run ({k}: {ran_with[k]!r} -> {now[k]!r})"
    return None


def set_aside_bad_runs(study, study_dir: str, preset: str, design, runs: list[int], out) -> list[int]:
    """Move finished-looking run folders that are damaged or stale to ``runNN.bad-<time>``; their ids."""
    moved = []
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for r in runs:
        folder = run_folder(study_dir, preset, r)
        if not os.path.isdir(folder):
            continue
        summ = run_files.read_summary(folder)
        why = run_check.check_run(folder, summ)
        if why is None:
            why = _stale_reason(summ, design[design["run"] == r].iloc[0], study, preset, r)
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


def group_members(pgid: int) -> list[int]:
    """Live (non-zombie) processes of process group ``pgid``, from /proc."""
    pids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat", encoding="utf-8", errors="replace") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[0] != "Z" and int(fields[2]) == pgid:
            pids.append(int(d))
    return pids


def _ours(pid: int) -> bool:
    """True if ``pid``'s command line is yade-batch (batch.py) or one of our jobs (launcher, drum.py)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmd = f.read().replace(b"\0", b" ").decode("utf-8", "replace")
    except OSError:
        return False
    return any(str(p) in cmd for p in (BATCH, LAUNCHER, DRUM))


def stop_group(pgid: int, grace_s: float = 3.0) -> int:
    """SIGTERM, then SIGKILL, the pipeline-started processes of group ``pgid``; how many there were."""
    victims = [p for p in group_members(pgid) if _ours(p)]
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for p in victims:
            try:
                os.kill(p, sig)
            except ProcessLookupError:
                pass
        t_end = time.time() + grace_s
        while time.time() < t_end and [p for p in group_members(pgid) if p in victims]:
            time.sleep(0.05)
            _reap()
        if not [p for p in group_members(pgid) if p in victims]:
            break
    return len(victims)


def _reap() -> None:
    """Collect exited children (yade-batch) so they do not linger as zombies."""
    try:
        while os.waitpid(-1, os.WNOHANG)[0] > 0:
            pass
    except ChildProcessError:
        pass


def stop_leftover_jobs(runs_dir: str, out) -> None:
    """Stop the jobs of an earlier pipeline that was killed (``.batch.pgid``), before starting any."""
    path = os.path.join(runs_dir, ".batch.pgid")
    try:
        pgid = int(open(path, encoding="utf-8").read().split()[0])
    except (OSError, ValueError, IndexError):
        return
    n = stop_group(pgid)
    if n:
        print(f"[ccd] stopped {n} leftover process(es) of an interrupted pipeline (process group {pgid}); "
              f"their runs start again", file=out, flush=True)
    os.unlink(path)


def _run_batch(study_dir, preset, rows, all_runs, jobs, threads, runs_dir, poll_s, done0, out) -> int:
    table = os.path.join(runs_dir, "jobs.table")
    logs = os.path.join(runs_dir, "logs")
    os.makedirs(logs, exist_ok=True)
    write_jobtable(table, rows)
    read_jobtable(table)                     # the launcher refuses anything else; fail here, early
    cmd = [sys.executable, str(BATCH), "--jobs", str(jobs * threads), "--job-threads", str(threads),
           "--executable", str(LAUNCHER), "--log", os.path.join(logs, "@.log"),
           "--global-log", os.path.join(logs, "yade-batch.log"), "--plot-update", "0",
           "--disable-pynotify", table, str(DRUM)]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)

    def child_setup() -> None:               # in the child, before exec: own group, dies with us
        os.setsid()
        _prctl_pdeathsig(signal.SIGKILL)

    t0 = time.time()
    ppid = os.getppid()
    _prctl_pdeathsig(signal.SIGTERM)         # `make` killed -> we get SIGTERM -> handler below
    proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=os.getcwd(), preexec_fn=child_setup)
    pgid = proc.pid
    pgid_file = os.path.join(runs_dir, ".batch.pgid")
    with open(pgid_file, "w", encoding="utf-8") as f:
        f.write(f"{pgid}\n")

    def on_signal(signum, frame):
        stop_group(pgid)
        print(f"[ccd] {signal.Signals(signum).name}: stopped yade-batch and its jobs; "
              f"run 'make ccd' again to resume (finished runs are kept)", file=out, flush=True)
        raise SystemExit(128 + signum)

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    try:
        if os.getppid() != ppid:             # parent died before PDEATHSIG was armed
            os.kill(os.getpid(), signal.SIGTERM)
        last = ""
        while True:
            try:
                rc = proc.wait(timeout=poll_s)
                break
            except subprocess.TimeoutExpired:
                pass
            msg = format_progress(run_states(study_dir, preset, all_runs), t0, jobs, done0)
            if msg != last:
                print(msg, file=out, flush=True)
                last = msg
        orphans = [p for p in group_members(pgid) if _ours(p)]
        if orphans:                          # yade-batch was killed: its running jobs finish their runs
            print(f"[ccd] yade-batch ended (status {rc}) with {len(orphans)} job process(es) still running; "
                  f"waiting for them", file=out, flush=True)
            while [p for p in group_members(pgid) if _ours(p)]:
                time.sleep(min(poll_s, 0.5))
        print(format_progress(run_states(study_dir, preset, all_runs), t0, jobs, done0), file=out, flush=True)
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        _prctl_pdeathsig(0)
        try:
            os.unlink(pgid_file)
        except OSError:
            pass
    return rc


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
    from analysis.report import document as report
    from analysis.results import runs_table as results
    df = results.collect(study_dir, preset)
    path = os.path.join(study_dir, "results", preset, "results.csv")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    results.write_results(df, path)
    rep = report.write_report(study_dir, preset)
    print(f"[ccd] results: {path}\n[ccd] report:  {rep}", file=out, flush=True)
