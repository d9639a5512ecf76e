"""``make ccd SCHEDULER=slurm``: the study's pending runs as one SLURM job array, then a collect job (no YADE).

Submission (:func:`run_slurm`): validate exactly as the local path (analysis.runs.pipeline.check_request) ->
find the runs without a valid finished folder (pipeline.runs_to_compute: damaged or stale runs are moved
aside first) -> write a job table of the requested runs, centre points first, to
``runs/<preset>/slurm/jobs.table`` -> fill the two readable templates ``analysis/runs/templates/
slurm_array.sbatch`` and ``slurm_collect.sbatch`` (string.Template) into ``runs/<preset>/slurm/`` ->
``sbatch --parsable array.sbatch`` with ``--array`` = the table lines of the pending runs only ->
``sbatch --parsable --dependency=afterany:<array job> collect.sbatch``. Each array task runs one line
through the safe launcher (yade_scripts/yade_job.py), so a run, its folder, its seed and its summary are
the same as on the local path. The collect job runs ``python3 -m analysis ccd --collect-only``, i.e.
pipeline.finish_ccd, the same code as the end of the local ``make ccd``. Logs: ``runs/<preset>/logs/``
(``runNN.log`` per run as locally, ``slurm-<job>_<task>.out``, ``collect-<job>.log`` and ``.rc``).
Every submission is appended to ``runs/<preset>/slurm/submissions.jsonl``; a new submission is refused
while one of those jobs is still queued or running.

Resources: ``--cpus-per-task`` = threads; ``--mem`` and ``--time`` from the preset (:func:`resources`),
derived from what was measured here. ``sbatch`` lets the user override any of them without editing
anything: its own environment variables (SBATCH_TIMELIMIT, SBATCH_MEM_PER_NODE, ...) take precedence
over ``#SBATCH`` lines. Partition and account: ``--partition``/``--account`` or SLURM_PARTITION /
SLURM_ACCOUNT; omitted when unset (the cluster's defaults).

Status (:func:`slurm_status`): each run from its folder (done / failed / inconsistent) and, while it is not
done, the state of its array task: squeue for queued and running tasks, then ``scontrol show job`` (ended
jobs SLURM still holds, MinJobAge) and ``sacct`` when the cluster keeps accounting (with
accounting_storage/none sacct answers "accounting storage is disabled" and is skipped).
"""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from string import Template
from typing import Callable

from analysis.paths import DRUM, LAUNCHER, ROOT
from analysis.runs import pipeline
from analysis.runs.batch_runner import PipelineLock, RunState
from analysis.model.contact_params import rayleigh_time
from analysis.stats.design import design_from_study
from analysis.errors import InputError
from analysis.study.jobtable import read_jobtable, write_jobtable
from analysis.study.presets import load_template, preset_settings
from analysis.study.definition import load_study
from analysis.stats.intervals import contiguous_ranges

TEMPLATES = Path(__file__).resolve().parent / "templates"
NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+(,[A-Za-z0-9_.-]+)*$")     # partition list / account name

# ---- measured here (2 cores, Debian 12, YADE 2023.02a, 2026-12-13), the basis of --time and --mem ----
# Slowest paper-preset run so far (run 1: 2572.6 s of wall time for 97 170 steps of 627 clumps, 1 thread,
# three YADE jobs sharing the two cores): 26.5 ms per step. A step costs about the same per clump (contact
# detection and the contact law scale with the clumps); the other measured runs are faster (9-23 ms).
STEP_S_MEASURED = 2572.6 / 97170          # s of wall time per step
CLUMPS_MEASURED = 627
STARTUP_S = 120.0                         # interpreter + YADE import + scene set-up, with margin
TIME_SAFETY = 1.25                        # on top of every phase running to its maximum
TIME_MIN_MINUTES = 5
# Peak resident memory: 334 MB for a paper job (627 clumps, VmHWM), 324 MB for a tiny-preset job (15 clumps,
# ru_maxrss): ~325 MB is the interpreter with YADE loaded, ~0.02 MB per clump (12 spheres and their contacts).
RSS_BASE_MB = 325.0
RSS_PER_CLUMP_MB = 0.02
MEM_FACTOR = 2.0
COLLECT_MEM = "2G"                        # results + report (pandas, statsmodels, matplotlib)
COLLECT_TIME = "0:30:00"
TERMINAL_OK = ("COMPLETED",)
LIVE = ("PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "REQUEUED", "RESIZING", "SUSPENDED", "REQUEUE_HOLD",
        "REQUEUE_FED", "STAGE_OUT", "SIGNALING")


