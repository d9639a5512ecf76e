"""analysis.runs.confirm: the calibrated sets, their job table and the orchestration of the confirmation runs.

The preset's finished runs are fake run folders holding the paper's Table 2 (as in test_results), so the
surface is the refit of Table 2 and the sets must lie on its 52.6 deg level set. The drum job is replaced by
a small script that writes a valid summary where the job table says, so no YADE is needed here (the real
drum runs a confirmation in tests/integration/test_ccd_smoke_e2e.py).
"""
import json
import textwrap

import numpy as np
import pandas as pd
import pytest

from analysis.runs import confirm

from analysis.study import run_files
from analysis.errors import InputError
from analysis.study.jobtable import read_jobtable, write_jobtable
from analysis.study.definition import load_study

from tests.synthetic.fake_runs import PRESET, STUDY, table2_runs
from tests.synthetic.fake_runs import make_study as _make_study


def make_study(tmp_path):
    """test_results' study copy plus the clump template (the preset check reads it)."""
    import shutil
    d = _make_study(tmp_path)
    shutil.copy(STUDY / "clump_template.json", d / "clump_template.json")
    return d


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    d = make_study(tmp_path_factory.mktemp("confirm"))
    table2_runs(d)
    return d


def test_sets_lie_on_the_target_level_inside_the_design_box(study_dir):
    sets, meta = confirm.calibrated_sets(str(study_dir), PRESET, 3)
    assert len(sets) == 3 and meta["target_deg"] == 52.6
    assert np.allclose(sets["pred"], 52.6, atol=1e-4)
    coded = sets[["x1", "x2", "x3", "x4", "x5"]].to_numpy()
    assert np.abs(coded).max() <= 1.6072 and (sets["pi_low"] < 52.6).all() and (sets["pi_high"] > 52.6).all()
    # set 1 is the level-set point nearest the centre (Table 2's refit has a single one); the rest have the
    # narrowest prediction intervals, so none is nearer the centre than set 1 or wider than the next
    assert sets["distance"].iloc[0] == sets["distance"].min()
    width = list(sets["pi_high"] - sets["pi_low"])
    assert width[1:] == sorted(width[1:])
    # physical values follow Table 3's linear coding: static friction 0.5 + 0.3 x3
    assert np.allclose(sets["static_friction"], 0.5 + 0.3 * sets["x3"], atol=1e-3)


def test_job_rows_parse_back_to_the_sets(study_dir):
    sets, _ = confirm.calibrated_sets(str(study_dir), PRESET, 2)
    rows = confirm.job_rows(load_study(study_dir), sets, str(study_dir), PRESET, threads=1)
    path = study_dir / "t.table"
    write_jobtable(path, rows)
    back = read_jobtable(path)
    assert [r["description"] for r in back] == ["confirm01", "confirm02"]
    assert [r["run"] for r in back] == [901, 902]
    assert back[1]["out"].endswith(f"runs/{PRESET}/confirm02")
    for r, (_, s) in zip(back, sets.iterrows()):
        for name in ("shear_modulus", "restitution", "static_friction", "rolling_friction", "interface_energy"):
            assert r[name] == pytest.approx(s[name], rel=1e-12)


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
    fake = tmp_path / "fake_job.py"
    fake.write_text(FAKE_JOB.format(root=str(confirm.ROOT)))
    monkeypatch.setattr(confirm, "LAUNCHER", fake)
    monkeypatch.setenv("FAIL_SECOND", "1")
    rc = confirm.run_confirmations(str(study_dir), PRESET, n_sets=2, jobs=2, report=False, poll_s=0.1)
    assert rc == 1 and "confirm02 FAILED" in capsys.readouterr().out
    runs = study_dir / "runs" / PRESET
    plan = json.loads((runs / "confirm.json").read_text())
    assert [s["name"] for s in plan["sets"]] == ["confirm01", "confirm02"]
    first = run_files.read_summary(str(runs / "confirm01"))
    assert first["angle"]["mean_deg"] == pytest.approx(50 + plan["sets"][0]["rolling_friction"])
    stamp = (runs / "confirm01" / "summary.json").stat().st_mtime_ns
    monkeypatch.delenv("FAIL_SECOND")
    rc = confirm.run_confirmations(str(study_dir), PRESET, n_sets=2, jobs=1, report=False, poll_s=0.1)
    out = capsys.readouterr().out
    assert rc == 0 and "1 already run, 1 to run" in out
    assert (runs / "confirm01" / "summary.json").stat().st_mtime_ns == stamp      # not recomputed
    assert json.loads((runs / "confirm.json").read_text())["sets"] == plan["sets"]  # same sets


def test_no_surface_and_bad_counts_are_one_line_errors(tmp_path):
    d = make_study(tmp_path)
    with pytest.raises(InputError, match="no response surface yet"):
        confirm.run_confirmations(str(d), PRESET, n_sets=1, report=False)
    with pytest.raises(InputError, match="--sets 0"):
        confirm.run_confirmations(str(d), PRESET, n_sets=0, report=False)


def test_transfer_sets_come_from_table2_whatever_the_preset_has_run(tmp_path, monkeypatch, capsys):
    """--surface table2 needs no run of the preset: the sets are Table 2's refit inverted at 52.6 deg."""
    from analysis.stats import paper
    from analysis.stats.calibration import calibrate
    from analysis.report.document import write_report
    d = make_study(tmp_path)                                  # no run at all
    with pytest.raises(InputError, match="no response surface yet"):
        confirm.calibrated_sets(str(d), PRESET, 1)
    sets, meta = confirm.calibrated_sets(str(d), PRESET, 2, source="table2")
    assert "Table 2" in meta["surface"] and meta["n_runs_fitted"] == 27
    ref = calibrate(paper.compare(pd.read_csv(STUDY / "table2.csv", comment="#")).refit, 52.6, "alpha", 100,
                    load_study(d).seed, check_runs=(), study=load_study(d))
    assert np.allclose(sets[["x1", "x2", "x3", "x4", "x5"]].iloc[0], ref.nearest[["x1", "x2", "x3", "x4", "x5"]].iloc[0])
    fake = tmp_path / "fake_job.py"
    fake.write_text(FAKE_JOB.format(root=str(confirm.ROOT)))
    monkeypatch.setattr(confirm, "LAUNCHER", fake)
    rc = confirm.run_confirmations(str(d), PRESET, n_sets=1, report=False, poll_s=0.1, source="table2")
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
