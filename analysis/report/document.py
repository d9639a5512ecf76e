"""The study report of one preset: this project's YADE results, beside the paper's when the study has one.

``write_report(study, preset)`` writes ``<study>/report/<preset>/report.md`` with its PNG figures, a copy of the
collected table (``results.csv``) and the analysis it renders (``analysis.json``: analysis.results.preset_analysis,
computed once) in the same folder. It is written with whatever finished runs exist (a partial report says so); the
response surface is skipped, with a sentence, when too few runs remain for the quadratic model. The sections are
pure functions of that analysis, of the study's own data (study.toml: the target angle, the factors, the paper's
best and removed runs) and of the figures drawn (analysis.report.design_sections, followup_sections); the figures
are drawn by analysis.report.document_figures; nothing here fits, calibrates or diagnoses.
Angles in degrees; coded factors x1..xk; physical values SI. No YADE.
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.report.design_sections import (section_answers, section_header, section_surface,
                                             section_table2)
from analysis.report.document_figures import draw_figures
from analysis.report.followup_sections import (section_calibration, section_confirmation, section_diagnosis,
                                               section_figures, section_inside_runs, section_provenance,
                                               section_sequential)
from analysis.report.run_inspection import inspect_run
from analysis.results import inspection
from analysis.results import runs_table as results
from analysis.results.preset_analysis import DIAG_MC, analyse_preset, inspection_runs, write_analysis
from analysis.study import run_files
from analysis.study.definition import Study, load_study


def render(a: dict, study: Study, figures_made: dict[str, str], out: str | Path) -> str:
    """``report.md`` from the analysis record ``a`` (analysis.results.preset_analysis), the study and the names of
    the figures in the report folder ``out``; computes nothing."""
    out = Path(out)
    md = (section_header(a, study) + section_answers(a, study) + section_table2(a, study) + section_surface(a, study)
          + section_calibration(a, study) + section_confirmation(a) + section_sequential(a, study)
          + section_diagnosis(a) + section_figures(a, study, figures_made, out) + section_inside_runs(a, figures_made)
          + section_provenance(a))
    return "\n".join(md)


def refresh_inspections(study: Study, preset: str, df: pd.DataFrame, out: Path) -> list[int]:
    """Draw the inspection (analysis.report.run_inspection) of each run that carries frames and has none of its
    present frames yet; the runs redone."""
    done = []
    for run, run_dir, folder in inspection_runs(study, preset, df, out):
        if not inspection.is_current(run_dir, folder):
            inspect_run(run_dir, folder)
            done.append(run)
    return done


def write_report(study_dir: str | Path | Study, preset: str, out_dir: str | Path | None = None,
                 n_starts: int = 100, with_figures: bool = True,
                 runs: results.PresetRuns | None = None, n_mc: int = DIAG_MC) -> Path:
    """Write ``report.md`` (+ PNGs, results.csv, analysis.json, diagnosis*.json) for ``preset``; returns its path.
    ``runs``: the preset's folders already read (analysis.results.runs_table.collect_preset), else read here;
    ``n_starts``, ``n_mc``: the calibration's random starts and each diagnosis's Monte-Carlo draws."""
    study = study_dir if isinstance(study_dir, Study) else load_study(study_dir)
    runs = runs if runs is not None else results.collect_preset(study, preset)
    out = Path(out_dir) if out_dir else study.directory / "report" / preset
    out.mkdir(parents=True, exist_ok=True)
    results.write_results(runs.design, out / "results.csv")
    if with_figures:
        refresh_inspections(study, preset, runs.design, out)
    pa = analyse_preset(runs, out, n_starts, n_mc)
    write_analysis(pa, out)
    made = draw_figures(pa, study, out) if with_figures else {}
    if "diagnosis" not in pa.diagnoses:
        (out / "residuals_before_after.png").unlink(missing_ok=True)   # from an earlier report of another run set
    if (out / "estimators.png").exists() and pa.record["inspection"] is not None:
        made["estimators"] = "estimators.png"
    path = out / "report.md"
    run_files.write_text_atomic(str(path), render(pa.record, study, made, out))
    return path
