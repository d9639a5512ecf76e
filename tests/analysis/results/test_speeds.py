"""make speeds' record and page (analysis.results.speeds, analysis.report.speeds_report) on a study copy with a
given calibration record and run folders of known angles: the spread per speed, the speed that tells the sets
apart, pending and failed runs, and a missing or empty calibration."""
import json
import math

import pytest

from analysis.errors import InputError
from analysis.report import speeds_report
from analysis.results import speeds
from analysis.study import run_files
from analysis.study.definition import load_study
from tests.synthetic.fake_calibration import CENTRE, FAMILY, set_speeds_replicates, write_family
from tests.synthetic.fake_runs import fake_summary, make_study

PRESETS = ["paper_eq7_10rpm", "paper_eq7_40rpm"]

def _run(d, preset, k, phi, se, wall=0.95, status="ok", r=1):
    params = {**CENTRE, **FAMILY[k - 1]}
    s = fake_summary(speeds.run_id(k, r, PRESETS.index(preset)), params, phi, None if se is None else 3 * se, status, preset=preset)
    s["wall_rotation_ratio"] = wall
    out = d / "runs" / preset / speeds.run_name(k, r)
    out.mkdir(parents=True)
    run_files.write_summary(str(out), s)


@pytest.fixture
def study(tmp_path):
    d = make_study(tmp_path, template=True)
    write_family(d)
    set_speeds_replicates(d, 1)
    return d


def test_the_speed_with_the_largest_spread_between_the_sets_is_named(study):
    for k, phi in enumerate((50.0, 51.0, 53.0), start=1):
        _run(study, "paper_eq7_10rpm", k, phi, 0.5)
    for k, phi in enumerate((54.0, 54.5, 54.2), start=1):
        _run(study, "paper_eq7_40rpm", k, phi, 0.3)
    rec = speeds.speeds_record(load_study(study))
    assert [s["rpm"] for s in rec["by_speed"]] == [10.0, 25.0, 40.0]
    ten, base, forty = rec["by_speed"]
    assert base["source"] == "calibration" and base["points"][1]["mean_deg"] == pytest.approx(52.6)
    assert ten["spread"]["spread_deg"] == pytest.approx(3.0)
    assert ten["spread"]["se_deg"] == pytest.approx(math.hypot(0.5, 0.5))
    assert (ten["spread"]["high_set"], ten["spread"]["low_set"]) == (3, 1)
    assert forty["spread"]["spread_deg"] == pytest.approx(0.5)
    best = rec["most_telling"]
    assert best["rpm"] == 10.0 and best["z"] == pytest.approx(3.0 / math.hypot(0.5, 0.5))
    assert rec["runs_planned"] == 6 and rec["runs_ended"] == 6
    page = speeds_report.markdown(run_files.json_safe(rec), ["static_friction", "rolling_friction"], "make speeds")
    assert "The sets' angles differ most at 10 rpm" in page and "set 3 stands 3.00 +- 0.71 deg above set 1" in page
    assert "| 2 | 0.67 | 0.054 |" in page
    png = speeds_report.figure(rec, study / "speeds.png", ["static_friction", "rolling_friction"])
    assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_pending_and_failed_runs_leave_that_speed_without_a_spread(study):
    _run(study, "paper_eq7_10rpm", 1, 50.0, 0.5)
    _run(study, "paper_eq7_10rpm", 2, None, None, status="failed")
    for k, phi in enumerate((54.0, 55.9, 54.2), start=1):
        _run(study, "paper_eq7_40rpm", k, phi, 0.3, wall=0.4 if k == 2 else 0.95)
    rec = speeds.speeds_record(load_study(study))
    ten = rec["by_speed"][0]
    assert [(p["n_done"], p["n_failed"], p["n_pending"]) for p in ten["points"]] == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    assert ten["spread"] is None and rec["runs_ended"] == 5
    assert rec["most_telling"]["rpm"] == 40.0 and rec["most_telling"]["spread_deg"] == pytest.approx(1.9)
    page = speeds_report.markdown(run_files.json_safe(rec), ["static_friction", "rolling_friction"], "make speeds")
    row = next(ln for ln in page.splitlines() if ln.startswith("| 2 |") and "rpm" not in ln and "failed" in ln)
    assert "| failed |" in row and "55.90 +- 0.30, wall 0.40" in row


def test_no_confirmed_set_or_no_calibration_is_one_line(tmp_path):
    d = make_study(tmp_path, template=True)
    with pytest.raises(InputError, match="no calibration of preset 'paper_eq7' yet"):
        speeds.speeds_record(load_study(d))
    write_family(d, n_confirmed=0)
    with pytest.raises(InputError, match="has confirmed no set yet"):
        speeds.speeds_record(load_study(d))


def _keep_slots(d, slots):
    """The calibration record with only the given slots confirmed (make calibrate confirms them in any order)."""
    path = d / "report" / "paper_eq7" / "calibration.json"
    rec = json.loads(path.read_text())
    rec["confirmed"] = [c for c in rec["confirmed"] if c["slot"] in slots]
    path.write_text(json.dumps(rec))


def test_a_set_keeps_its_slots_runs_while_more_sets_are_confirmed(study):
    _keep_slots(study, {2})                                   # slot 2 confirmed first
    _run(study, "paper_eq7_10rpm", 2, 51.0, 0.5)              # its run: family02, slot 2's parameters
    rec = speeds.speeds_record(load_study(study))
    assert [s["set"] for s in rec["sets"]] == [2]
    assert rec["by_speed"][0]["points"][0]["mean_deg"] == pytest.approx(51.0)
    write_family(study)                                       # then slots 1 and 3 too
    rec = speeds.speeds_record(load_study(study))
    ten = rec["by_speed"][0]
    assert [s["set"] for s in rec["sets"]] == [1, 2, 3]
    assert [p["n_done"] for p in ten["points"]] == [0, 1, 0]  # slot 2's run is still slot 2's, not set 1's
    assert ten["points"][1]["mean_deg"] == pytest.approx(51.0)
    page = speeds_report.markdown(run_files.json_safe(rec), ["static_friction", "rolling_friction"], "make speeds")
    assert any(ln.startswith("| 2 |") and "51.00 +- 0.50" in ln for ln in page.splitlines())


def test_a_finished_run_of_other_parameters_is_one_line_not_a_result(study):
    out = study / "runs" / "paper_eq7_10rpm" / speeds.run_name(1)
    out.mkdir(parents=True)
    s = fake_summary(speeds.run_id(1, 1, 0), {**CENTRE, **FAMILY[1]}, 51.0, 1.5, "ok", preset="paper_eq7_10rpm")
    run_files.write_summary(str(out), s)                      # family01 made with slot 2's mu_s and mu_r
    with pytest.raises(InputError, match=r"family01: made for static_friction 0\.67, not its set's 0\.44"):
        speeds.speeds_record(load_study(study))
