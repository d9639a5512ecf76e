"""analysis.runs.confirm: the calibrated sets, their job table and the orchestration of the confirmation runs.

The preset's finished runs are fake run folders holding the paper's Table 2 (as in test_results), so the
surface is the refit of Table 2 and the sets must lie on its 52.6 deg level set. The drum job is replaced by
nothing is simulated here: running the sets through yade-batch is tests/integration/test_confirm_runs.py, and the
real drum runs a confirmation in tests/integration/test_ccd_smoke_e2e.py.
"""

import numpy as np
import pandas as pd
import pytest

from analysis.study.request import resolve_preset

from analysis.runs import confirm

from analysis.errors import InputError
from analysis.study.jobtable import read_jobtable, write_jobtable
from analysis.study.definition import load_study

from tests.synthetic.fake_runs import PRESET
from tests.synthetic.fake_runs import make_study, table2_study, write_fake_run


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    return table2_study(tmp_path_factory.mktemp("confirm"))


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
    study = load_study(study_dir)
    rows = confirm.job_rows(study, sets, str(study_dir), resolve_preset(study, PRESET), threads=1)
    path = study_dir / "t.table"
    write_jobtable(path, rows)
    back = read_jobtable(path)
    assert [r["description"] for r in back] == ["confirm01", "confirm02"]
    assert [r["run"] for r in back] == [901, 902]
    assert back[1]["out"].endswith(f"runs/{PRESET}/confirm02")
    for r, (_, s) in zip(back, sets.iterrows()):
        for name in ("shear_modulus", "restitution", "static_friction", "rolling_friction", "interface_energy"):
            assert r[name] == pytest.approx(s[name], rel=1e-12)


def test_no_surface_and_bad_counts_are_one_line_errors(tmp_path):
    d = make_study(tmp_path, template=True)
    with pytest.raises(InputError, match="no response surface yet"):
        confirm.run_confirmations(str(d), PRESET, n_sets=1, report=False)
    with pytest.raises(InputError, match="--sets 0"):
        confirm.run_confirmations(str(d), PRESET, n_sets=0, report=False)


def test_replicates_get_their_own_folder_run_id_and_seed(study_dir):
    """Replicate r of set k: folder confirmKKrRR (r = 1 keeps confirmKK), run id 900 + k + 1000 (r - 1): a seed
    (study seed + run id) of its own, the same physical values."""
    study = load_study(study_dir)
    sets, _ = confirm.calibrated_sets(str(study_dir), PRESET, 2, n_starts=8)
    sets["name"] = ["confirm01", "confirm02"]
    rows = confirm.job_rows(study, sets, str(study_dir), resolve_preset(study, PRESET), 1, replicates=3)
    assert [r["description"] for r in rows] == ["confirm01", "confirm02", "confirm01r02", "confirm02r02",
                                                "confirm01r03", "confirm02r03"]
    assert [int(r["run"]) for r in rows] == [901, 902, 1901, 1902, 2901, 2902]
    assert rows[0]["shear_modulus"] == rows[2]["shear_modulus"] == rows[4]["shear_modulus"]
    assert f"runs/{PRESET}/confirm01r03'" in rows[4]["out"]
    with pytest.raises(InputError, match="--replicates 0"):
        confirm.run_confirmations(str(study_dir), PRESET, n_sets=1, replicates=0, report=False)


def test_a_longer_measuring_window_goes_into_the_table_and_the_plan(tmp_path):
    """--measure-time S: every row carries a measure_time column of S (read back by the table parser), the
    plan records it, and a later call with another window is refused before anything runs (the replicates of
    a set would mix windows); no column without it (the drum then measures as its preset)."""
    d = table2_study(tmp_path)
    study = load_study(d)
    sets, _ = confirm.calibrated_sets(str(d), PRESET, 1, n_starts=8)
    sets["name"] = ["confirm01"]
    rows = confirm.job_rows(study, sets, str(d), resolve_preset(study, PRESET), 1, replicates=2, measure_time=4.5)
    write_jobtable(d / "t.table", rows)
    assert [r["measure_time"] for r in read_jobtable(d / "t.table")] == [4.5, 4.5]
    assert "measure_time" not in confirm.job_rows(study, sets, str(d), resolve_preset(study, PRESET), 1)[0]
    plan = confirm._load_or_make_plan(str(d), PRESET, 1, new=False, measure_time=4.5)
    assert plan["measure_time_s"] == 4.5
    assert confirm._load_or_make_plan(str(d), PRESET, 1, new=False)["measure_time_s"] == 4.5
    with pytest.raises(InputError, match="would mix windows"):
        confirm.run_confirmations(str(d), PRESET, n_sets=1, measure_time=2.0, report=False)
    with pytest.raises(InputError, match="measure time -1"):
        confirm.run_confirmations(str(d), PRESET, n_sets=1, measure_time=-1.0, report=False)


def test_refine_adds_the_next_set_from_the_measured_offset(tmp_path):
    """Set 1 (on Table 2's refit, 52.6 deg) measured 54.6 and 54.8: --refine 1 adds set 2, one step along the
    surface's gradient by the mean offset (54.7 - 52.6 = 2.1 deg), to where the linearised surface plus the
    measured offset gives 52.6; it is run as confirm02 (run 902) with the plan's window. No plan, an unknown set or a set
    without a finished run: one-line errors."""
    d = table2_study(tmp_path)
    with pytest.raises(InputError, match="no plan"):
        confirm.refine_plan(str(d), PRESET, 1)
    plan = confirm._load_or_make_plan(str(d), PRESET, 1, new=False, measure_time=5.0)
    s1 = plan["sets"][0]
    params = {k: s1[k] for k in ("shear_modulus", "restitution", "static_friction", "rolling_friction",
                                 "interface_energy")}
    write_fake_run(d, 901, 54.6, 0.0, folder="confirm01", params=params)
    write_fake_run(d, 1901, 54.8, 0.0, folder="confirm01r02", params=params)
    with pytest.raises(InputError, match="sets 1-1"):
        confirm.refine_plan(str(d), PRESET, 2)
    new = confirm.refine_plan(str(d), PRESET, 1)
    assert new["name"] == "confirm02" and new["run"] == 902 and new["refined_from"] == 1
    assert new["measured_deg"] == pytest.approx(54.7) and new["measured_n"] == 2
    assert new["offset_deg"] == pytest.approx(54.7 - s1["pred"], abs=1e-6)
    # a linear step on a curved surface (Table 2's x3^2 -4.65): the expected angle lands nearer the target than
    # the measured one, not on it (here 52.32: the step's own error, 13 % of the 2.1 deg offset)
    assert abs(new["expected_deg"] - 52.6) < 0.2 * abs(54.7 - 52.6)
    assert new["pred"] < s1["pred"] and new["static_friction"] != s1["static_friction"]
    saved = confirm._load_or_make_plan(str(d), PRESET, 2, new=False)
    assert [s["name"] for s in saved["sets"]] == ["confirm01", "confirm02"] and saved["measure_time_s"] == 5.0
    study = load_study(d)
    rows = confirm.job_rows(study, pd.DataFrame(saved["sets"]), str(d), resolve_preset(study, PRESET), 1, measure_time=5.0)
    assert [r["description"] for r in rows] == ["confirm01", "confirm02"] and int(rows[1]["run"]) == 902
    with pytest.raises(InputError, match="set 2 has no finished run"):
        confirm.refine_plan(str(d), PRESET, 2)
