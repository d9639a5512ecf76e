"""analysis.results: collecting run summaries into the Table 2 layout.

Fake run folders carry the paper's own Table 2 values (EDEM) as if YADE had produced them, so the
collected table must give back Table 2's phi, sd and (at the implied 52.56 deg) its sigma column.
"""
import shutil
import struct
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis import run_files
from analysis.design import design_from_study
from analysis.error_metrics import rounding_tolerance
from analysis.errors import InputError
from analysis.results import collect, failed_runs, missing_runs, write_results
from analysis.study import load_study

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "studies/acerola_ccd"
T2 = pd.read_csv(STUDY / "table2.csv", comment="#")
PRESET = "smoke"


def tiny_png(path: Path, rgb=(200, 160, 60), size: int = 8) -> None:
    """A valid size x size RGB PNG (no matplotlib: fast)."""
    raw = b"".join(b"\x00" + bytes(rgb) * size for _ in range(size))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    head = struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", head) + chunk(b"IDAT", zlib.compress(raw)) +
                     chunk(b"IEND", b""))


def make_study(tmp_path: Path) -> Path:
    """A copy of the acerola study (study.toml + table2.csv) with an empty runs folder."""
    d = tmp_path / "study"
    d.mkdir()
    for name in ("study.toml", "table2.csv"):
        shutil.copy(STUDY / name, d / name)
    return d


def fake_summary(run: int, params: dict, phi: float | None, sd: float | None, status: str = "ok",
                 flags=(), preset: str = PRESET, description: str | None = None, date: str | None = None) -> dict:
    """A run summary shaped like yade_scripts/drum_run.py writes it (``date``: when it finished)."""
    return {
        "status": status, "failure": "blow-up: rms speed 9 m/s" if status == "failed" else None,
        "flags": list(flags), "run": run, "description": description or f"run{run:02d}", "preset": preset,
        "study": "acerola_ccd", "seed": 20260613, "params": {**params, "poisson_ratio": 0.25},
        "angle": {"mean_deg": phi, "std_deg": sd, "se_deg": None if sd is None else sd / 3, "n_samples": 9,
                  "method": "free-surface line fit, central 60 % of chord"},
        "com_angle": {"mean_deg": None if phi is None else phi - 1.0, "std_deg": 0.5, "method": "com"},
        "dt": 2.3e-5, "steps": 40000 + run, "n_particles": 157, "wall_time_s": 60.0 + run, "threads": 1,
        "yade_version": "2023.02a", "host": "testhost", "machine": "x86_64 2 cores",
        "date": date or f"2026-12-13T05:{run:02d}:00+0000", "job": "",
    }


def write_fake_run(study_dir: Path, run: int, phi: float | None, sd: float | None, status: str = "ok",
                   flags=(), preset: str = PRESET, folder: str | None = None, params: dict | None = None,
                   date: str | None = None) -> Path:
    """runs/<preset>/runNN/ with summary.json, a tiny timeseries.csv, snapshot.csv.gz and cross_section.png."""
    study = load_study(study_dir)
    if params is None:
        d = design_from_study(study).set_index("run").loc[run]
        params = {f.name: float(d[f.name]) for f in study.factors}
    out = study_dir / "runs" / preset / (folder or f"run{run:02d}")
    out.mkdir(parents=True)
    rng = np.random.default_rng(run)
    t = 0.0
    for phase, n in (("settle", 3), ("spinup", 4), ("measure", 5)):
        for _ in range(n):
            t += 0.02
            ang = "" if phase == "settle" or phi is None else float(phi + (sd or 0) * rng.standard_normal())
            run_files.append_timeseries(str(out), {"time": t, "phase": phase, "iter": int(t * 1e4),
                                                   "angle_deg": ang, "com_angle_deg": ang})
    run_files.write_snapshot(str(out / "snapshot.csv.gz"), np.zeros((2, 3)), np.full(2, 2e-3), np.array([0, 0]))
    tiny_png(out / "cross_section.png")
    run_files.write_summary(str(out), fake_summary(run, params, phi, sd, status, flags, preset,
                                                   description=folder, date=date))
    return out


def table2_runs(study_dir: Path, skip=(), failed=(21,)) -> None:
    """All Table 2 runs as fake YADE runs; the paper's * runs flagged inconsistent, ``failed`` runs failed."""
    for r in T2.itertuples():
        if r.run in skip:
            continue
        status = "failed" if r.run in failed else ("inconsistent" if r.inconsistent else "ok")
        flags = ["bed slips on the wall: wall-layer rotation 0.31 of the drum's"] if status == "inconsistent" else []
        write_fake_run(study_dir, r.run, r.phi, r.phi_sd, status, flags)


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
    velocity changes sign at a known depth (closed form, as in tests/analysis/test_flow_field.py)."""
    import dataclasses
    import json
    import math
    from analysis.angle import segment_half_angle_rad
    from analysis.frames import FRAMES_FILE
    from analysis.synthetic_flow import shear_bed_frames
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
