"""analysis.report.document and the collect/report CLI verbs, on fake run folders holding the paper's Table 2.

With Table 2's EDEM angles posing as YADE results and run 21 marked failed, the report's fitted
surface must be the paper module's refit of Table 2 (run 21 excluded), and the comparison columns
must show zero difference; partial sets must give a partial report, never a crash.
"""
import json
import math

import numpy as np
import pandas as pd
import pytest

from analysis.stats import paper
from analysis.cli.main import main
from analysis.report.document import write_report
from analysis.results import preset_analysis
from analysis.results.surface_fit import fit_surface
from analysis.results.runs_table import collect
from analysis.stats.diagnosis import run_diagnosis
from analysis.study import run_files
from analysis.study.definition import load_study
from tests.synthetic.fake_runs import PRESET, STUDY, T2, make_study, table2_runs, write_fake_run

FACTORS = ["x1", "x2", "x3", "x4", "x5"]
PRINTED = paper.printed_surface(load_study(STUDY))      # the paper's Eq. 13, study.toml [paper.surface]


def refit(table):
    """The paper's procedure on its own table, its removed run 21 left out."""
    return paper.compare(table, PRINTED, (21,)).refit
PNG = b"\x89PNG\r\n\x1a\n"
QUICK = 200     # Monte-Carlo draws of the diagnoses in a report whose test reads no diagnosis (the default: 4000)


@pytest.fixture(scope="module")
def full_study(tmp_path_factory):
    d = make_study(tmp_path_factory.mktemp("full"))
    table2_runs(d)                                   # the paper's * runs inconsistent, run 21 failed
    return d


def test_fit_on_collected_table2_is_the_papers_refit(full_study):
    df = collect(full_study, PRESET)
    s = fit_surface(df, FACTORS, paper_removed=(21,))
    ref = refit(T2)                    # the paper's procedure on its own table, run 21 removed
    assert s.fit is not None and list(s.excluded) == [21] and "failed" in s.excluded[21]
    assert s.fit.n == 27 and set(s.fit.terms) == set(ref.terms)
    # the design codes the axial points at the exact orthogonal alpha 1.60717, Table 2 prints 1.607:
    # equal to the printed 3rd decimal, and exactly equal on Table 2 coded like the design
    for term, v in ref.terms.items():
        assert s.fit.terms[term] == pytest.approx(v, abs=paper.PRINT_TOL), term
    exact = T2.copy()
    exact[FACTORS] = df[FACTORS].to_numpy()
    ref_exact = refit(exact)
    for term, v in ref_exact.terms.items():
        assert s.fit.terms[term] == pytest.approx(v, abs=1e-9), term
    assert s.fit.r2 == pytest.approx(ref_exact.r2) and s.fit.lack_of_fit_p == pytest.approx(ref_exact.lack_of_fit_p)
    assert abs(df.x3[df.run == 21].iloc[0] + 1.607) < 5e-4


def test_full_report_sections_and_numbers(full_study):
    path = write_report(full_study, PRESET, n_starts=8, n_mc=QUICK)
    assert path == full_study / "report" / PRESET / "report.md"
    md = path.read_text()
    for head in ("## The paper's questions", "## Table 2 reproduced", "### Inconsistent runs",
                 "## Response surface fitted to the YADE results", "### Significant factors",
                 "## Calibrated parameter sets", "## Confirmation runs", "## Figures", "## Provenance"):
        assert head in md, head
    assert "**complete: 28 of 28 runs**" in md and "partial" not in md.split("\n")[2]
    # Table 2 row: YADE and EDEM columns hold the same values, difference 0; YADE sigma uses 52.6
    row1 = next(line for line in md.splitlines() if line.startswith("| 1* |"))
    assert row1.count("46.24 ± 0.99") == 2 and row1.rstrip().endswith("| +0.00 |")
    assert f"| {(52.6 - 46.24) / 52.6 * 100:.2f} |" in row1 and "| 12.03 |" in row1
    # the paper's * runs are inconsistent (run 21 failed) here too, with the flags
    assert "1, 2, 5, 6, 9, 10, 14, 21 (8 of 8;" in md
    assert "bed slips on the wall" in md
    # surface: excluded run 21 named, refit intercept 54.118 beside Eq. 13's 54.731, the claimed 0.915
    assert "Excluded here: run 21: failed" in md
    assert "Phi_YADE = 54.118" in md and "Phi_DEM = 54.731" in md and "claimed 0.915" in md
    assert "this agrees with the paper's conclusion" in md
    assert "No confirmation run has been done yet" in md
    assert "- run 21: failed: failure: blow-up" in md
    assert "| wall time, total | " in md and "2023.02a" in md
    figs = ["parity_yade_edem.png", "pareto_full_quadratic.png", "contour.png", "cross_sections_best_worst.png",
            "timeseries_all_runs.png"]
    for f in figs:
        p = path.parent / f
        assert p.read_bytes()[:8] == PNG and f"]({f})" in md, f
    back = pd.read_csv(path.parent / "results.csv")
    assert np.allclose(back.phi, T2.phi)


