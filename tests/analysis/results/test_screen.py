"""The loop screen (analysis.results.screen, analysis.runs.screen) on fake runs with a known winner.

The baseline misses EDEM by +3 deg on every run consistent in both codes, by +10 at run 16 and +9 at run 22;
EDEM's * runs are flagged in it too and stand below EDEM (run 14 by 12 deg, the removed run 21 by 20).
Candidate ``paper_eq7_wall05`` (the winner) removes the level and most of the two misses; ``paper_lever``
changes nothing that matters (+0.2 everywhere). Expected numbers are worked out here by hand.
"""
import json
import math
import shutil

import pandas as pd
import pytest

from analysis.cli.main import main
from analysis.errors import InputError
from analysis.report import screen_report
from analysis.results import screen as sc
from analysis.runs import screen as runs_screen
from tests.synthetic.fake_runs import T2, make_study, write_fake_run

BASE, WIN, FLAT = "paper_eq7", "paper_eq7_wall05", "paper_lever"
POINTS = [16, 22, 23, 24, 27, 14]      # misses 16, 22; x4 ends 23, 24; centre 27; the worst slipping bed 14
SD = 0.9                               # fake runs: SE = SD / 3
WIN_CHANGE = {16: -8.0, 22: -7.0, 23: -3.0, 24: -3.0, 27: -3.0, 14: +6.0}


def baseline_residual(run: int, edem_flag: int) -> float:
    if edem_flag:
        return {14: -12.0, 21: -20.0}.get(run, -5.0)
    return {16: 10.0, 22: 9.0}.get(run, 3.0)


def write(study, preset, runs, change=lambda r: 0.0):
    for r in T2.itertuples():
        if r.run not in runs:
            continue
        phi = r.phi + baseline_residual(r.run, r.inconsistent) + change(r.run)
        flagged = bool(r.inconsistent)
        write_fake_run(study, r.run, phi, SD, "inconsistent" if flagged else "ok",
                       ["bed slips on the wall"] if flagged else [], preset=preset)


@pytest.fixture()
def study(tmp_path):
    d = make_study(tmp_path, template=True)
    write(d, BASE, set(T2["run"]))
    return d


def test_points_come_from_the_baselines_residual(study):
    df = sc.residual_frame(study, [BASE], flow=False)
    rules = {"worst": 2, "pair_factor": "x4", "centre": True, "slipping": 1}
    got = sc.select_points(df, BASE, [f"x{i}" for i in range(1, 6)], rules, removed=[21])
    assert [p["run"] for p in got] == POINTS
    # without the paper's removed run set aside, its -20 deg makes it the slipping bed chosen
    got = sc.select_points(df, BASE, [f"x{i}" for i in range(1, 6)], rules)
    assert got[-1]["run"] == 21


def test_the_known_winner_ranks_first_with_the_worked_out_numbers(study):
    write(study, WIN, POINTS, lambda r: WIN_CHANGE[r])
    write(study, FLAT, POINTS, lambda r: 0.2)
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, tuple(POINTS)), sc.Candidate(FLAT, tuple(POINTS))], 1.0)
    assert rec["ranking"] == [WIN, FLAT] and rec["pending"] == []
    win, flat = rec["candidates"]
    se = math.hypot(SD / 3, SD / 3)
    assert [q["change"] for q in win["per_point"]] == pytest.approx([WIN_CHANGE[r] for r in POINTS])
    assert all(q["change_se"] == pytest.approx(se) for q in win["per_point"])
    # the level from the five points whose bed turns in both (14 slips in both): (-8 - 7 - 3 - 3 - 3) / 5
    assert win["level"]["runs"] == [16, 22, 23, 24, 27] and win["regime_changes"] == []
    assert win["level"]["mean"] == pytest.approx(-4.8) and win["level"]["se"] == pytest.approx(se / math.sqrt(5))
    # at the consistent points (14 is flagged): before sqrt((100+81+3*9)/5), after sqrt((4+4)/5)
    assert win["points_rmse"]["runs"] == [16, 22, 23, 24, 27]
    assert win["points_rmse"]["before"] == pytest.approx(math.sqrt(208 / 5))
    assert win["points_rmse"]["after"] == pytest.approx(math.sqrt(8 / 5))
    # the full design's 20 consistent runs: 18 at +3, 16 at +10, 22 at +9; the winner leaves 16 and 22 at +2,
    # its measured 23, 24, 27 at 0 and the 15 unmeasured at 3 + level (-4.8) = -1.8
    p = win["predicted"]
    assert len(p["runs"]) == 20
    assert p["rmse_now"] == pytest.approx(math.sqrt((18 * 9 + 100 + 81) / 20))
    assert p["rmse"] == pytest.approx(math.sqrt((8 + 15 * 1.8 ** 2) / 20))
    assert 0 < p["rmse_se"] < 0.5
    assert flat["predicted"]["rmse"] == pytest.approx(math.sqrt((18 * 3.2 ** 2 + 10.2 ** 2 + 9.2 ** 2) / 20))
    r = rec["recommendation"]
    assert r["preset"] == WIN and r["full_design"] and r["gain_deg"] == pytest.approx(p["rmse_now"] - p["rmse"])
    # cost: the fake summaries' wall times (60 + run s, one thread)
    assert win["cost_core_h"] == pytest.approx(sum(60 + r for r in POINTS) / 3600)
    assert win["cost_over_baseline"] == pytest.approx(1.0)


