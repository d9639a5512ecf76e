"""analysis.results.runs_table: collecting run summaries into the Table 2 layout.

Fake run folders carry the paper's own Table 2 values (EDEM) as if YADE had produced them, so the
collected table must give back Table 2's phi, sd and (at the implied 52.56 deg) its sigma column.
"""

import numpy as np
import pandas as pd
import pytest

from analysis.study import run_files
from analysis.stats.error_metrics import rounding_tolerance
from analysis.errors import InputError
from analysis.results.runs_table import collect, failed_runs, missing_runs, write_results
from tests.synthetic.fake_runs import PRESET, T2, make_study, table2_runs, write_fake_run

def test_collect_reproduces_table2_phi_sd_and_sigma(tmp_path):
    d = make_study(tmp_path)
    table2_runs(d)
    df = collect(d, PRESET)
    assert list(df.run) == list(range(1, 29))
    assert np.allclose(df.phi, T2.phi) and np.allclose(df.phi_sd, T2.phi_sd)
    # coded design equals Table 2's printed coded columns (to the printed 3 decimals)
    assert np.abs(df[["x1", "x2", "x3", "x4", "x5"]].to_numpy() - T2[["x1", "x2", "x3", "x4", "x5"]].to_numpy()).max() < 5e-4
    # sigma at the stated 52.6 deg is the formula; at the implied 52.56 deg it is Table 2's printed column
    assert np.allclose(df.sigma_pct, (52.6 - T2.phi) / 52.6 * 100)
    s56 = collect(d, PRESET, phi_exp=52.56)
    diff = np.abs(s56.sigma_pct - T2.sigma_pct)
    assert list(T2.run[diff > rounding_tolerance(52.56)]) == [26]           # the paper's sign slip in run 26
    assert s56.sigma_pct[T2.run == 26].iloc[0] == pytest.approx(-T2.sigma_pct[T2.run == 26].iloc[0], abs=0.01)
    # statuses and the inconsistent flag; Table 2's * runs minus run 21 (failed here)
    assert failed_runs(df) == [21] and missing_runs(df) == []
    star = set(T2.run[T2.inconsistent == 1])
    assert set(df.run[df.status == "inconsistent"]) == star - {21}
    assert set(df.run[df.inconsistent == 1]) == star
    assert df.loc[df.run == 21, "reason"].iloc[0].startswith("failure: blow-up")
    assert "slips" in df.loc[df.run == 1, "reason"].iloc[0]
    # physical parameters from the design (Table 3 at coded -1/0/+1), provenance from the summary
    r1 = df[df.run == 1].iloc[0]
    assert (r1.shear_modulus, r1.restitution, r1.static_friction, r1.rolling_friction, r1.interface_energy) == \
        (3.0e6, 0.2, 0.2, 0.05, 0.096)
    assert r1.com_angle == pytest.approx(T2.phi[0] - 1.0) and r1.steps == 40001 and r1.wall_time_s == 61.0
    assert r1["dt"] == 2.3e-5 and r1.threads == 1 and r1.n_particles == 157


def test_write_results_atomic_round_trip(tmp_path):
    d = make_study(tmp_path)
    table2_runs(d, skip=range(5, 29))
    df = collect(d, PRESET)
    p = write_results(df, tmp_path / "out" / "results.csv")
    back = pd.read_csv(p)
    assert list(back.columns) == list(df.columns)
    assert np.allclose(back.phi[:4], T2.phi[:4]) and back.phi[4:].isna().all()
    assert not list(p.parent.glob("*.tmp*"))


def test_corrupted_summary_is_missing_not_used(tmp_path):
    d = make_study(tmp_path)
    table2_runs(d, skip=range(4, 29))
    path = d / "runs" / PRESET / "run02" / "summary.json"
    text = path.read_text()
    assert '"mean_deg": 50.53' in text
    path.write_text(text.replace('"mean_deg": 50.53', '"mean_deg": 51.53'))   # one edited byte
    df = collect(d, PRESET)
    r2 = df[df.run == 2].iloc[0]
    assert r2.status == "missing" and np.isnan(r2.phi) and "checksum" in r2.reason
    assert missing_runs(df) == [2] + list(range(4, 29))
    assert df[df.run == 3].phi.iloc[0] == 49.63


def test_partial_and_mismatched_folders_are_missing(tmp_path):
    d = make_study(tmp_path)
    write_fake_run(d, 1, 46.24, 0.99)
    write_fake_run(d, 2, 50.53, 0.48, folder="run02.partial")       # unfinished: never used
    write_fake_run(d, 3, 49.63, 1.95, params={"shear_modulus": 1.0e6, "restitution": 0.2, "static_friction": 0.8,
                                              "rolling_friction": 0.05, "interface_energy": 0.024})
    (d / "runs" / PRESET / "run04").mkdir()                          # folder without summary
    df = collect(d, PRESET).set_index("run")
    assert df.loc[1, "status"] == "ok"
    assert df.loc[2, "status"] == "missing" and "partial" in df.loc[2, "reason"]
    assert df.loc[3, "status"] == "missing" and "shear_modulus" in df.loc[3, "reason"]
    assert df.loc[4, "status"] == "missing" and "no summary" in df.loc[4, "reason"]
    assert df.loc[5, "reason"] == "not run (no run folder)"


