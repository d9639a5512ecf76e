"""make confirm / make transfer through the batch runner of make ccd (analysis.runs.batch_runner): yade-batch
starts a stand-in job (it writes a valid summary where its job-table line says: phi = 50 + mu_r), so the
orchestration is tested in seconds; the real drum runs a confirmation in test_ccd_smoke_e2e.py.
Needs YADE's yade-batch (Debian's yade)."""
import json
import textwrap

import numpy as np
import pandas as pd
import pytest

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.runs import confirm
from analysis.runs.batch_runner import PipelineLock
from analysis.study import run_files
from analysis.study.definition import load_study
from analysis.study.jobtable import read_jobtable
from tests.synthetic.fake_runs import PRESET, STUDY
from tests.synthetic.fake_runs import make_study, table2_study


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    return table2_study(tmp_path_factory.mktemp("confirm"))


def fake_launcher(tmp_path):
    """An executable stand-in for yade_scripts/yade_job.py (yade-batch runs it as ``exe --threads=N -x drum.py``)."""
    fake = tmp_path / "fake_job.py"
    fake.write_text("#!/usr/bin/python3\n" + FAKE_JOB.format(root=str(ROOT)))
    fake.chmod(0o755)
    return fake


FAKE_JOB = textwrap.dedent('''
    """Stand-in for the drum job: writes a valid summary where YADE_BATCH's table line says (phi = 50 + mu_r)."""
    import os, sys
    sys.path.insert(0, {root!r})
    from analysis.study import run_files
    from analysis.study.jobtable import read_jobtable
    table, line = os.environ["YADE_BATCH"].rsplit(":", 1)
    row = next(r for r in read_jobtable(table) if r["_line"] == int(line))
    if row["description"] == "confirm02" and os.environ.get("FAIL_SECOND"):
        sys.exit(3)
    out = row["out"]
    os.makedirs(out)
    open(os.path.join(out, "timeseries.csv"), "w").write("time,angle_deg\\n")
    run_files.write_summary(out, {{"status": "ok", "run": row["run"], "description": row["description"],
        "preset": row["preset"], "params": {{k: row[k] for k in ("shear_modulus", "restitution", "static_friction",
        "rolling_friction", "interface_energy", "poisson_ratio")}}, "angle": {{"mean_deg": 50 + row["rolling_friction"],
        "std_deg": 1.0, "se_deg": 0.3, "n_samples": 10}}, "dt": 2e-5, "steps": 100, "wall_time_s": 1.0}})
''')


def test_runs_each_set_once_keeps_the_plan_and_reports_failures(study_dir, tmp_path, monkeypatch, capsys):
    fake = fake_launcher(tmp_path)
    monkeypatch.setenv("FAIL_SECOND", "1")
    rc = confirm.run_confirmations(str(study_dir), PRESET, n_sets=2, jobs=2, report=False, poll_s=0.1, launcher=fake)
    assert rc == 1 and "confirm02 FAILED" in capsys.readouterr().out
    runs = study_dir / "runs" / PRESET
    plan = json.loads((runs / "confirm.json").read_text())
    assert [s["name"] for s in plan["sets"]] == ["confirm01", "confirm02"]
    first = run_files.read_summary(str(runs / "confirm01"))
    assert first["angle"]["mean_deg"] == pytest.approx(50 + plan["sets"][0]["rolling_friction"])
    stamp = (runs / "confirm01" / "summary.json").stat().st_mtime_ns
    monkeypatch.delenv("FAIL_SECOND")
    rc = confirm.run_confirmations(str(study_dir), PRESET, n_sets=2, jobs=1, report=False, poll_s=0.1, launcher=fake)
    out = capsys.readouterr().out
    assert rc == 0 and "1 already run, 1 to run" in out
    assert (runs / "confirm01" / "summary.json").stat().st_mtime_ns == stamp      # not recomputed
    assert json.loads((runs / "confirm.json").read_text())["sets"] == plan["sets"]  # same sets


