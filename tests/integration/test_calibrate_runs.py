"""make calibrate's YADE path through the one launcher (analysis.runs.batch_runner + yade-batch), with a stand-in job
that answers like the analytic oracle (tests/synthetic/calibration_oracles.py:drum), so the orchestration, the ledger
and resuming are tested in seconds. The CCD is given as fake finished runs. Needs YADE's yade-batch (Debian's yade)."""
import json
import shutil

from analysis.runs import calibrate
from analysis.study import run_files
from tests.synthetic.fake_calibration import fake_launcher, PRESET, study_with_ccd


def test_rounds_run_through_the_launcher_and_resume(tmp_path, monkeypatch, capsys):
    d = study_with_ccd(tmp_path)
    fake = fake_launcher(tmp_path)
    monkeypatch.setenv("FAIL_RUN", "calib02")
    stop = calibrate.calibrate_preset(str(d), PRESET, budget=4, batch=2, poll_s=0.1, launcher=fake, check=False)
    out = capsys.readouterr().out
    runs = d / "runs" / PRESET
    ledger = json.loads((runs / "calibrate.json").read_text())
    assert stop == "budget" and "28 finished run(s) reused" in out
    names = [p["name"] for r in ledger["rounds"] for p in r["proposals"]]
    assert names[:2] == ["calib01", "calib02"] and len(names) == 4 == len(set(names))
    assert run_files.read_summary(str(runs / "calib01"))["measure_time"] == 5.0     # the study's window
    assert not run_files.is_complete(str(runs / "calib02"))                          # it failed ...
    outcome = {o["name"]: o for r in ledger["rounds"] for o in r["outcome"]}
    assert outcome["calib02"]["flags"][0].startswith("failed")                       # ... and the loop went on
    result = json.loads((d / "report" / PRESET / "calibration.json").read_text())
    assert result["stopped"] == "budget" and result["new_evaluations"] == 4
    # the cost counts the finished runs only (calib02 failed), from their summaries' wall time
    assert result["cost"]["runs"] == 3 and sorted(result["cost"]["minutes"]) == ["calib01", "calib03", "calib04"]
    assert result["cost"]["minutes"]["calib01"] == round(1.0 / 60, 1)
    page = (d / "report" / PRESET / "calibration.md").read_text()
    assert "### Rounds" in page and "calib01" in page and "failed" in page       # each round, its failure too
    assert "Cost so far: 3 finished calibration run(s)" in page
    assert (d / "report" / PRESET / "calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stamp = (runs / "calib01" / "summary.json").stat().st_mtime_ns
    # a later call with a larger budget reuses everything and goes on from round 3
    stop = calibrate.calibrate_preset(str(d), PRESET, budget=6, batch=2, poll_s=0.1, launcher=fake, check=False)
    ledger2 = json.loads((runs / "calibrate.json").read_text())
    assert [r["round"] for r in ledger2["rounds"]] == [1, 2, 3]
    assert ledger2["rounds"][:2] == ledger["rounds"]
    assert (runs / "calib01" / "summary.json").stat().st_mtime_ns == stamp            # never recomputed


def test_an_interrupted_round_is_resumed_not_proposed_again(tmp_path, capsys):
    d = study_with_ccd(tmp_path)
    fake = fake_launcher(tmp_path)
    calibrate.calibrate_preset(str(d), PRESET, budget=2, batch=2, poll_s=0.1, launcher=fake, check=False)
    runs = d / "runs" / PRESET
    ledger = json.loads((runs / "calibrate.json").read_text())
    # as if the session stopped while round 1 ran: its second run never finished, the outcome not written
    shutil.rmtree(runs / "calib02")
    ledger["rounds"][-1]["outcome"] = []
    run_files.write_text_atomic(str(runs / "calibrate.json"), json.dumps(ledger))
    capsys.readouterr()
    calibrate.calibrate_preset(str(d), PRESET, budget=2, batch=2, poll_s=0.1, launcher=fake, check=False)
    out = capsys.readouterr().out
    assert "resuming round 1: calib02" in out
    again = json.loads((runs / "calibrate.json").read_text())
    assert len(again["rounds"]) == 1 and run_files.is_complete(str(runs / "calib02"))
    assert sorted(o["name"] for o in again["rounds"][0]["outcome"]) == ["calib01", "calib02"]   # both, once


def test_collect_keeps_the_loops_check_made_on_the_same_runs_and_drops_a_stale_or_unreadable_one(tmp_path, capsys):
    d = study_with_ccd(tmp_path)
    calibrate.calibrate_preset(str(d), PRESET, budget=2, batch=2, poll_s=0.1, launcher=fake_launcher(tmp_path))
    page = d / "report" / PRESET / "calibration.json"
    made = json.loads(page.read_text())["surrogate_check"]
    assert made and len(made["per_run"]) == 30                 # the loop's leave-one-out over 28 + 2 runs
    assert calibrate.collect_calibration(str(d), PRESET) == 0
    assert json.loads(page.read_text())["surrogate_check"] == made          # same runs: kept as it was
    stale = dict(made, per_run=made["per_run"][1:])                         # made on other runs than these
    run_files.write_text_atomic(str(page), json.dumps({"surrogate_check": stale}))
    assert calibrate.collect_calibration(str(d), PRESET) == 0
    assert "surrogate_check" not in json.loads(page.read_text())
    page.write_text("not json {")                                         # unreadable: dropped, no error
    assert calibrate.collect_calibration(str(d), PRESET) == 0
    assert "surrogate_check" not in json.loads(page.read_text())