def test_confirmation_run_against_target_and_surface(tmp_path):
    d = make_study(tmp_path)
    table2_runs(d)
    centre = {"shear_modulus": 6e6, "restitution": 0.5, "static_friction": 0.5, "rolling_friction": 0.125,
              "interface_energy": 0.06}
    write_fake_run(d, 0, 53.0, 1.2, folder="confirm01", params=centre)
    md = write_report(d, PRESET, n_starts=4, with_figures=False, n_mc=QUICK).read_text()
    row = next(line for line in md.splitlines() if line.startswith("| confirm01 |"))
    b0 = refit(T2).terms["Intercept"]     # at the centre the surface predicts its intercept
    assert "53.00 ± 1.20" in row and "+0.40" in row and f"{b0:.2f} [" in row and "| yes |" in row
    assert "No confirmation run has been done yet" not in md


def test_partial_report_skips_the_fit(tmp_path):
    d = make_study(tmp_path)
    table2_runs(d, skip=range(11, 29))
    md = write_report(d, PRESET, n_starts=4, n_mc=QUICK).read_text()
    assert "**partial: 10 of 28 runs** (missing: 11-28)" in md
    assert "The response surface is not fitted: 10 usable runs" in md and "needs at least 22 runs" in md
    assert "Not available: no response surface was fitted." in md
    assert "- run 11: missing: not run (no run folder)" in md
    assert (d / "report" / PRESET / "timeseries_all_runs.png").read_bytes()[:8] == PNG


def test_no_runs_and_corrupted_summary(tmp_path):
    d = make_study(tmp_path)
    md = write_report(d, PRESET, out_dir=tmp_path / "r0", n_starts=4, n_mc=QUICK).read_text()
    assert "**partial: 0 of 28 runs** (missing: 1-28)" in md and "No finished run yet." in md
    write_fake_run(d, 5, 40.03, 1.13)
    p = d / "runs" / PRESET / "run05" / "summary.json"
    p.write_text(p.read_text().replace('"steps": 40005', '"steps": 40006'))
    md = write_report(d, PRESET, out_dir=tmp_path / "r1", n_starts=4, with_figures=False, n_mc=QUICK).read_text()
    assert "partial: 0 of 28 runs" in md and "- run 5: missing: summary.json incomplete, corrupted or altered" in md


