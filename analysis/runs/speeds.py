"""``make speeds`` -> ``python3 -m analysis speeds``: the calibration's confirmed family at the study's other drum
speeds (what is measured and how: analysis.results.speeds).

Every set of ``report/<base>/calibration.json`` is run at every ``[speeds] presets`` preset, ``[speeds]
replicates`` times, in one yade-batch campaign through the one launcher (analysis.runs.batch_runner: all the
speeds' runs share the cores, set by set, so a stopped campaign has whole sets at every speed), measuring the
``[calibration] measure_time`` window. The table and the campaign's lock are the base preset's
(``runs/<base>/speeds.table``: the family's runs do not run beside a calibration of it); each run's folder and log
are its own preset's (``runs/<preset>/familyKK``, ``logs/familyKK.log``). A finished run is never recomputed.
Then ``report/<base>/speeds.{json,md,png}``. ``no_run``: the report from the runs that exist.
"""
from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path

from analysis.errors import require_counts
from analysis.paths import LAUNCHER
from analysis.report import speeds_report
from analysis.results import speeds
from analysis.runs.batch_runner import folder_states, PipelineLock, run_batch, stop_leftover_jobs
from analysis.runs.request import build_request, start_campaign
from analysis.study import run_files
from analysis.study.definition import load_study, Study
from analysis.study.jobtable import named_run_row
from analysis.study.preflight import preflight


def plan(study: Study, threads: int = 1) -> tuple[list, list[dict], list[tuple[int, str, str]]]:
    """(requests, job rows, (run id, folder, preset) of every run), set by set, then replicate, then speed."""
    study_dir = str(study.directory)
    sec = speeds.speeds_section(study)
    sets = speeds.family_sets(study)
    measure = float(study.calibration.get("measure_time", 0.0)) if study.calibration else 0.0
    reqs = [build_request(study_dir, p) for p in sec["presets"]]
    rows, runs = [], []
    ref = os.path.relpath(study_dir)
    for k, s in ((speeds.set_number(s, i), s) for i, s in enumerate(sets, start=1)):
        for r in range(1, sec["replicates"] + 1):
            for j, req in enumerate(reqs):
                name = speeds.run_name(k, r)
                speeds.check_params(study.directory / "runs" / req.preset.name / name, s["params"])
                row = named_run_row(study, name, speeds.run_id(k, r, j), s["params"], ref, req.preset, threads,
                                    measure)
                row["description"] = f"{req.preset.name}.{name}"      # the batch's log name, unique over speeds
                rows.append(row)
                runs.append((speeds.run_id(k, r, j), str(study.directory / "runs" / req.preset.name / name),
                             req.preset.name))
    return reqs, rows, runs


def _file_logs(base_logs: Path, runs: list[tuple[int, str, str]]) -> None:
    """Move each run's batch log (runs/<base>/logs/<preset>.<name>.log) beside its own preset's runs."""
    for _, folder, preset in runs:
        name = os.path.basename(folder)
        src = base_logs / f"{preset}.{name}.log"
        if src.is_file():
            dst = Path(folder).parent / "logs" / f"{name}.log"
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(src), str(dst))


def write_report(study: Study, command: str) -> Path:
    """report/<base>/speeds.{json,md,png} from the calibration and the runs that exist; the page's path."""
    from analysis.results import next_measurement
    made = time.strftime("%Y-%m-%d %H:%M %Z")
    nxt = {"made": made, **next_measurement.rank(study)}
    rec = {"made": made, **speeds.speeds_record(study), "next": nxt["best"]}
    rep = study.directory / "report" / rec["base"]
    rep.mkdir(parents=True, exist_ok=True)
    run_files.write_text_atomic(str(rep / "measurements.json"), run_files.report_json(nxt))
    run_files.write_text_atomic(str(rep / "measurements.md"),
                                speeds_report.next_markdown(run_files.json_safe(nxt), command) + "\n")
    speeds_report.next_figure(nxt, rep / "measurements.png")
    names = [study.factor(k).name for k in study.calibration.get("free", [])]
    run_files.write_text_atomic(str(rep / "speeds.json"), run_files.report_json(rec))
    run_files.write_text_atomic(str(rep / "speeds.md"), speeds_report.markdown(run_files.json_safe(rec), names,
                                                                                 command) + "\n")
    speeds_report.figure(rec, rep / "speeds.png", names)
    return rep / "speeds.md"


def run_speeds(study_dir: str, jobs: int = 2, threads: int = 1, poll_s: float = 30.0, no_run: bool = False,
               out=None, launcher=LAUNCHER) -> int:
    """Run what is missing (unless ``no_run``), then the report; 0 when every run ended well, 1 otherwise."""
    out = sys.stdout if out is None else out
    require_counts(jobs=jobs, threads=threads)
    study = load_study(study_dir)
    reqs, rows, runs = plan(study, threads)
    base_dir = study.directory / "runs" / study.speeds["base"]
    folders = [(r, f) for r, f, _ in runs]
    todo = [row for row, (_, f) in zip(rows, folders) if not run_files.is_complete(f)]
    print(f"[speeds] {len(runs) // max(1, len(reqs))} run(s) at each of "
          + ", ".join(f"{speeds.speed_of(study, q.preset.name):g} rpm ({q.preset.name})" for q in reqs)
          + f": {len(rows) - len(todo)} finished, {len(todo)} to run" + (" (not run: --no-run)" if no_run else ""),
          file=out, flush=True)
    if todo and not no_run:
        parents = sorted({Path(f).parent for _, f in folders})
        preflight(base_dir, len(todo), int(reqs[0].preset.settings["n_particles"]),
                  also_writes=[study.directory / "report" / study.speeds["base"], *parents])

        def track():
            states = folder_states(folders)
            for s, (_, _, preset) in zip(states, runs):
                s.name = f"{preset}/{s.name}"
            return states
        with PipelineLock(str(base_dir)):
            stop_leftover_jobs(str(base_dir), out, label="speeds")
            for req in reqs:
                start_campaign(req, out, "speeds")
            try:
                run_batch(str(base_dir), "speeds.table", todo, track, min(jobs, len(todo)), threads, poll_s, out,
                          label="speeds", launcher=launcher)
            finally:
                _file_logs(base_dir / "logs", runs)
    failed = []
    for _, folder, preset in runs:
        s = run_files.read_summary(folder)
        if s is None:
            if not no_run:
                failed.append(f"{preset}/{os.path.basename(folder)}")
        elif s.get("status") == "failed":
            failed.append(f"{preset}/{os.path.basename(folder)}")
    for f in failed:
        print(f"[speeds] {f} FAILED or missing: see its logs/ folder", file=out, flush=True)
    page = write_report(study, "make speeds")
    print(f"[speeds] report: {page}", file=out, flush=True)
    return 1 if failed else 0