def test_a_flat_candidate_alone_gets_no_full_design(study):
    write(study, FLAT, POINTS, lambda r: 0.2)
    rec = sc.screen(study, BASE, [sc.Candidate(FLAT, tuple(POINTS))], 1.0)
    assert rec["recommendation"]["preset"] == FLAT and not rec["recommendation"]["full_design"]
    assert rec["recommendation"]["gain_deg"] < 0


def test_a_candidates_uncertainty_does_not_depend_on_the_other_candidates(study):
    """The SEs of one candidate's predictions are the same alone, after another candidate, and before one that
    screened more points (a shared stream of redraws would shift them)."""
    write(study, WIN, POINTS, lambda r: WIN_CHANGE[r])
    write(study, FLAT, POINTS, lambda r: 0.2)
    win, flat = sc.Candidate(WIN, tuple(POINTS)), sc.Candidate(FLAT, tuple(POINTS))
    pages = [sc.screen(study, BASE, c, 1.0) for c in ([win], [flat, win], [win, flat])]
    got = [next(r for r in p["candidates"] if r["preset"] == WIN) for p in pages]
    for key in ("predicted", "predicted_all"):
        assert len({g[key]["rmse_se"] for g in got}) == 1 and got[0][key]["rmse_se"] > 0
    assert got[0]["predicted"]["rmse_se"] != next(r for r in pages[1]["candidates"]
                                                  if r["preset"] == FLAT)["predicted"]["rmse_se"]


def test_a_candidate_missing_a_point_is_pending_not_ranked(study):
    write(study, WIN, POINTS[:-1], lambda r: WIN_CHANGE[r])
    write(study, FLAT, POINTS, lambda r: 0.2)
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, tuple(POINTS)), sc.Candidate(FLAT, tuple(POINTS))], 1.0)
    assert rec["pending"] == [WIN] and rec["ranking"] == [FLAT]
    assert rec["candidates"][0]["pending"] == [14]


def test_run_screen_simulates_only_the_candidates_points_and_writes_the_page(study, monkeypatch, capsys):
    calls = []

    def fake_ccd(study_dir, preset, jobs, threads, runs, report, out):
        calls.append((preset, list(runs), report))
        write(study, preset, runs, (lambda r: WIN_CHANGE.get(r, -3.0)) if preset == WIN else (lambda r: 0.2))
        return 0

    monkeypatch.setattr(runs_screen, "run_ccd", fake_ccd)
    rc = runs_screen.run_screen(str(study), [WIN, f"{FLAT}@27,16"], jobs=1)
    assert rc == 0
    assert calls == [(WIN, POINTS, False), (FLAT, [27, 16], False)]
    rec = json.loads((study / "report" / "model_loop" / "screen" / "screen.json").read_text())
    assert rec["ranking"][0] == WIN and [p["run"] for p in rec["points"]] == POINTS
    md = (study / "report" / "model_loop" / "screen" / "screen.md").read_text()
    assert f"| `{WIN}` |" in md and "run the full design" in md
    assert (study / "report" / "model_loop" / "screen" / "screen.png").stat().st_size > 1000


