"""The cross-check table (analysis.crosscheck.table): flags, pair effects, comparisons; points without a run
are blank and marked, never filled in."""
import json
import math

import numpy as np
import pandas as pd
import pytest

from analysis.crosscheck import table
from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.stats.design import design_from_study
from analysis.study.definition import load_study

STUDY = ROOT / "studies" / "acerola_ccd"


def test_short_flags():
    assert table.short_flags("inconsistent", "bed slips on the wall: wall-layer rotation 0.30 of the drum's") == "slip"
    assert table.short_flags("inconsistent", "bed not settled at t=1.00 s; no steady state within 2.5 s") == \
        "unsettled,unsteady"
    assert table.short_flags("failed", "") == "failed"
    assert table.short_flags("ok", "") == ""


def test_pair_effects_and_comparisons_on_known_numbers():
    df = pd.DataFrame({"run": [23, 24, 27], "edem": [47.5, 64.0, 53.6], "code": [49.5, 54.6, math.nan]})
    e = table.pair_effects(df, 23, 24, ["edem", "code"])
    assert e["edem"] == pytest.approx(16.5) and e["code"] == pytest.approx(5.1)
    c = table.comparisons(df, "edem", "code")
    assert c["n"] == 2 and c["runs"] == [23, 24]
    assert c["mean"] == pytest.approx((2.0 - 9.4) / 2)
    assert c["rmse"] == pytest.approx(math.sqrt((2.0 ** 2 + 9.4 ** 2) / 2))


def test_a_point_never_run_in_liggghts_is_pending_not_a_number():
    study = load_study(ROOT / "studies" / "acerola_ccd")
    df = table.build_table(study, points=(1,))
    r = df.iloc[0]
    assert r["edem"] == pytest.approx(46.24)                     # Table 2, run 1
    assert not np.isfinite(r["liggghts_cdt"]) and r["liggghts_cdt_flags"] == "pending"
    assert "| 1 |" in table.markdown(df, study)


def test_a_failed_point_is_marked_failed_in_the_cost_table_not_nan():
    """A LIGGGHTS point that ran but gave no angle (run 4's incomplete fill, committed as failed): its cost row
    says so and prints no 'nan'."""
    study = load_study(ROOT / "studies" / "acerola_ccd")
    df = table.build_table(study, points=(4,))
    r = df.iloc[0]
    assert r["liggghts_cdt_flags"] == "failed" and not np.isfinite(r["liggghts_cdt"])
    md = table.markdown(df, study)
    cost = md.split("## LIGGGHTS points: bed and cost", 1)[1]
    row = next(ln for ln in cost.splitlines() if ln.startswith("| 4 | LIGGGHTS cdt |"))
    assert "(failed: no angle)" in row and "nan" not in row


def _summary(run, date, wall, end_s, steps, **extra):
    return {"run": run, "date": date, "wall_time_s": wall, "phases": {"end_s": end_s}, "steps": steps, **extra}


def test_side_by_side_pairs_only_runs_that_ran_at_the_same_time():
    """A YADE run 12:05-12:30 (1500 s, 3.3 simulated s, 66000 steps) and a LIGGGHTS point 12:15-12:20 (300 s,
    4.0 s, 174000 steps) of the same design point: ratios by hand 1500 / 300 = 5, (1500 / 3.3) / (300 / 4) =
    6.06, (1500 / 66000) / (300 / 174000) = 13.18. An hour apart, another point, or only 90 % covered: no pair."""
    yade = _summary(26, "2026-12-16T12:30:00+0000", 1500.0, 3.3, 66000, preset="paper_eq7")
    lig = _summary(26, "2026-12-16T12:20:00+0000", 300.0, 4.0, 174000, nice=10)
    p = table.side_by_side(yade, lig)
    assert p["overlap"] == pytest.approx(1.0) and p["ratio_per_run"] == pytest.approx(5.0)
    assert p["ratio_per_simulated_s"] == pytest.approx((1500 / 3.3) / (300 / 4.0))
    assert p["ratio_per_step"] == pytest.approx((1500 / 66000) / (300 / 174000))
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T11:20:00+0000")) is None
    assert table.side_by_side(yade, dict(lig, run=25)) is None
    # LIGGGHTS 12:02-12:07: 2 of its 5 minutes inside the YADE run (from 12:05); 12:04:30-12:09:30: 270 s of 300
    # (90 %, below the 95 % rule); 12:04:45-12:09:45: 285 of 300 (95 %), a pair
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T12:07:00+0000")) is None
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T12:09:30+0000")) is None
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T12:09:45+0000"))["overlap"] == pytest.approx(285 / 300)
    lines = table.side_by_side_lines([p])
    assert any(ln.startswith("| 26 | paper_eq7 | 1500 (3.30, 66000) | 300 (4.00, 174000) | 5.00 | 6.06 | 13.18 | 10 | 100 % |")
               for ln in lines)
    assert table.side_by_side_lines([]) == []


def test_the_table_takes_every_finished_liggghts_point():
    """The study's [crosscheck] points first, in their order, then run 26 (a finished LIGGGHTS folder, not one of
    them), once each."""
    study = load_study(STUDY)
    pts = table.points_with_results(study)
    points = tuple(study.crosscheck["points"])
    assert pts[:len(points)] == points and len(set(pts)) == len(pts)
    assert 26 not in points and 26 in pts[len(points):]