def test_unknown_preset_is_input_error(tmp_path):
    d = make_study(tmp_path)
    with pytest.raises(InputError, match="no preset 'nosuch'"):
        collect(d, "nosuch")


def test_collect_carries_the_flow_of_runs_with_frames(tmp_path):
    """A run with frames.npz gets its measuring phase's flowing-layer depth (particle diameters) and surface
    velocity in results.csv; runs without frames get NaN. The frames are a synthetic bed whose streamwise
    velocity changes sign at a known depth (closed form, as in tests/analysis/model/test_flow_field.py)."""
    import dataclasses
    import json
    import math
    from analysis.model.angle import segment_half_angle_rad
    from analysis.study.frames import FRAMES_FILE
    from tests.synthetic.synthetic_flow import shear_bed_frames
    study = make_study(tmp_path)
    with_frames = write_fake_run(study, 27, 54.0, 2.0)
    write_fake_run(study, 28, 55.0, 2.0)
    omega, big_r, fill, layer, u = 25.0 * 2 * math.pi / 60, 0.05, 0.35, 0.02, 0.3
    fr = shear_bed_frames(n_clumps=700, n_frames=30, drum_radius=big_r, angle_deg=40.0, fill_fraction=fill,
                          omega=omega, layer_depth=layer, surface_speed=u, seed=3)
    np.savez_compressed(with_frames / FRAMES_FILE, **dataclasses.asdict(fr))
    s = json.loads((with_frames / "summary.json").read_text())
    s["preset_settings"] = {"drum_diameter": 2 * big_r, "drum_length": 0.1}
    run_files.write_summary(str(with_frames), s)
    df = collect(study, PRESET).set_index("run")
    h0 = -big_r * math.cos(segment_half_angle_rad(fill))
    depth = u * layer / (u - omega * (h0 - layer))
    assert df.loc[27, "flow_layer_depth_dp"] * 7.83e-3 == pytest.approx(depth, abs=5e-3)
    # the top layer's clump centres lie 3.9-7.8 mm deep (one radius at least): between v_s there
    v_s = [u + (omega * (h0 - layer) - u) * xi / layer for xi in (7.83e-3, 3.915e-3)]
    assert v_s[0] < df.loc[27, "surface_velocity"] < v_s[1]
    assert math.isnan(df.loc[28, "flow_layer_depth_dp"]) and math.isnan(df.loc[28, "surface_velocity"])


def test_collect_takes_the_flow_a_run_recorded_in_its_summary(tmp_path):
    """A run's own summary['flow'] (runs that record it) is what results.csv carries; no frames are read."""
    import json
    study = make_study(tmp_path)
    folder = write_fake_run(study, 27, 54.0, 2.0)
    s = json.loads((folder / "summary.json").read_text())
    s["flow"] = {"flowing_layer_depth_dp": 3.25, "surface_velocity_m_s": 0.41, "wall_rotation_ratio": 0.9}
    run_files.write_summary(str(folder), s)
    row = collect(study, PRESET).set_index("run").loc[27]
    assert (row["flow_layer_depth_dp"], row["surface_velocity"]) == (3.25, 0.41)


def test_replicate_means_by_hand():
    """Set 1: 50, 52, 54 deg -> mean 52, sd 2, SE 2 / sqrt(3); set 2 has one run (no spread, SE NaN; its own SE
    stands);
    a replicate without an angle is left out."""
    from analysis.results.runs_table import replicate_means
    conf = pd.DataFrame({"set": [1, 1, 1, 2, 2], "phi": [50.0, 52.0, 54.0, 48.0, np.nan],
                         "phi_se": [0.9, 1.1, 1.0, 0.8, np.nan]})
    m = replicate_means(conf).set_index("set")
    assert m.loc[1, "n"] == 3 and m.loc[1, "phi_mean"] == pytest.approx(52.0)
    assert m.loc[1, "phi_se"] == pytest.approx(2.0 / 3 ** 0.5) and m.loc[1, "run_se_mean"] == pytest.approx(1.0)
    # from the runs' own SEs: sqrt(0.81 + 1.21 + 1.00) / 3
    assert m.loc[1, "phi_se_runs"] == pytest.approx(3.02 ** 0.5 / 3)
    assert m.loc[2, "phi_se_runs"] == pytest.approx(0.8)
    assert m.loc[2, "n"] == 1 and np.isnan(m.loc[2, "phi_se"])