def test_bad_requests_are_one_line_errors(study, capsys):
    with pytest.raises(InputError, match="no finished run 16"):
        sc.screen(study, "paper", [sc.Candidate(WIN, (16,))], 1.0)
    with pytest.raises(InputError, match="cannot also be a candidate"):
        sc.screen(study, BASE, [sc.Candidate(BASE, (16,))], 1.0)
    with pytest.raises(InputError, match="runs after @"):
        sc.parse_candidate("x@16,a", [1])
    for argv, msg in ((["--candidate", "nope"], "no preset 'nope'"),
                      (["--candidate", f"{WIN}@99"], "run 99 is not a run of the design")):
        assert main(["loop", "screen", "--study", str(study), "--no-run", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], err


def test_the_acerola_screen_rules_pick_the_issues_points():
    """The committed [screen] rules on the committed paper_eq7 runs choose the decisive runs: the worst
    misses 16 and 22, the mu_r pair 23/24, the centre 27 and a slipping bed at mu_s 0.2."""
    base, why, _, _ = runs_screen.plan("studies/acerola_ccd", ["paper_eq7_wall05"])
    runs = [p["run"] for p in why]
    assert base == "paper_eq7" and runs[:5] == [16, 22, 23, 24, 27]
    design = pd.read_csv("studies/acerola_ccd/table2.csv")
    assert float(design.set_index("run").at[runs[5], "x3"]) == -1.0      # mu_s 0.2


def test_a_bed_the_candidate_moves_out_of_the_slip_sets_no_level(study):
    """Run 14 slips in the baseline (37 deg) and turns with the candidate (+16 deg): the level, and so the
    prediction at the unmeasured runs, comes from the turning beds alone, and 14 is named a regime change."""
    change = {16: +2.0, 22: -2.0, 23: +1.0, 24: 0.0, 27: +1.0, 14: +16.0}
    for r in T2.itertuples():
        if r.run in POINTS:
            phi = r.phi + baseline_residual(r.run, r.inconsistent) + change[r.run]
            write_fake_run(study, r.run, phi, SD, "ok", [], preset=WIN)    # every bed turns
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, tuple(POINTS))], 1.0)
    win = rec["candidates"][0]
    assert win["regime_changes"] == [14] and win["level"]["runs"] == [16, 22, 23, 24, 27]
    assert win["level"]["mean"] == pytest.approx(0.4)                        # (2 - 2 + 1 + 0 + 1) / 5, not 3.0
    # 16 at 12, 22 at 7, 23 at 4, 24 at 3, 27 at 4, the 15 unmeasured at 3 + 0.4
    want = math.sqrt((144 + 49 + 16 + 9 + 16 + 15 * 3.4 ** 2) / 20)
    assert win["predicted"]["rmse"] == pytest.approx(want)
    page = screen_report.markdown(rec, "make screen")
    assert "run 14 from slipping at" in page and "to turning at" in page