def test_roles_name_axial_points_by_their_factor():
    study = load_study(STUDY)
    assert table.role({"x1": 0, "x2": 0, "x3": 0, "x4": 0, "x5": 1.607}, study) == "gamma axial high"
    assert table.role({"x1": -1.607, "x2": 0, "x3": 0, "x4": 0, "x5": 0}, study) == "G axial low"
    assert table.role({"x1": 0, "x2": 0, "x3": 0, "x4": 1.607, "x5": 0}, study) == "mu_r axial high"
    assert table.role({"x1": 0, "x2": 0, "x3": 0, "x4": 0, "x5": 0}, study) == "centre"
    assert table.role({"x1": -1, "x2": -1, "x3": -1, "x4": 1, "x5": -1}, study) == "factorial: mu_s 0.2 (*), high mu_r"
    assert table.role({"x1": -1, "x2": -1, "x3": 1, "x4": -1, "x5": 1}, study) == "factorial"


def _study_with(tmp_path, *replacements):
    """A copy of the acerola study (its table2.csv beside it) with lines of study.toml replaced: (old, new), ..."""
    text = (STUDY / "study.toml").read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    (tmp_path / "study.toml").write_text(text)
    (tmp_path / "table2.csv").write_text((STUDY / "table2.csv").read_text())
    return load_study(tmp_path)


def test_a_factorial_points_notes_are_the_studys(tmp_path):
    """The notes come from [crosscheck] factorial_notes: other words at another level change the role."""
    study = _study_with(tmp_path, ('{factor = "x4", level = 1, note = "high mu_r"}',
                                   '{factor = "x1", level = 1, note = "stiff"}'))
    assert table.role({"x1": 1, "x2": -1, "x3": -1, "x4": 1, "x5": -1}, study) == "factorial: mu_s 0.2 (*), stiff"
    assert table.role({"x1": -1, "x2": -1, "x3": 1, "x4": 1, "x5": -1}, study) == "factorial"


def test_pair_labels_and_centres_come_from_the_design():
    """A pair's label names the one factor its runs differ in at Table 3's printed axial levels (rolling friction
    0.004 and 0.246, static friction 0.018 and 0.982), not the design's exact values (0.00446, 0.0178); the centre
    runs are those at coded 0 in every factor (the CCD's last two, 27 and 28)."""
    study = load_study(STUDY)
    design = design_from_study(study).set_index("run")
    assert table.pair_label(study, design, 23, 24) == "mu_r 0.004 -> 0.246 (runs 23 -> 24)"
    assert table.pair_label(study, design, 21, 22) == "mu_s 0.018 -> 0.982 (runs 21 -> 22)"
    assert table.centre_runs(design, study) == [27, 28]
    with pytest.raises(InputError, match=r"axial pair 1 -> 2 differs in 2 factors, not one"):
        table.pair_label(study, design, 1, 2)       # Table 2's runs 1 and 2 differ in x1 and x5
    with pytest.raises(InputError, match="no such design run"):
        table.pair_label(study, design, 23, 99)


def test_a_pair_of_the_study_that_is_not_one_factors_is_refused_before_any_file(tmp_path):
    study = _study_with(tmp_path, ("{low = 21, high = 22}", "{low = 21, high = 24}"))
    with pytest.raises(InputError, match=r"axial pair 21 -> 24 differs in 2 factors") as e:
        table.write_table(study, points=(21, 24), out_dir=str(tmp_path / "out"))
    assert "\n" not in str(e.value) and not (tmp_path / "out").exists()


def test_the_yade_columns_are_the_studys(tmp_path):
    """[crosscheck.yade] chooses the YADE presets and their labels: one preset, relabelled, is one column (its
    study folder has no runs: pending)."""
    study = _study_with(tmp_path, ('common = ["paper", "paper_eq7"]', "common = []"),
                        ('paper = "YADE own law (paper)"', 'paper_eq7 = "Eq. 7"'),
                        ('paper_object_rolling = "YADE object rolling, every 10 (paper_object_rolling)"\n', ""),
                        ('paper_eq7 = "YADE Eq. 7 every step (paper_eq7)"\n', ""))
    df = table.build_table(study, points=(27,))
    assert table.code_columns(df, study)[:2] == [("edem", "EDEM (Table 2)"), ("paper_eq7", "Eq. 7")]
    assert "paper" not in df and "paper_object_rolling" not in df and df.iloc[0]["paper_eq7_flags"] == "pending"
    md = table.markdown(df, study)
    head = next(ln for ln in md.splitlines() if ln.startswith("| run | point |"))
    assert "| Eq. 7 |" in head and "YADE own law" not in head
    assert "RMSE against EDEM on the same" not in md          # no common presets: no same-points line


def test_every_published_liggghts_point_has_one_sample_every_sample_interval():
    """A dump its process wrote after it was told to stop, taken as the next segment's sample, leaves a gap of
    the samples it skipped (never a first one: the driver stops a segment only once it has gone past the last
    sample read). No published point has such a gap; the interval is the one its input names (the preset's)."""
    folders = sorted((STUDY / "crosscheck" / "liggghts_cdt").glob("run*/summary.json"))
    assert len(folders) >= 10
    for summary in folders:
        s = json.loads(summary.read_text())
        if s["status"] == "failed":           # run 4's second fill lost particles: no samples
            continue
        interval = s["input"]["sample_steps"] * s["dt"]
        assert interval == pytest.approx(s["preset_settings"]["sample_interval"], rel=1e-3)
        t = np.loadtxt(summary.parent / "timeseries.csv", delimiter=",", skiprows=1, usecols=0)
        assert len(t) > 50 and np.allclose(np.diff(t), interval, rtol=1e-3), summary.parent
