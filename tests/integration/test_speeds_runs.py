"""make speeds through the one launcher (analysis.runs.batch_runner + yade-batch), with the stand-in drum job of
tests/synthetic/fake_calibration (the analytic oracle's answer, in about a second): the confirmed family of a given
calibration record runs at both [speeds] presets in one campaign, each run in its own preset's folder with its log
beside it, its own seed; a second call runs nothing; the report names the speed. Needs yade-batch."""
import json

from analysis.errors import InputError
from analysis.runs import speeds as speeds_run
from analysis.study import run_files
from tests.synthetic.fake_calibration import fake_launcher, set_speeds_replicates, write_family
from tests.synthetic.fake_runs import make_study

import pytest

PRESETS = ("paper_eq7_10rpm", "paper_eq7_40rpm")


def test_the_family_runs_at_both_speeds_once_and_is_reported(tmp_path, capsys):
    d = make_study(tmp_path, template=True)
    write_family(d)
    set_speeds_replicates(d, 1)
    fake = fake_launcher(tmp_path)
    rc = speeds_run.run_speeds(str(d), jobs=2, poll_s=0.1, launcher=fake)
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "3 run(s) at each of 10 rpm (paper_eq7_10rpm), 40 rpm (paper_eq7_40rpm): 0 finished, 6 to run" in out
    ids = []
    for j, preset in enumerate(PRESETS):
        runs = d / "runs" / preset
        assert json.loads((runs / "preset.json").read_text())["settings"]["speed_rpm"] in (10.0, 40.0)
        for k in (1, 2, 3):
            s = run_files.read_summary(str(runs / f"family0{k}"))
            assert s["run"] == 960 + 10 * j + k and s["measure_time"] == 5.0  # [calibration] measure_time
            ids.append(s["run"])
            assert (runs / "logs" / f"family0{k}.log").is_file()              # the log beside its run
    assert len(set(ids)) == 6                                                  # each run its own seed
    assert not list((d / "runs" / "paper_eq7" / "logs").glob("paper_eq7_*rpm.family*.log"))
    page = (d / "report" / "paper_eq7" / "speeds.md").read_text()
    assert "6 of 6 runs ended" in page and "**The measurement that tells them apart**" in page
    stamp = (d / "runs" / PRESETS[0] / "family01" / "summary.json").stat().st_mtime_ns
    assert speeds_run.run_speeds(str(d), jobs=2, poll_s=0.1, launcher=fake) == 0
    assert "6 finished, 0 to run" in capsys.readouterr().out
    assert (d / "runs" / PRESETS[0] / "family01" / "summary.json").stat().st_mtime_ns == stamp


def test_no_run_reports_what_exists_and_a_study_without_speeds_is_one_line(tmp_path, capsys):
    d = make_study(tmp_path, template=True)
    write_family(d, n_confirmed=2)
    set_speeds_replicates(d, 1)
    assert speeds_run.run_speeds(str(d), no_run=True) == 0
    assert "2 run(s) at each of" in capsys.readouterr().out
    page = (d / "report" / "paper_eq7" / "speeds.md").read_text()
    assert "0 of 4 runs ended" in page and "| pending |" in page and "not known" in page
    toml = (d / "study.toml").read_text()
    start = toml.index("[speeds]")
    (d / "study.toml").write_text(toml[:start] + toml[toml.index("[clump]"):])
    with pytest.raises(InputError, match=r"no \[speeds\] section"):
        speeds_run.run_speeds(str(d), no_run=True)