@dataclass
class Resources:
    cpus: int
    mem: str               # sbatch --mem value, e.g. '1024M'
    time_limit: str        # sbatch --time value, [D-]H:MM:SS
    time_why: str
    mem_why: str


def _hms(minutes: int) -> str:
    d, rest = divmod(int(minutes), 24 * 60)
    h, m = divmod(rest, 60)
    return f"{d}-{h:02d}:{m:02d}:00" if d else f"{h}:{m:02d}:00"


def resources(study, preset: str, shear_moduli: list[float], threads: int) -> Resources:
    """--cpus-per-task, --mem and --time of one array task of ``preset`` (the largest over the runs given by
    their shear moduli [Pa]: the stiffest run has the smallest time step, so the most steps)."""
    s = preset_settings(study, preset)
    template = load_template(os.path.join(study.directory, s["template"]))
    r_min = min(sph[3] for sph in template["spheres"])
    nu = float(study.material["poisson_ratio"])
    rho = float(study.material["real_density"])
    dt = s["dt_fraction"] * rayleigh_time(r_min, rho, max(shear_moduli), nu)
    t_max = (s["fill_rounds"] * s["fill_settle_time"] + s["settle_max_time"] + s["spinup_max_time"]
             + s["measure_max_time"])
    steps = t_max / dt
    step_s = STEP_S_MEASURED * s["n_particles"] / CLUMPS_MEASURED
    wall = TIME_SAFETY * steps * step_s + STARTUP_S
    minutes = max(TIME_MIN_MINUTES, 5 * math.ceil(wall / 300.0))
    mem_mb = 256 * math.ceil(MEM_FACTOR * (RSS_BASE_MB + RSS_PER_CLUMP_MB * s["n_particles"]) / 256)
    time_why = (f"every phase at its maximum ({t_max:.3g} s simulated) at the smallest dt ({dt:.3g} s) = "
                f"{steps:.3g} steps x {step_s * 1e3:.3g} ms per step ({s['n_particles']} clumps; slowest measured: "
                f"26.5 ms at 627 clumps, 1 thread) x {TIME_SAFETY} + {STARTUP_S:.0f} s start-up = {wall / 60:.1f} min")
    mem_why = (f"{MEM_FACTOR:g} x ({RSS_BASE_MB:.0f} MB + {RSS_PER_CLUMP_MB} MB x {s['n_particles']} clumps); "
               f"measured peak 334 MB at 627 clumps, 324 MB at 15")
    return Resources(threads, f"{mem_mb}M", _hms(minutes), time_why, mem_why)


def array_spec(lines: list[int]) -> str:
    """[2, 3, 4, 7, 9, 10] -> '2-4,7,9-10' (sbatch --array syntax)."""
    return ",".join(contiguous_ranges(lines))


def expand_spec(spec: str) -> list[int]:
    """'2-4,7' or '2-4%2' (a throttle) -> [2, 3, 4, 7]."""
    out = []
    for part in spec.split("%", 1)[0].split(","):
        if "-" in part:
            a, b = part.split("-", 1)
            out += range(int(a), int(b.split(":", 1)[0]) + 1)
        elif part.strip().isdigit():
            out.append(int(part))
    return out


def render(name: str, **values) -> str:
    """Fill ``analysis/runs/templates/<name>`` (string.Template; a missing value is an error)."""
    return Template((TEMPLATES / name).read_text(encoding="utf-8")).substitute(**values)