def test_a_bed_made_to_turn_joins_the_consistent_runs_and_the_all_run_rmse_counts_slipping_beds(study):
    """The baseline also slips at run 13, where EDEM's bed is consistent (-8 deg). The candidate changes nothing
    at the turning beds (level 0), makes 13 turn (-0.5), 14 turn (-1) and 10 turn (0). Consistent runs: the
    baseline's 19, plus 13 with the candidate. All runs: 27 (not the removed 21); the slipping beds 1, 2, 5, 6, 9
    it did not run keep their -5. Numbers by hand."""
    t2 = T2.set_index("run")
    shutil.rmtree(study / "runs" / BASE / "run13")
    write_fake_run(study, 13, t2.at[13, "phi"] - 8.0, SD, "inconsistent", ["bed slips on the wall"], preset=BASE)
    pts = [16, 22, 23, 24, 27, 14, 13, 10]
    after = {14: -1.0, 13: -0.5, 10: 0.0}
    for r in pts:
        res = after.get(r, baseline_residual(r, int(t2.at[r, "inconsistent"])))
        write_fake_run(study, r, t2.at[r, "phi"] + res, SD, "ok", [], preset=WIN)
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, tuple(pts))], 1.0, removed=[21])
    win = rec["candidates"][0]
    assert win["level"]["mean"] == pytest.approx(0.0) and win["regime_changes"] == [14, 13, 10]
    p, a = win["predicted"], win["predicted_all"]
    assert p["joined"] == [13] and p["left"] == [] and len(p["runs"]) == 20
    assert p["rmse_now"] == pytest.approx(math.sqrt((17 * 9 + 100 + 81) / 19))
    assert p["rmse"] == pytest.approx(math.sqrt((17 * 9 + 100 + 81 + 0.25) / 20))
    assert len(a["runs"]) == 27 and 21 not in a["runs"] and a["unmeasured_slipping"] == [1, 2, 5, 6, 9]
    assert a["rmse_now"] == pytest.approx(math.sqrt((6 * 25 + 144 + 64 + 181 + 17 * 9) / 27))
    assert a["rmse"] == pytest.approx(math.sqrt((5 * 25 + 1 + 0.25 + 181 + 17 * 9) / 27))
    # the consistent-run gain (0.10) misses 0.5; the all-run gain (0.93) reaches it: a full design, on 'all'
    r = sc.screen(study, BASE, [sc.Candidate(WIN, tuple(pts))], 0.5, removed=[21])["recommendation"]
    assert r["full_design"] and r["on"] == "all" and r["gain_all_deg"] == pytest.approx(a["rmse_now"] - a["rmse"])
    assert not rec["recommendation"]["full_design"] and rec["recommendation"]["on"] is None
    # the regime: the baseline agrees with the paper's * on 27 of 28 (13 slips, EDEM's turns); the candidate
    # mends 13 and loses 14 and 10 (the paper's beds slip there): 26, one lost, which the rule allows
    g = win["regime"]
    assert (g["baseline"]["agree"], g["predicted"]["agree"], g["predicted"]["of"], g["loss"]) == (27, 26, 28, 1)
    assert g["lost"] == [10, 14] and g["gained"] == [13] and g["predicted"]["model_slips_paper_turns"] == []
    assert r["regime_loss"] == 1 and r["regime_reason"] is None and r["held_back"] == []
    page = screen_report.markdown(rec, "make screen")
    assert "| 27 -> **26** / 28 (-1) |" in page
    assert "13 joined" in page and "slipping bed(s) 1, 2, 5, 6, 9" in page and "both gains are below 1" in page


def _all_stars_turn(study, runs):
    """The winner's changes at the usual points, and every * run in ``runs`` made to turn at EDEM's angle."""
    t2 = T2.set_index("run")
    write(study, WIN, [r for r in POINTS if r not in runs], lambda r: WIN_CHANGE[r])
    for r in runs:
        write_fake_run(study, r, t2.at[r, "phi"], SD, "ok", [], preset=WIN)
    return tuple(POINTS) + tuple(r for r in runs if r not in POINTS)


def test_a_candidate_that_loses_regime_agreement_is_held_back_unless_the_study_says_why(study):
    """The baseline's flags are the paper's * runs (28 of 28 agree). The winner gains on both RMSEs, and makes
    the * beds 14, 1, 2 turn (14 among its points, 1 and 2 added): 25 of 28, three lost, more than the one the
    rule allows: no full design, and the page says so. With a reason in the study, the same candidate runs and
    the page carries the reason."""
    pts = _all_stars_turn(study, [14, 1, 2])
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, pts)], 1.0, removed=[21])
    win, r = rec["candidates"][0], rec["recommendation"]
    assert win["regime"]["baseline"]["agree"] == 28 and win["regime"]["predicted"]["agree"] == 25
    assert win["regime"]["lost"] == [1, 2, 14] and win["regime"]["predicted"]["paper_slips_model_turns"] == [1, 2, 14]
    assert win["predicted"]["gain"] >= 1.0                # the RMSE alone would have recommended it
    assert not r["full_design"] and r["regime_loss"] == 3 and [h["preset"] for h in r["held_back"]] == [WIN]
    page = screen_report.markdown(rec, "make screen")
    assert "**no full design**" in page and "loses 3 runs, more than the 1 allowed" in page
    assert "| model turns | 3: 1, 2, 14 |" in page and "| 28 -> **25** / 28 (-3) |" in page
    why = "EDEM's slipping angles are the paper's own measurement error"
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, pts)], 1.0, removed=[21], regime_reasons={WIN: why})
    r = rec["recommendation"]
    assert r["full_design"] and r["regime_reason"] == why and r["held_back"] == []
    assert why in screen_report.markdown(rec, "make screen")
    # a looser rule lets three lost runs pass without a reason
    assert sc.screen(study, BASE, [sc.Candidate(WIN, pts)], 1.0, removed=[21], max_regime_loss=3)[
        "recommendation"]["full_design"]


