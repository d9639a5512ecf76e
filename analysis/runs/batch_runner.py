"""The batch runner every local YADE job goes through: ``make ccd``, ``make confirm`` and ``make transfer``
(no YADE import here; YADE runs in the child processes).

:func:`run_batch` writes a job table of the runs to compute (analysis.study.jobtable: numbers and plain
quoted names only), starts ``yade-batch`` (yade_scripts/batch.py: its status page on loopback) with the safe
launcher yade_scripts/yade_job.py, J jobs x T threads, and prints one progress block whenever it changes
(:func:`format_progress`: runs done/total, each running job's simulated time against its target, ETA).
It returns yade-batch's exit status, which is 0 even when a job failed: callers check each run's summary.

A preset's runs folder is locked while a batch runs on it (:class:`PipelineLock`, flock on
``runs/<preset>/.pipeline.lock``) and each run locks its own folder (yade_scripts/drum_run.py), so a second
``make ccd`` or ``make confirm`` never runs a job twice. yade-batch and its jobs run in their own process
group, whose id is written to ``runs/<preset>/.batch.pgid``; the runner takes the group down with it on
SIGTERM/SIGINT/SIGHUP and when its parent dies (PR_SET_PDEATHSIG), and yade-batch dies with the runner even
under ``kill -9``. Jobs orphaned by a killed yade-batch finish their run; jobs orphaned by a ``kill -9`` of
the runner are stopped by the next runner (:func:`stop_leftover_jobs`) before it starts anything.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Callable

from analysis.errors import InputError
from analysis.paths import BATCH, DRUM, LAUNCHER, ROOT
from analysis.study import run_check, run_files
from analysis.study.processes import die_with_parent, signal_each, try_lock, unlock
from analysis.study.jobtable import read_jobtable, write_jobtable

OURS = (BATCH, LAUNCHER, DRUM)      # what the runner starts: yade-batch, the launcher, the drum script


@dataclass
class RunState:
    """Where one run stands, from its folder alone. ``name``: its folder and log name (run07, confirm01)."""
    run: int
    folder: str
    status: str            # 'done' | 'running' | 'pending'
    progress: dict | None = None
    summary: dict | None = None
    name: str = ""

    def __post_init__(self):
        if not self.name:
            self.name = os.path.basename(self.folder)


def folder_states(runs: list[tuple[int, str]], verify: bool = False) -> list[RunState]:
    """Where each (run id, folder) stands: done (a valid summary; ``verify``: every file checked,
    analysis.study.run_check), running (its ``.partial`` has progress and its job holds the run's lock) or
    pending (never started, or interrupted: its next job resumes it from its last checkpoint)."""
    out = []
    for r, folder in runs:
        summ = run_files.read_summary(folder)
        if summ is not None and (not verify or run_check.check_run(folder, summ) is None):
            out.append(RunState(r, folder, "done", summary=summ))
            continue
        prog = read_progress(folder)
        live = prog is not None and run_lock_held(folder)
        out.append(RunState(r, folder, "running" if live else "pending", progress=prog if live else None))
    return out


def read_progress(folder: str) -> dict | None:
    """The ``progress.json`` a run in progress keeps in ``<folder>.partial/``; None when there is none."""
    try:
        with open(os.path.join(folder + ".partial", "progress.json"), encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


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


def format_progress(states: list[RunState], t_start: float, jobs: int, done_at_start: int,
                    label: str = "ccd") -> str:
    """One progress block, headed ``[label]``: runs done/total, running jobs' simulated time, ETA."""
    done = [s for s in states if s.status == "done"]
    running = [s for s in states if s.status == "running"]
    pending = [s for s in states if s.status == "pending"]
    lines = [f"[{label}] {time.strftime('%H:%M:%S')} runs done {len(done)}/{len(states)}, running {len(running)}, "
             f"pending {len(pending)}"]
    rates = []
    for s in running:
        p = s.progress
        frac = min(1.0, p["time"] / p["target_time"]) if p.get("target_time") else 0.0
        lines.append(f"    {s.name}: {p['phase']:<8} t = {p['time']:.2f} of <= {p['target_time']:.2f} s simulated, "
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
        self.fd: int | None = None

    def __enter__(self):
        self.fd = try_lock(self.path)
        if self.fd is None:
            raise InputError(f"{self.path}: another 'make ccd' or 'make confirm' is running on this study and preset")
        return self

    def __exit__(self, *exc):
        unlock(self.fd)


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


def _ours(pid: int, ours=OURS) -> bool:
    """True if ``pid``'s command line is yade-batch (batch.py) or one of our jobs (launcher, drum.py)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmd = f.read().replace(b"\0", b" ").decode("utf-8", "replace")
    except OSError:
        return False
    return any(str(p) in cmd for p in ours)


def stop_group(pgid: int, grace_s: float = 3.0, ours=OURS) -> int:
    """SIGTERM, then SIGKILL, the runner-started processes of group ``pgid`` (command lines naming one of
    ``ours``); how many there were."""
    victims = [p for p in group_members(pgid) if _ours(p, ours)]
    for sig in (signal.SIGTERM, signal.SIGKILL):
        signal_each(victims, sig)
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


def stop_leftover_jobs(runs_dir: str, out, label: str = "ccd") -> None:
    """Stop the jobs of an earlier pipeline that was killed (``.batch.pgid``), before starting any."""
    path = os.path.join(runs_dir, ".batch.pgid")
    try:
        pgid = int(open(path, encoding="utf-8").read().split()[0])
    except (OSError, ValueError, IndexError):
        return
    n = stop_group(pgid)
    if n:
        print(f"[{label}] stopped {n} leftover process(es) of an interrupted pipeline (process group {pgid}); "
              f"their runs start again", file=out, flush=True)
    os.unlink(path)


def run_batch(runs_dir: str, table_name: str, rows: list[dict], track: Callable[[], list[RunState]],
              jobs: int, threads: int, poll_s: float, out, label: str = "ccd",
              launcher: str | os.PathLike = LAUNCHER) -> int:
    """Run the job-table ``rows`` through yade-batch; yade-batch's exit status (0 even if a job failed).

    ``runs_dir``: the preset's runs folder (holds the table, ``logs/<description>.log`` and the process
    group file); call it holding its :class:`PipelineLock`. ``track()``: the states of every run the caller
    reports on (progress lines). ``launcher``: the job executable yade-batch starts (tests pass a stand-in)."""
    table = os.path.join(runs_dir, table_name)
    logs = os.path.join(runs_dir, "logs")
    os.makedirs(logs, exist_ok=True)
    write_jobtable(table, rows)
    read_jobtable(table)                     # the launcher refuses anything else; fail here, early
    cmd = [sys.executable, str(BATCH), "--jobs", str(jobs * threads), "--job-threads", str(threads),
           "--executable", str(launcher), "--log", os.path.join(logs, "@.log"),
           "--global-log", os.path.join(logs, "yade-batch.log"), "--plot-update", "0",
           "--disable-pynotify", table, str(DRUM)]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)

    def child_setup() -> None:               # in the child, before exec: own group, dies with us
        os.setsid()
        die_with_parent(signal.SIGKILL)

    t0 = time.time()
    done0 = sum(s.status == "done" for s in track())
    ppid = os.getppid()
    die_with_parent(signal.SIGTERM)         # `make` killed -> we get SIGTERM -> handler below
    proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=os.getcwd(), preexec_fn=child_setup)
    pgid = proc.pid
    pgid_file = os.path.join(runs_dir, ".batch.pgid")
    with open(pgid_file, "w", encoding="utf-8") as f:
        f.write(f"{pgid}\n")
    ours = (BATCH, launcher, DRUM)

    def on_signal(signum, frame):
        stop_group(pgid, ours=ours)
        print(f"[{label}] {signal.Signals(signum).name}: stopped yade-batch and its jobs; "
              f"run 'make {label}' again to resume (finished runs are kept)", file=out, flush=True)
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
            msg = format_progress(track(), t0, jobs, done0, label)
            if msg != last:
                print(msg, file=out, flush=True)
                last = msg
        orphans = [p for p in group_members(pgid) if _ours(p, ours)]
        if orphans:                          # yade-batch was killed: its running jobs finish their runs
            print(f"[{label}] yade-batch ended (status {rc}) with {len(orphans)} job process(es) still running; "
                  f"waiting for them", file=out, flush=True)
            while [p for p in group_members(pgid) if _ours(p, ours)]:
                time.sleep(min(poll_s, 0.5))
        print(format_progress(track(), t0, jobs, done0, label), file=out, flush=True)
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        die_with_parent(0)
        try:
            os.unlink(pgid_file)
        except OSError:
            pass
    return rc
