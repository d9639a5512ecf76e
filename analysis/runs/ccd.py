"""``python3 -m analysis ccd``: one entry for every way of running a study's design, which it hands on:
collect only (pipeline.collect_ccd: what the SLURM collect job runs), the local scheduler (pipeline.run_ccd,
yade-batch), SLURM (slurm.submit.run_slurm), or where each run stands (status.local_status,
slurm.status.slurm_status)."""
from __future__ import annotations

from analysis.errors import InputError
from analysis.runs import pipeline
from analysis.stats.intervals import parse_runs

SCHEDULERS = ("local", "slurm")


def ccd(study_dir: str, preset: str, *, scheduler: str = "local", jobs: int = 2, threads: int = 1,
        runs: str | None = None, poll_s: float = 15.0, report: bool = True, status: bool = False,
        collect_only: bool = False, dry_run: bool = False, partition: str | None = None,
        account: str | None = None, wait: bool = False) -> int:
    """Check that the options go together (one line for any that do not), then run, submit, collect or show
    the status as they ask, for the runs ``runs`` names ('1,5,27', '9,13-26'; None: all); the exit status of
    what ran."""
    if scheduler not in SCHEDULERS:
        raise InputError(f"--scheduler {scheduler!r}: unknown scheduler (allowed: {', '.join(SCHEDULERS)})")
    slurm_only = [f for f, on in (("--dry-run", dry_run), ("--partition", partition is not None),
                                  ("--account", account is not None), ("--wait", wait)) if on]
    if slurm_only and scheduler != "slurm":
        raise InputError(f"{slurm_only[0]}: only with --scheduler slurm (the scheduler is {scheduler!r})")
    if collect_only and (status or dry_run or wait):
        raise InputError("--collect-only: not with --status, --dry-run or --wait")
    runs = parse_runs(runs, flag="--runs") if runs else None
    if collect_only:
        return pipeline.collect_ccd(study_dir, preset, runs=runs, threads=threads, report=report)
    if scheduler == "slurm":
        if status:
            from analysis.runs.slurm.status import slurm_status
            return slurm_status(study_dir, preset, runs=runs)
        from analysis.runs.slurm.submit import run_slurm
        return run_slurm(study_dir, preset, threads=threads, runs=runs, partition=partition, account=account,
                         dry_run=dry_run, wait=wait, poll_s=poll_s)
    if status:
        from analysis.runs.status import local_status
        return local_status(study_dir, preset, runs=runs)
    return pipeline.run_ccd(study_dir, preset, jobs=jobs, threads=threads, poll_s=poll_s, runs=runs, report=report)