def test_one_lost_regime_run_is_allowed(study):
    pts = _all_stars_turn(study, [14])
    r = sc.screen(study, BASE, [sc.Candidate(WIN, pts)], 1.0, removed=[21])["recommendation"]
    assert r["full_design"] and (r["regime_baseline"], r["regime_predicted"], r["regime_loss"]) == (28, 27, 1)
    assert r["regime_reason"] is None


def test_the_committed_screen_holds_wall05_back_on_the_regime():
    """On the committed runs, paper_eq7_wall05 gains 2.3 deg on the all-run RMSE but makes the seven * beds at
    mu_s 0.2 turn: predicted regime agreement 27 -> 21 of 28 (run 21, not screened, keeps the baseline's flag),
    so the screen recommends no full design with it."""
    study = "studies/acerola_ccd"
    base, why, cands, _ = runs_screen.plan(study, ["paper_eq7_wall05@16,22,23,24,27,14,13,1,2,5,6,9,10"])
    rec = sc.screen(study, base, cands, 1.0, why, removed=[21])
    g, r = rec["candidates"][0]["regime"], rec["recommendation"]
    assert (g["baseline"]["agree"], g["predicted"]["agree"], g["predicted"]["of"]) == (27, 21, 28)
    assert g["lost"] == [1, 2, 5, 6, 9, 10, 14] and g["gained"] == [13]
    assert rec["candidates"][0]["predicted_all"]["gain"] > 2.0
    assert r["preset"] == "paper_eq7_wall05" and not r["full_design"] and r["regime_loss"] == 6


CORNER = sc.Contrast("e at the corner", (16,), (12,))
OTHER = "paper_eq7_edem_torque"


def test_a_candidate_that_reproduces_a_contrast_of_edems_earns_a_full_design(study):
    """Contrast 16 - 12: EDEM 52.23 - 61.27 = -9.04 (Table 2); the baseline misses 16 by +10 and 12 by +3, so
    -2.04. A candidate 3 deg lower at 16 and 0.2 higher at 12 gives -5.24, EDEM's sign and 58 % of its size
    (half is 4.52): reproduced, and with no RMSE gain that can count (50 deg asked) it alone earns the full
    design. One 2 deg lower at 16 gives -4.24 (47 %): not, unless the study asks only 40 %."""
    write(study, WIN, [16, 12], lambda r: {16: -3.0, 12: 0.2}[r])
    write(study, FLAT, [16, 12, 27], lambda r: {16: -2.0, 12: 0.2, 27: 0.0}[r])
    cands = [sc.Candidate(WIN, (16, 12)), sc.Candidate(FLAT, (16, 12, 27))]
    rec = sc.screen(study, BASE, cands, 50.0, contrasts=[CORNER])
    (k,) = rec["contrasts"]
    se = math.hypot(SD / 3, SD / 3)
    assert k["edem"] == pytest.approx(-9.04) and k["baseline"] == pytest.approx(-2.04)
    assert k["baseline_se"] == pytest.approx(se)
    win, flat = ({c["preset"]: c["contrasts"][0] for c in rec["candidates"]}[p] for p in (WIN, FLAT))
    assert win["value"] == pytest.approx(-5.24) and win["se"] == pytest.approx(se) and win["missing"] == []
    assert win["reproduced"] and flat["value"] == pytest.approx(-4.24) and not flat["reproduced"]
    r = rec["recommendation"]
    assert (r["preset"], r["full_design"], r["on"], r["reproduced"]) == (WIN, True, "contrast", [CORNER.name])
    md = screen_report.markdown(rec, "screen")
    assert "run the full design with it** (it reproduces EDEM's e at the corner;" in md
    assert "| e at the corner | 16; 12 | -9.04 | <= -4.52 | -2.04 +- 0.42 | **-5.24 +- 0.42** (reproduced) |" in md
    write(study, "paper_eq7_jkr", [16, 12], lambda r: {16: +10.0, 12: 0.2}[r])     # +7.76: large, wrong sign
    rec = sc.screen(study, BASE, [sc.Candidate("paper_eq7_jkr", (16, 12))], 50.0, contrasts=[CORNER])
    assert rec["candidates"][0]["contrasts"][0]["value"] == pytest.approx(7.76)
    assert not rec["candidates"][0]["contrasts"][0]["reproduced"] and not rec["recommendation"]["full_design"]
    # ranked first on its RMSE (level -3) without reproducing it (-4.04, 45 %): the recommendation is still WIN's
    write(study, OTHER, [16, 12], lambda r: {16: -4.0, 12: -2.0}[r])
    rec = sc.screen(study, BASE, [sc.Candidate(OTHER, (16, 12)), cands[0]], 50.0, contrasts=[CORNER])
    assert rec["ranking"] == [OTHER, WIN]
    assert (rec["recommendation"]["preset"], rec["recommendation"]["full_design"]) == (WIN, True)
    loose = sc.Contrast(CORNER.name, CORNER.plus, CORNER.minus, 0.4)
    rec = sc.screen(study, BASE, [cands[1]], 50.0, contrasts=[loose])
    assert rec["candidates"][0]["contrasts"][0]["reproduced"] and rec["recommendation"]["full_design"]