def test_cli_collect_and_report(tmp_path, capsys):
    d = make_study(tmp_path)
    table2_runs(d, skip=range(3, 29))
    assert main(["collect", "--study", str(d), "--preset", PRESET]) == 0
    out = d / "results" / PRESET / "results.csv"
    df = pd.read_csv(out)
    assert list(df.status[:3]) == ["inconsistent", "inconsistent", "missing"] and len(df) == 28
    assert "ok 0, inconsistent 2, failed 0, missing 26" in capsys.readouterr().out
    assert main(["report", "--study", str(d), "--preset", PRESET, "--no-figures", "--starts", "2"]) == 0
    assert "partial: 2 of 28 runs" in capsys.readouterr().out
    assert main(["collect", "--study", str(tmp_path / "nope"), "--preset", PRESET]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "no such study file" in err and "\n" not in err
    assert main(["report", "--study", str(d), "--preset", "nosuch"]) == 2
    assert "no preset 'nosuch'" in capsys.readouterr().err


def _diag_line(md: str, label: str) -> list[str]:
    line = next(x for x in md.splitlines() if x.startswith(f"| {label}"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_diagnosis_section_on_table2_runs_matches_the_papers_own_search(full_study):
    """YADE runs = Table 2 with run 21 failed: the YADE row must equal the 'run 21 excluded' row."""
    write_report(full_study, PRESET, n_starts=4, with_figures=False)
    out = full_study / "report" / PRESET
    md = (out / "report.md").read_text()
    assert "## Residual diagnosis" in md
    mine = _diag_line(md, "YADE (this project")
    t2_excl = _diag_line(md, "paper's Table 2, run 21 excluded")
    t2_all = _diag_line(md, "paper's Table 2 (EDEM), all runs")
    assert mine[1:] == t2_excl[1:] and mine[1] == "27"
    assert t2_all[1] == "28" and t2_all[2] == "outlier (run 21)"    # run 21 found when it is kept
    rep = json.loads((out / "diagnosis.json").read_text())
    assert rep["n_runs"] == 27 and rep["effect"]["kind"] == "none"
    assert rep["baseline"]["rmse"] == pytest.approx(float(t2_excl[4].split("->")[0]), abs=0.006)


def test_diagnosis_finds_drift_in_the_order_runs_finished(tmp_path):
    """A drift over the finishing order (summary dates, shuffled against run ids) is named run_order."""
    d = make_study(tmp_path)
    design = collect(d, PRESET)[["run"] + FACTORS].copy()      # all missing, but coded levels are there
    rng = np.random.default_rng(3)
    order = rng.permutation(28) + 1                             # finishing position of each run
    phi = PRINTED.predict(design) + 10.0 * ((order - 1) / 27 - 0.5) + rng.normal(0, 0.3, 28)
    for run, o, v in zip(design.run, order, phi):
        write_fake_run(d, int(run), float(v), 1.0, date=f"2026-12-13T{o // 60 + 5:02d}:{o % 60:02d}:00+0000")
    write_report(d, PRESET, n_starts=4, with_figures=True)
    out = d / "report" / PRESET
    rep = json.loads((out / "diagnosis.json").read_text())
    assert rep["effect"]["kind"] == "run_order" and rep["n_runs"] == 28
    assert rep["augmented"]["loo_rmse"] < rep["baseline"]["loo_rmse"] / 2
    md = (out / "report.md").read_text()
    assert _diag_line(md, "YADE (this project")[2].startswith("run_order")
    assert (out / "residuals_before_after.png").read_bytes()[:8] == PNG
    assert "](residuals_before_after.png)" in md


def test_partial_report_says_the_diagnosis_waits(tmp_path):
    d = make_study(tmp_path)
    table2_runs(d, skip=range(13, 29))
    stale = d / "report" / PRESET / "diagnosis.json"
    stale.parent.mkdir(parents=True)
    stale.write_text("{}")                                       # left by a report of a fuller run set
    md = write_report(d, PRESET, n_starts=4, with_figures=False, n_mc=QUICK).read_text()
    assert "The YADE runs are not diagnosed yet: 12 usable runs, the search needs at least 23" in md
    assert not (d / "report" / PRESET / "diagnosis.json").exists()


def test_diagnosis_on_a_design_that_cannot_yet_separate_the_terms(tmp_path):
    """23 runs (22-26 missing, as the paper CCD stood once) pass the run-count floor but leave the quadratic
    rank-deficient: the report says so in the section instead of failing."""
    d = make_study(tmp_path)
    table2_runs(d, skip=range(22, 27), failed=())
    md = write_report(d, PRESET, n_starts=4, with_figures=False, n_mc=QUICK).read_text()
    assert "The YADE runs are not diagnosed yet: " in md and "rank" in md
    assert not (d / "report" / PRESET / "diagnosis.json").exists()


def test_the_papers_diagnosis_is_computed_once_and_handed_out_as_copies():
    """The diagnosis of the paper's table is the same for every report of a study: one computation per table,
    removed runs and draw count, each caller its own copy; another table is another computation."""
    t2 = T2[["run"] + FACTORS + ["phi"]].copy()
    direct = run_diagnosis(t2, "phi", (21,), 0.05, QUICK, preset_analysis.DIAG_SEED, where="table2.csv")[0]
    text = lambda rep: json.dumps(run_files.json_safe(rep), sort_keys=True)      # noqa: E731
    first = preset_analysis.paper_diagnosis(t2, (21,), QUICK)
    assert text(first) == text(direct)
    first["effect"]["kind"] = "changed by its caller"
    hits = preset_analysis._paper_diagnosis.cache_info().hits
    again = preset_analysis.paper_diagnosis(t2.copy(), [21], QUICK)
    assert preset_analysis._paper_diagnosis.cache_info().hits == hits + 1 and text(again) == text(direct)
    other = t2.assign(phi=t2.phi + np.where(t2.run == 3, 0.5, 0.0))
    assert text(preset_analysis.paper_diagnosis(other, (21,), QUICK)) != text(direct)
    assert preset_analysis._paper_diagnosis.cache_info().hits == hits + 1


@pytest.fixture(scope="module")
def run21_inconsistent(tmp_path_factory):
    """Table 2 as YADE runs with run 21 *inconsistent* (collapsed, as YADE's own run 21), not failed."""
    d = make_study(tmp_path_factory.mktemp("r21"))
    table2_runs(d, failed=())
    return d


def test_run21_inconsistent_is_left_out_as_the_paper_did_and_the_kept_fit_is_shown(run21_inconsistent):
    df = collect(run21_inconsistent, PRESET)
    assert df.loc[df.run == 21, "status"].iloc[0] == "inconsistent"
    s = fit_surface(df, FACTORS, paper_removed=(21,))
    ref = refit(T2)                              # the paper's procedure without run 21
    assert list(s.excluded) == [21] and "removed its run 21" in s.excluded[21]
    assert s.fit.n == 27 and set(s.fit.terms) == set(ref.terms)
    # with run 21 put back the quadratic fits worse: Table 2 all runs, RMSE 4.05 vs 1.55 without (diagnose)
    assert s.kept is not None and s.kept.n == 28 and s.kept.rmse > 2 * s.fit.rmse
    # the other * runs (inconsistent too) stay in, as in the paper
    assert all(r not in s.excluded for r in (1, 2, 5, 6, 9, 10, 14))
    # a run 21 that is consistent here stays in the fit
    ok = df.copy()
    ok.loc[ok.run == 21, "status"] = "ok"
    assert fit_surface(ok, FACTORS, paper_removed=(21,)).excluded == {} and fit_surface(ok, FACTORS, paper_removed=(21,)).kept is None


def test_run21_inconsistent_report_diagnoses_fitted_and_all_runs(run21_inconsistent):
    write_report(run21_inconsistent, PRESET, n_starts=4, with_figures=False)
    out = run21_inconsistent / "report" / PRESET
    md = (out / "report.md").read_text()
    assert "run 21: inconsistent here, and the paper removed" in md
    assert "| YADE fit with run 21 kept" in md
    fitted = _diag_line(md, "YADE (this project")
    every = _diag_line(md, "YADE, all runs (run 21 kept)")
    assert fitted[1:] == _diag_line(md, "paper's Table 2, run 21 excluded")[1:]
    assert every[1:] == _diag_line(md, "paper's Table 2 (EDEM), all runs")[1:] and every[2] == "outlier (run 21)"
    rep = json.loads((out / "diagnosis_all_runs.json").read_text())
    assert rep["n_runs"] == 28 and rep["effect"]["runs"] == [21]
    assert json.loads((out / "diagnosis.json").read_text())["n_runs"] == 27


def test_all_runs_diagnosis_is_removed_when_no_run_is_left_out(full_study):
    """Run 21 failed (not inconsistent): nothing is left out beyond the failed run, so no all-runs record."""
    out = full_study / "report" / PRESET
    out.mkdir(parents=True, exist_ok=True)
    (out / "diagnosis_all_runs.json").write_text("{}")        # left by a report where run 21 was inconsistent
    write_report(full_study, PRESET, n_starts=4, with_figures=False, n_mc=QUICK)
    assert not (out / "diagnosis_all_runs.json").exists()
    assert "YADE, all runs" not in (out / "report.md").read_text()


def test_report_files_do_not_move_with_the_last_bit(tmp_path):
    """What another CPU changes is the last bit of the floats; the report's JSON, Markdown and figures must not
    change with it (else make ccd on another CPU rewrites the committed report). Two copies of Table 2 posing as
    YADE runs, each angle moved off EDEM's by a fixed pattern (so the YADE-EDEM residuals are not exactly 0, a
    degenerate case no run gives); in the second copy every angle is nudged 4 ulp more (relative ~1e-15). The
    two reports: the same bytes, file by file (the Markdown without its own folder's path)."""
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    a, b = make_study(tmp_path / "a"), make_study(tmp_path / "b")
    for r in T2.itertuples():
        status = "failed" if r.run == 21 else ("inconsistent" if r.inconsistent else "ok")
        flags = ["bed slips on the wall: wall-layer rotation 0.31 of the drum's"] if status == "inconsistent" else []
        phi = float(r.phi) + 1.3 * math.sin(1.7 * r.run)
        write_fake_run(a, r.run, phi, r.phi_sd, status, flags)
        for _ in range(4):
            phi = float(np.nextafter(phi, np.inf))
        write_fake_run(b, r.run, phi, r.phi_sd, status, flags)
    pa, pb = write_report(a, PRESET, n_starts=8, n_mc=QUICK), write_report(b, PRESET, n_starts=8, n_mc=QUICK)
    files = sorted(p.name for p in pa.parent.iterdir() if p.suffix in (".json", ".md", ".png"))
    assert "diagnosis.json" in files and "contour.png" in files and "report.md" in files
    differ = [n for n in files if n != "report.md" and (pa.parent / n).read_bytes() != (pb.parent / n).read_bytes()]
    assert differ == []
    strip = lambda p: p.read_text().replace(str(p.parents[3]), "STUDY")      # noqa: E731
    assert strip(pa) == strip(pb)


def test_the_sequential_calibration_is_rendered_from_its_record(tmp_path):
    """report.md shows make calibrate's record (calibration.json beside it) as it is: the rounds, the proposals'
    parameters, a failed run, the confirmed sets; without a record, no such section."""
    d = make_study(tmp_path)
    table2_runs(d)
    path = write_report(d, PRESET, n_starts=8, with_figures=False, n_mc=QUICK)
    assert "## Sequential calibration" not in path.read_text()
    std = {"target": 52.6, "tol": 0.5, "se_max": 0.4, "wall_min": 0.8, "p_min": 0.95}
    prop = {"name": "calib01", "x": [0, 0, 0.6, -0.8, 0], "slot": 0, "why": "new point on the predicted target set",
            "pred": 52.6, "pred_sd": 1.1, "wall_pred": 0.95, "p_turning": 0.96,
            "params": {"static_friction": 0.68, "rolling_friction": 0.0646}}
    rec = {"stopped": "budget", "target_deg": 52.6, "standard": std, "free": ["x3", "x4"], "new_evaluations": 2,
           "slots": [{}, {}, {}],
           "confirmed": [{"slot": 2, "params": {"static_friction": 0.8, "rolling_friction": 0.055}, "mean_deg": 52.71,
                          "se_deg": 0.33, "wall_ratio": 0.97, "calls": 3, "runs": ["a/calib02", "a/calib05"]}],
           "rounds": [{"round": 1, "propose_s": 0.4,
                       "surrogate": {"angle": {"n_runs": 24, "length_scales": {"x3": 2.1}, "white_sd": 0.04},
                                     "wall": {"n_runs": 35, "length_scales": {"x3": 0.9}}},
                       "proposals": [prop, {**prop, "name": "calib02"}],
                       "outcome": [{"name": "calib01", "angle": 53.28, "se": 0.63, "wall": 0.97, "flags": []},
                                   {"name": "calib02", "angle": None, "se": None, "wall": None,
                                    "flags": ["failed: no valid summary"]}]}]}
    (path.parent / "calibration.json").write_text(json.dumps(rec))
    md = write_report(d, PRESET, n_starts=8, with_figures=False, n_mc=QUICK).read_text()
    sec = md.split("## Sequential calibration", 1)[1].split("\n## ", 1)[0]
    assert "Stopped: **budget** after 2 new run(s) in 1 round(s)" in sec
    assert "### Confirmed sets: 1 of 3" in sec and "| 2 | 0.8 | 0.055 | 52.71 | 0.33 | +0.11 | 0.97 | 3 |" in sec
    assert "| 1 | calib01 | 1 | 0.68 | 0.0646 |" in sec and "53.28 +- 0.63, wall 0.97" in sec
    assert "| failed: no valid summary |" in sec and "failed: failed" not in sec


def test_report_is_rendered_from_its_analysis_alone(full_study):
    """report.md is a function of the analysis record (plain data: it survives a JSON round trip), the study and
    the figures drawn; analysis.json beside it holds that record."""
    from analysis.report.document import render
    from analysis.results.preset_analysis import analyse_preset
    from analysis.results.runs_table import collect_preset
    path = write_report(full_study, PRESET, n_starts=4, with_figures=False, n_mc=QUICK)
    out = path.parent
    rec = json.loads(json.dumps(analyse_preset(collect_preset(full_study, PRESET), out, 4, QUICK).record))
    assert render(rec, load_study(full_study), {}, out) == path.read_text()
    saved = json.loads((out / "analysis.json").read_text())
    assert saved["n_design"] == 28 and saved["surface"]["fit"]["n"] == 27 and saved["paper"]["best_runs"] == [16, 20, 25]