def test_transfer_sets_come_from_table2_whatever_the_preset_has_run(tmp_path, monkeypatch, capsys):
    """--surface table2 needs no run of the preset: the sets are Table 2's refit inverted at 52.6 deg."""
    from analysis.stats import paper
    from analysis.stats.calibration import calibrate
    from analysis.report.document import write_report
    d = make_study(tmp_path, template=True)                                  # no run at all
    with pytest.raises(InputError, match="no response surface yet"):
        confirm.calibrated_sets(str(d), PRESET, 1)
    sets, meta = confirm.calibrated_sets(str(d), PRESET, 2, source="table2")
    assert "Table 2" in meta["surface"] and meta["n_runs_fitted"] == 27
    st = load_study(d)
    refit = paper.compare(pd.read_csv(STUDY / "table2.csv", comment="#"), paper.printed_surface(st),
                          tuple(st.paper["removed_runs"])).refit
    ref = calibrate(refit, 52.6, "alpha", 100, st.seed, check_runs=(), study=st)
    assert np.allclose(sets[["x1", "x2", "x3", "x4", "x5"]].iloc[0], ref.nearest[["x1", "x2", "x3", "x4", "x5"]].iloc[0])
    fake = fake_launcher(tmp_path)
    rc = confirm.run_confirmations(str(d), PRESET, n_sets=1, report=False, poll_s=0.1, source="table2",
                                 launcher=fake)
    assert rc == 0
    runs = d / "runs" / PRESET
    plan = json.loads((runs / "transfer.json").read_text())
    assert [s["run"] for s in plan["sets"]] == [951] and not (runs / "confirm.json").exists()
    back = read_jobtable(runs / "transfer.table")
    assert back[0]["description"] == "transfer01" and back[0]["out"].endswith("transfer01")
    md = write_report(d, PRESET, n_starts=4, with_figures=False).read_text()
    assert "### EDEM's calibration carried into YADE" in md
    row = next(x for x in md.splitlines() if x.startswith("| transfer01 |"))
    phi = 50 + plan["sets"][0]["rolling_friction"]                # what the fake job wrote
    assert f"| {phi:.2f} ± 1.00 | {phi - 52.6:+.2f} | 52.60 [" in row
    with pytest.raises(InputError, match="--surface 'edem'"):
        confirm.run_confirmations(str(d), PRESET, n_sets=1, report=False, source="edem")


def test_replicates_run_once_each_and_the_preset_lock_is_shared_with_make_ccd(study_dir, tmp_path, capsys):
    """Two replicates of one set: two folders, two seeds; a second call runs nothing; while a pipeline holds
    the preset's lock (a running make ccd), confirm refuses with one line."""
    fake = fake_launcher(tmp_path)
    rc = confirm.run_confirmations(str(study_dir), PRESET, n_sets=1, replicates=2, report=False, poll_s=0.1,
                                   launcher=fake)
    assert rc == 0
    runs = study_dir / "runs" / PRESET
    a, b = (run_files.read_summary(str(runs / n)) for n in ("confirm01", "confirm01r02"))
    assert (a["run"], b["run"]) == (901, 1901) and a["params"] == b["params"]
    capsys.readouterr()
    assert confirm.run_confirmations(str(study_dir), PRESET, n_sets=1, replicates=2, report=False, poll_s=0.1,
                                     launcher=fake) == 0
    assert "2 already run, 0 to run" in capsys.readouterr().out
    from analysis.report.document import write_report
    md = write_report(study_dir, PRESET, n_starts=4, with_figures=False).read_text()
    phi = 50 + a["params"]["rolling_friction"]                  # what the stand-in wrote, twice
    # two equal angles: no spread; from the runs' own SEs (0.30 each) sqrt(2 x 0.09) / 2 = 0.21
    assert f"| set 1 | 2 | {phi:.2f} | 0.00 | 0.21 | {phi - 52.6:+.2f} | 0.30 |" in md
    with PipelineLock(str(runs)):
        with pytest.raises(InputError, match="another 'make ccd' or 'make confirm' is running"):
            confirm.run_confirmations(str(study_dir), PRESET, n_sets=1, replicates=3, report=False,
                                      launcher=fake)
    assert not (runs / "confirm01r03").exists()