def check_name(flag: str, value: str | None) -> str | None:
    """A partition or account name (None/'' -> None); InputError for anything sbatch would not take."""
    if value is None or value == "":
        return None
    if not NAME_RE.match(value):
        raise InputError(f"{flag} {value!r}: not a SLURM name (allowed: letters, digits, _ . - and commas "
                         f"between partitions)")
    return value


def partition_and_account(partition: str | None, account: str | None) -> tuple[str | None, str | None]:
    """--partition / --account, else $SLURM_PARTITION / $SLURM_ACCOUNT, each checked (:func:`check_name`)."""
    return (check_name("--partition", partition if partition is not None else os.environ.get("SLURM_PARTITION")),
            check_name("--account", account if account is not None else os.environ.get("SLURM_ACCOUNT")))


def _job_name(study, preset: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", f"ccd-{study.name}-{preset}")


def _extra(partition: str | None, account: str | None) -> str:
    lines = [f"#SBATCH --partition={partition}\n"] if partition else []
    lines += [f"#SBATCH --account={account}\n"] if account else []
    return "".join(lines)


def ccd_collect_args(study_dir: str, preset: str, runs_opt: list[int] | None, threads: int) -> str:
    """The collect job's ``python3 -m analysis`` arguments after a CCD array: the end of the local make ccd."""
    runs = f" --runs {','.join(str(r) for r in runs_opt)}" if runs_opt else ""
    return f"ccd --study {os.path.abspath(study_dir)} --preset {preset}{runs} --threads {threads} --collect-only"


def build_scripts(study, study_dir: str, preset: str, rows: list[dict], pending: list[int], threads: int,
                  runs_opt: list[int] | None, partition: str | None, account: str | None,
                  name: str = "jobs", collect_args: str | None = None, verb: str = "ccd") -> dict:
    """The array and collect scripts (text) and what they need: {'array', 'collect', 'lines', 'table', ...}.

    ``rows``: job-table rows (any run ids; a task's log is ``logs/<description>.log``); ``pending``: the run
    ids to submit. ``name``: "jobs" for the CCD (slurm/jobs.table, array.sbatch, collect.sbatch), else the
    files are slurm/<name>.table, <name>-array.sbatch, <name>-collect.sbatch. ``collect_args``: the collect
    job's ``python3 -m analysis`` arguments (default: the CCD's collect, :func:`ccd_collect_args`)."""
    runs_dir = os.path.abspath(os.path.join(study_dir, "runs", preset))
    slurm_dir = os.path.join(runs_dir, "slurm")
    stem = "" if name == "jobs" else f"{name}-"
    table = os.path.join(slurm_dir, f"{name}.table")
    logs = os.path.join(runs_dir, "logs")
    line_of = {int(r["run"]): i + 2 for i, r in enumerate(rows)}      # header is line 1
    res = resources(study, preset, [float(r["shear_modulus"]) for r in rows if int(r["run"]) in pending]
                    or [float(r["shear_modulus"]) for r in rows], threads)
    common = dict(title=f"study {study.name}, preset {preset} ({os.path.abspath(study_dir)})",
                  job_name=_job_name(study, preset), workdir=os.getcwd(), logs=logs, table=table,
                  root=str(ROOT), python=sys.executable, threads=threads,
                  extra=_extra(partition, account), preset=preset, verb=verb)
    cases = "\n".join(f"  {line_of[int(r['run'])]}) RUN={r['description']} ;;" for r in rows)
    array = render("slurm_array.sbatch", **common, array=array_spec([line_of[r] for r in pending]) or "none",
                   mem=res.mem, time_limit=res.time_limit, time_why=res.time_why, mem_why=res.mem_why,
                   cases=cases, launcher=str(LAUNCHER), drum=str(DRUM))
    collect_script = os.path.join(slurm_dir, f"{stem}collect.sbatch")
    collect = render("slurm_collect.sbatch", **common,
                     collect_args=collect_args or ccd_collect_args(study_dir, preset, runs_opt, threads),
                     collect_mem=COLLECT_MEM, collect_time=COLLECT_TIME, collect_script=collect_script)
    return {"array": array, "collect": collect, "lines": {r: line_of[r] for r in pending}, "table": table,
            "slurm_dir": slurm_dir, "logs": logs, "resources": res, "line_of": line_of,
            "array_script": os.path.join(slurm_dir, f"{stem}array.sbatch"), "collect_script": collect_script}


# ------------------------------------------------------------------------------ talking to SLURM
def _slurm(cmd: list[str], what: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run a SLURM client command; InputError (one line: its own message) when it fails and ``check``."""
    if shutil.which(cmd[0]) is None:
        raise InputError(f"--scheduler slurm: '{cmd[0]}' not found on PATH (run on a SLURM login node, "
                         f"or use --scheduler local)")
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        raise InputError(f"{what}: '{' '.join(cmd[:2])}' did not answer in 120 s (is slurmctld up?)") from None
    if check and r.returncode != 0:
        msg = " ".join((r.stderr or r.stdout).split()) or f"exit status {r.returncode}"
        raise InputError(f"{what}: {cmd[0]} failed: {msg[:300]}")
    return r


def sbatch(args: list[str], what: str) -> str:
    """``sbatch --parsable ARGS`` -> the job id."""
    r = _slurm(["sbatch", "--parsable", *args], what)
    job = r.stdout.strip().split(";", 1)[0]
    if not job.isdigit():
        raise InputError(f"{what}: sbatch gave no job id (output {r.stdout.strip()!r})")
    return job


def queued(job_ids: set[str]) -> dict[tuple[str, int | None], str]:
    """squeue: {(job id, array task id or None): state} of the live jobs among ``job_ids``."""
    if not job_ids:
        return {}
    r = _slurm(["squeue", "--me", "-h", "-r", "-o", "%F|%K|%T|%i"], "squeue")
    out = {}
    for ln in r.stdout.splitlines():
        parts = ln.strip().split("|")
        if len(parts) < 3 or parts[0] not in job_ids:
            continue
        tasks = expand_spec(parts[1]) if parts[1] not in ("N/A", "") else [None]
        for t in tasks:
            out[(parts[0], t)] = parts[2]
    return out


def ended(job_id: str) -> dict[int | None, tuple[str, str]]:
    """{array task id or None: (state, exit code)} of a job that left squeue: ``scontrol show job`` while
    slurmctld still holds it, else ``sacct`` when accounting is on; {} when neither knows it."""
    out: dict[int | None, tuple[str, str]] = {}
    r = _slurm(["scontrol", "show", "job", "-o", job_id], "scontrol", check=False)
    if r.returncode == 0:
        for ln in r.stdout.splitlines():
            f = dict(kv.split("=", 1) for kv in ln.split() if "=" in kv)
            if "JobState" not in f:
                continue
            tasks = expand_spec(f["ArrayTaskId"]) if "ArrayTaskId" in f else [None]
            for t in tasks:
                out[t] = (f["JobState"], f.get("ExitCode", ""))
        if out:
            return out
    if shutil.which("sacct"):
        r = _slurm(["sacct", "-n", "-P", "-X", "-j", job_id, "-o", "JobID,State,ExitCode"], "sacct", check=False)
        if r.returncode == 0 and "disabled" not in r.stderr.lower():
            for ln in r.stdout.splitlines():
                parts = ln.strip().split("|")
                if len(parts) == 3 and parts[0].split("_")[0] == job_id:
                    tail = parts[0].split("_", 1)[1] if "_" in parts[0] else None
                    tasks = expand_spec(tail.strip("[]")) if tail else [None]
                    for t in tasks:
                        out[t] = (parts[1].split()[0], parts[2])
    return out


def submissions(runs_dir: str) -> list[dict]:
    """The recorded submissions of this study/preset, oldest first."""
    path = os.path.join(runs_dir, "slurm", "submissions.jsonl")
    out = []
    try:
        with open(path, encoding="utf-8") as f:
            for ln in f:
                try:
                    out.append(json.loads(ln))
                except ValueError:
                    continue
    except OSError:
        pass
    return out


def _record(runs_dir: str, entry: dict) -> None:
    with open(os.path.join(runs_dir, "slurm", "submissions.jsonl"), "a", encoding="utf-8") as f:
        f.write(json.dumps(entry, sort_keys=True) + "\n")


def _ids(subs: list[dict]) -> set[str]:
    return {j for s in subs for j in (s.get("array_job"), s.get("collect_job")) if j}


# ------------------------------------------------------------------------------ status
def task_states(runs_dir: str) -> dict[int, tuple[str, str]]:
    """run id -> (SLURM state, 'job_task') of its latest submitted array task."""
    subs = submissions(runs_dir)
    live = queued(_ids(subs))
    out: dict[int, tuple[str, str]] = {}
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
            out[run] = (state, f"{job}_{line}")
    return out


def status_lines(states: list[RunState], runs_dir: str, use_slurm: bool = True) -> tuple[list[str], dict]:
    """One line per run (folder state, and its SLURM task while not done) and the counts."""
    tasks = task_states(runs_dir) if use_slurm else {}
    counts = {"done": 0, "running": 0, "pending": 0, "failed": 0}
    lines = []
    for st in states:
        task = tasks.get(st.run)
        slurm = f"  job {task[1]} {task[0]}" if task else ""
        if st.status == "done":
            kind = st.summary.get("status", "?")
            counts["failed" if kind == "failed" else "done"] += 1
            what = f"done ({kind})" if kind != "failed" else f"FAILED: {st.summary.get('failure')}"
        elif task and task[0] in ("RUNNING", "COMPLETING", "CONFIGURING") or st.status == "running":
            counts["running"] += 1
            what = "running"
            prog = _progress(st.folder)
            if prog:
                what += (f" ({prog.get('phase')}, t = {prog.get('time', 0):.2f} of <= "
                         f"{prog.get('target_time', 0):.2f} s simulated)")
        elif task and task[0] not in LIVE:
            counts["failed"] += 1
            what = f"FAILED (task {task[0]}; no summary; resubmit to compute it)"
        else:
            counts["pending"] += 1
            what = "pending (queued)" if task and task[0] in LIVE else "pending (not submitted)"
        lines.append(f"    {st.name}  {what}{slurm}")
    return lines, counts


def _progress(folder: str) -> dict | None:
    try:
        with open(os.path.join(folder + ".partial", "progress.json"), encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _count_line(counts: dict, total: int, label: str = "ccd") -> str:
    return (f"[{label}] {time.strftime('%H:%M:%S')} runs done {counts['done']}/{total}, running {counts['running']}, "
            f"pending {counts['pending']}, failed {counts['failed']}")


def slurm_status(study_dir: str, preset: str, runs: list[int] | None = None, out=sys.stdout,
                 use_slurm: bool = True) -> int:
    """Print where every run stands (folders, and squeue/scontrol/sacct unless not ``use_slurm``); 0."""
    study = load_study(study_dir)
    preset_settings(study, preset)
    design = design_from_study(study)
    all_runs, _ = pipeline.check_request(study, design, preset, runs, 1, 1, study_dir)
    runs_dir = os.path.join(study_dir, "runs", preset)
    lines, counts = status_lines(pipeline.run_states(study_dir, preset, all_runs), runs_dir, use_slurm)
    subs = submissions(runs_dir) if use_slurm else []
    jobs = ", ".join(f"array {s.get('array_job') or '-'} + collect {s.get('collect_job')}" for s in subs[-3:])
    print(f"[ccd] study {study.name}, preset {preset}: "
          + (f"SLURM submissions {len(subs)}{' (latest: ' + jobs + ')' if subs else ''}" if use_slurm
             else "local run folders"), file=out)
    print(_count_line(counts, len(all_runs)), file=out)
    print("\n".join(lines), file=out, flush=True)
    return 0


def local_status(study_dir: str, preset: str, runs: list[int] | None = None, out=sys.stdout) -> int:
    """The run folders alone (the local scheduler): done / running / pending / failed per run."""
    return slurm_status(study_dir, preset, runs, out, use_slurm=False)


# ------------------------------------------------------------------------------ submit
def run_slurm(study_dir: str, preset: str, threads: int = 1, runs: list[int] | None = None,
              partition: str | None = None, account: str | None = None, dry_run: bool = False,
              wait: bool = False, poll_s: float = 15.0, out=sys.stdout) -> int:
    """Submit the pending runs as an array + the collect job (or print the scripts: ``dry_run``).

    Returns 0 once submitted (``wait``: the collect job's exit status, 0 ok, 1 some run failed)."""
    partition, account = partition_and_account(partition, account)
    if not math.isfinite(poll_s) or poll_s <= 0:
        raise InputError(f"--poll {poll_s!r}: must be a number of seconds > 0")
    study = load_study(study_dir)
    preset_settings(study, preset)
    design = design_from_study(study)
    all_runs, rows = pipeline.check_request(study, design, preset, runs, 1, threads, study_dir)
    pipeline._check_shell_safe("working folder", os.getcwd())
    centre = {int(r) for r in design.loc[(design[[f"x{i + 1}" for i in range(len(study.factors))]] == 0)
                                         .all(axis=1), "run"]}
    rows = sorted(rows, key=lambda r: int(r["run"]) not in centre)     # centre points first, as locally

    def track(verify: bool) -> list[RunState]:
        return pipeline.run_states(study_dir, preset, all_runs, verify=verify)

    def pending_after_set_aside() -> list[int]:
        return pipeline.runs_to_compute(study, study_dir, preset, design, all_runs, out)

    return submit(study, study_dir, preset, rows, track, pending_after_set_aside, threads, partition, account,
                  dry_run, wait, poll_s, out, runs_opt=runs)


def submit(study, study_dir: str, preset: str, rows: list[dict], track: Callable[[bool], list[RunState]],
           to_compute: Callable[[], list[int]], threads: int, partition: str | None, account: str | None,
           dry_run: bool, wait: bool, poll_s: float, out, runs_opt: list[int] | None = None,
           name: str = "jobs", collect_args: str | None = None, verb: str = "ccd") -> int:
    """Submit the job-table ``rows`` whose run ids ``to_compute()`` returns as one array, then the collect job
    (or print the scripts: ``dry_run``), under the preset's lock, refusing while a job of this preset is still
    queued. ``track(verify)``: the states of every run reported on. The runner of ``make ccd``, ``make confirm``
    and ``make transfer`` with SCHEDULER=slurm. 0 once submitted (``wait``: the collect job's exit status)."""
    runs_dir = os.path.join(study_dir, "runs", preset)
    label = verb
    if dry_run:
        pending = [s.run for s in track(True) if s.status != "done"]
        sc = build_scripts(study, study_dir, preset, rows, pending, threads, runs_opt, partition, account,
                           name, collect_args, verb)
        _print_plan(sc, study, preset, len(rows), pending, out, dry=True, label=label)
        return 0
    _slurm(["sbatch", "--version"], "sbatch")
    with PipelineLock(runs_dir):
        subs = submissions(runs_dir)
        live = queued(_ids(subs))
        if live:
            jobs = sorted({j for j, _ in live})
            raise InputError(f"{runs_dir}: SLURM job(s) {', '.join(jobs)} of this study and preset are still queued "
                             f"or running; wait for them (make ccd-status SCHEDULER=slurm) or scancel them first")
        pending = to_compute()
        sc = build_scripts(study, study_dir, preset, rows, pending, threads, runs_opt, partition, account,
                           name, collect_args, verb)
        os.makedirs(sc["slurm_dir"], exist_ok=True)
        os.makedirs(sc["logs"], exist_ok=True)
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
            _record(runs_dir, entry)
            raise InputError(f"{exc} (array job {array_job} was submitted; when it ends, collect with "
                             f"'python3 -m analysis {collect_args or 'ccd ... --collect-only'}')") from None
        entry["collect_job"] = collect_job
        _record(runs_dir, entry)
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
                print("\n".join([_count_line(counts, len(states), label)] + [ln for ln in lines if "running" in ln]),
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
