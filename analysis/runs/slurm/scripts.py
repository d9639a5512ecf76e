"""The two sbatch scripts of a submission, filled from the readable templates ``templates/slurm_array.sbatch``
and ``templates/slurm_collect.sbatch`` (string.Template), and the names they carry.

Each array task runs one line of the job table through the safe launcher (yade_scripts/yade_job.py), so a
run, its folder, its seed and its summary are the same as on the local path. The collect job runs
``python3 -m analysis ccd --collect-only`` (or the verb's own collect), the same code as the end of the
local run. Partition and account: ``--partition``/``--account`` or SLURM_PARTITION / SLURM_ACCOUNT; omitted
when unset (the cluster's defaults).
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path
from string import Template

from analysis.errors import InputError
from analysis.paths import DRUM, LAUNCHER, ROOT
from analysis.runs.slurm.commands import array_spec
from analysis.runs.slurm.resources import COLLECT_MEM, COLLECT_TIME, resources
from analysis.study.request import Request

TEMPLATES = Path(__file__).resolve().parent / "templates"
NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+(,[A-Za-z0-9_.-]+)*$")     # partition list / account name


def render(name: str, **values) -> str:
    """Fill ``templates/<name>`` (string.Template; a missing value is an error)."""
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


def build_scripts(req: Request, rows: list[dict], pending: list[int], threads: int,
                  runs_opt: list[int] | None, partition: str | None, account: str | None,
                  name: str = "jobs", collect_args: str | None = None, verb: str = "ccd",
                  launcher: str | os.PathLike = LAUNCHER) -> dict:
    """The array and collect scripts (text) and what they need: {'array', 'collect', 'lines', 'table', ...}.

    ``rows``: job-table rows (any run ids; a task's log is ``logs/<description>.log``); ``pending``: the run
    ids to submit. ``name``: "jobs" for the CCD (slurm/jobs.table, array.sbatch, collect.sbatch), else the
    files are slurm/<name>.table, <name>-array.sbatch, <name>-collect.sbatch. ``collect_args``: the collect
    job's ``python3 -m analysis`` arguments (default: the CCD's collect, :func:`ccd_collect_args`); ``launcher``:
    what each task runs (the safe launcher; a test gives a stand-in job)."""
    study, study_dir, preset = req.study, req.study_dir, req.preset.name
    runs_dir = os.path.abspath(os.path.join(study_dir, "runs", preset))
    slurm_dir = os.path.join(runs_dir, "slurm")
    stem = "" if name == "jobs" else f"{name}-"
    table = os.path.join(slurm_dir, f"{name}.table")
    logs = os.path.join(runs_dir, "logs")
    line_of = {int(r["run"]): i + 2 for i, r in enumerate(rows)}      # header is line 1
    res = resources(study, req.preset, [float(r["shear_modulus"]) for r in rows if int(r["run"]) in pending]
                    or [float(r["shear_modulus"]) for r in rows], threads)
    common = dict(title=f"study {study.name}, preset {preset} ({os.path.abspath(study_dir)})",
                  job_name=_job_name(study, preset), workdir=os.getcwd(), logs=logs, table=table,
                  root=str(ROOT), python=sys.executable, threads=threads,
                  extra=_extra(partition, account), preset=preset, verb=verb)
    cases = "\n".join(f"  {line_of[int(r['run'])]}) RUN={r['description']} ;;" for r in rows)
    array = render("slurm_array.sbatch", **common, array=array_spec([line_of[r] for r in pending]) or "none",
                   mem=res.mem, time_limit=res.time_limit, time_why=res.time_why, mem_why=res.mem_why,
                   cases=cases, launcher=str(launcher), drum=str(DRUM))
    collect_script = os.path.join(slurm_dir, f"{stem}collect.sbatch")
    collect = render("slurm_collect.sbatch", **common,
                     collect_args=collect_args or ccd_collect_args(study_dir, preset, runs_opt, threads),
                     collect_mem=COLLECT_MEM, collect_time=COLLECT_TIME, collect_script=collect_script)
    return {"array": array, "collect": collect, "lines": {r: line_of[r] for r in pending}, "table": table,
            "slurm_dir": slurm_dir, "logs": logs, "resources": res, "line_of": line_of,
            "array_script": os.path.join(slurm_dir, f"{stem}array.sbatch"), "collect_script": collect_script}