def test_a_contrast_the_candidate_did_not_screen_every_run_of_is_not_measured(study):
    """Screened at 16 alone, run 12 of the contrast is missing: no value, nothing reproduced, and the verdict
    says no contrast was reproduced; its run 12 angle from another screen is not borrowed."""
    write(study, WIN, [16, 12], lambda r: -3.0 if r == 16 else 0.2)
    rec = sc.screen(study, BASE, [sc.Candidate(WIN, (16,))], 50.0, contrasts=[CORNER])
    k = rec["candidates"][0]["contrasts"][0]
    assert k["missing"] == [12] and math.isnan(k["value"]) and not k["reproduced"]
    assert not rec["recommendation"]["full_design"] and rec["recommendation"]["on"] is None
    md = screen_report.markdown(rec, "screen")
    assert "not run: 12" in md and "and it reproduces none of the study's contrasts" in md


def test_a_contrast_outside_the_design_is_a_one_line_error_before_anything_runs(study, capsys, monkeypatch):
    toml = study / "study.toml"
    toml.write_text(toml.read_text().replace("plus = [8, 16]", "plus = [8, 99]"))
    calls = []
    monkeypatch.setattr(runs_screen, "run_ccd", lambda *a, **k: calls.append(a) or 0)
    for extra in (["--no-run"], []):
        assert main(["loop", "screen", "--study", str(study), *extra, "--candidate", f"{WIN}@16"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "contrasts 'e at mu_s 0.8, mu_r 0.2': run 99 is not a run of the design" in err[0]
    assert calls == []


def test_the_committed_screen_measures_edems_restitution_effects_from_table_2():
    """EDEM's e effect at mu_s 0.8 from Table 2, (47.19 + 57.67 + 53.92 + 52.23 - 49.63 - 61.11 - 51.22 - 61.27)/4
    = -3.055, and at its corner (57.67 + 52.23 - 61.11 - 61.27)/2 = -6.24; paper_eq7's on its committed runs are
    issue 36's +0.03 and -2.06; paper_eq7_slipdamp, screened at the corner, moves it to +0.24 +- 1.45, the wrong
    sign: not reproduced, and the 8-run effect is not measured (it did not run 3, 7, 11, 15)."""
    study = "studies/acerola_ccd"
    base, why, cands, contrasts = runs_screen.plan(study, ["paper_eq7_slipdamp@4,8,12,16,2,6"])
    rec = sc.screen(study, base, cands, 1.0, why, removed=[21], contrasts=contrasts)
    e8, corner = rec["contrasts"]
    assert e8["edem"] == pytest.approx(-3.055, abs=1e-9) and corner["edem"] == pytest.approx(-6.24, abs=1e-9)
    assert e8["baseline"] == pytest.approx(0.03, abs=0.005) and corner["baseline"] == pytest.approx(-2.06, abs=0.005)
    c8, cc = rec["candidates"][0]["contrasts"]
    assert sorted(c8["missing"]) == [3, 7, 11, 15] and not c8["reproduced"]
    assert cc["value"] == pytest.approx(0.24, abs=0.005) and cc["se"] == pytest.approx(1.45, abs=0.005)
    assert not cc["reproduced"] and rec["recommendation"]["reproduced"] == []
