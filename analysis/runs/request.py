"""The one builder of a campaign's request: study -> resolved preset -> design -> run ids, once (no YADE).

Every campaign (``make ccd`` local and SLURM, its status and collect, ``make confirm``/``transfer``, ``make
calibrate``, ``loop screen``, the ``jobtable`` verb) starts with :func:`build_request` and passes the
:class:`analysis.study.request.Request` down; none resolves the preset from its name again. A campaign that starts
jobs writes the preset's settings and digest to ``runs/<preset>/preset.json`` first (:func:`start_campaign`), where
the drum reads them.
"""
from __future__ import annotations

import os
import sys

from analysis.stats.design import design_from_study
from analysis.study.definition import load_study
from analysis.study.jobtable import jobtable_rows, read_jobtable, write_jobtable
from analysis.study.request import Request, check_runs, resolve_preset, write_preset_file


def build_request(study_dir: str, preset: str, runs: list[int] | None = None) -> Request:
    """Load and validate the study, resolve ``preset`` (the only resolution of a campaign), make the design and
    check the requested run ids (None or empty: all); InputError, one line, for anything wrong."""
    study = load_study(study_dir)
    resolved = resolve_preset(study, preset)
    design = design_from_study(study)
    return Request(study, resolved, design, check_runs(design, runs), str(study_dir))


def start_campaign(request: Request, out=None, label: str = "ccd") -> str:
    """Write ``runs/<preset>/preset.json`` (the settings the campaign's jobs run with); its path. Says so when the
    file held other settings before (their finished runs are set aside by the stale-run check)."""
    path, before = write_preset_file(request.study_dir, request.preset)
    if before is not None and out is not None:
        print(f"[{label}] preset '{request.preset.name}' changed since the last campaign (digest {before[:12]} -> "
              f"{request.preset.digest[:12]}): {path} rewritten", file=out, flush=True)
    return path


def design_rows(request: Request, threads: int = 1, study_ref: str | None = None) -> list[dict[str, str]]:
    """The job-table rows of the request's design runs, centre points first."""
    d = request.design
    ref = study_ref if study_ref is not None else os.path.relpath(request.study_dir)
    return request.centre_first(jobtable_rows(request.study, d[d["run"].isin(request.runs)], request.preset,
                                              threads=threads, study_ref=ref))


def write_request_jobtable(study_dir: str, out: str, preset: str | None, threads: int = 1) -> None:
    """``python3 -m analysis jobtable``: the study's CCD as a yade-batch parameter table (design order), checked by
    the strict reader the launcher uses, and the preset.json its jobs read."""
    request = build_request(study_dir, preset)
    d = request.design
    rows = jobtable_rows(request.study, d, request.preset, threads=threads,
                         study_ref=os.path.relpath(request.study.directory))
    start_campaign(request)
    write_jobtable(out, rows)
    read_jobtable(out)  # the written table must pass the strict reader
    print(f"wrote {out} ({len(rows)} jobs, preset {preset!r})", file=sys.stderr)
