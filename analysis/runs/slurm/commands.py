"""The SLURM clients this package talks to, and pure parsers of what they print.

``sbatch --parsable`` submits; ``squeue`` lists queued and running tasks; ``scontrol show job`` knows the
ended jobs slurmctld still holds (MinJobAge); ``sacct`` knows the rest when the cluster keeps accounting
(with accounting_storage/none it answers "accounting storage is disabled" and is skipped). Each parser takes
the client's text and returns states, so it is tested without a cluster (tests/analysis/runs/test_slurm.py).
"""
from __future__ import annotations

import shutil
import subprocess

from analysis.errors import InputError
from analysis.stats.intervals import contiguous_ranges

# SLURM job states of a task that is still queued or running; of those, the ones in which it is running
LIVE = ("PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "REQUEUED", "RESIZING", "SUSPENDED", "REQUEUE_HOLD",
        "REQUEUE_FED", "STAGE_OUT", "SIGNALING")
RUNNING = ("RUNNING", "COMPLETING", "CONFIGURING")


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


def client(cmd: list[str], what: str, check: bool = True) -> subprocess.CompletedProcess:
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
    r = client(["sbatch", "--parsable", *args], what)
    job = r.stdout.strip().split(";", 1)[0]
    if not job.isdigit():
        raise InputError(f"{what}: sbatch gave no job id (output {r.stdout.strip()!r})")
    return job


# ------------------------------------------------------------------------------ parsers (pure)
def parse_squeue(text: str, job_ids: set[str]) -> dict[tuple[str, int | None], str]:
    """``squeue -h -r -o '%F|%K|%T|%i'`` -> {(job id, array task id or None): state} of ``job_ids``."""
    out = {}
    for ln in text.splitlines():
        parts = ln.strip().split("|")
        if len(parts) < 3 or parts[0] not in job_ids:
            continue
        tasks = expand_spec(parts[1]) if parts[1] not in ("N/A", "") else [None]
        for t in tasks:
            out[(parts[0], t)] = parts[2]
    return out


def parse_scontrol(text: str) -> dict[int | None, tuple[str, str]]:
    """``scontrol show job -o JOB`` -> {array task id or None: (state, exit code)}."""
    out: dict[int | None, tuple[str, str]] = {}
    for ln in text.splitlines():
        f = dict(kv.split("=", 1) for kv in ln.split() if "=" in kv)
        if "JobState" not in f:
            continue
        tasks = expand_spec(f["ArrayTaskId"]) if "ArrayTaskId" in f else [None]
        for t in tasks:
            out[t] = (f["JobState"], f.get("ExitCode", ""))
    return out


def parse_sacct(text: str, job_id: str) -> dict[int | None, tuple[str, str]]:
    """``sacct -n -P -X -j JOB -o JobID,State,ExitCode`` -> {array task id or None: (state, exit code)}."""
    out: dict[int | None, tuple[str, str]] = {}
    for ln in text.splitlines():
        parts = ln.strip().split("|")
        if len(parts) == 3 and parts[0].split("_")[0] == job_id:
            tail = parts[0].split("_", 1)[1] if "_" in parts[0] else None
            tasks = expand_spec(tail.strip("[]")) if tail else [None]
            for t in tasks:
                out[t] = (parts[1].split()[0], parts[2])
    return out


# ------------------------------------------------------------------------------ asking the cluster
def queued(job_ids: set[str]) -> dict[tuple[str, int | None], str]:
    """squeue: {(job id, array task id or None): state} of the live jobs among ``job_ids``."""
    if not job_ids:
        return {}
    r = client(["squeue", "--me", "-h", "-r", "-o", "%F|%K|%T|%i"], "squeue")
    return parse_squeue(r.stdout, job_ids)


def ended(job_id: str) -> dict[int | None, tuple[str, str]]:
    """{array task id or None: (state, exit code)} of a job that left squeue: ``scontrol show job`` while
    slurmctld still holds it, else ``sacct`` when accounting is on; {} when neither knows it."""
    r = client(["scontrol", "show", "job", "-o", job_id], "scontrol", check=False)
    if r.returncode == 0:
        out = parse_scontrol(r.stdout)
        if out:
            return out
    if shutil.which("sacct"):
        r = client(["sacct", "-n", "-P", "-X", "-j", job_id, "-o", "JobID,State,ExitCode"], "sacct", check=False)
        if r.returncode == 0 and "disabled" not in r.stderr.lower():
            return parse_sacct(r.stdout, job_id)
    return {}
