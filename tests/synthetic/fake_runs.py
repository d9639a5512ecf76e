"""Fake run folders for the analysis tests: the paper's own Table 2 (EDEM) written as if YADE had made
the runs (summary.json, timeseries.csv, snapshot.csv.gz, cross_section.png), in a copy of the acerola study."""
import shutil
import struct
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.paths import ROOT
from analysis.stats.design import design_from_study
from analysis.study import run_files
from analysis.study.definition import load_study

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


def make_study(tmp_path: Path, template: bool = False) -> Path:
    """A copy of the acerola study (study.toml + table2.csv, ``template``: + the clump template, which a
    preset check reads) with an empty runs folder."""
    d = tmp_path / "study"
    d.mkdir()
    for name in ("study.toml", "table2.csv") + (("clump_template.json",) if template else ()):
        shutil.copy(STUDY / name, d / name)
    return d


def fake_summary(run: int, params: dict, phi: float | None, sd: float | None, status: str = "ok",
                 flags=(), preset: str = PRESET, description: str | None = None, date: str | None = None,
                 study: str = "acerola_ccd", poisson_ratio: float = 0.25) -> dict:
    """A run summary shaped like yade_scripts/drum_run.py writes it (``date``: when it finished)."""
    return {
        "status": status, "failure": "blow-up: rms speed 9 m/s" if status == "failed" else None,
        "flags": list(flags), "run": run, "description": description or f"run{run:02d}", "preset": preset,
        "study": study, "seed": 20260613, "params": {**params, "poisson_ratio": poisson_ratio},
        "angle": {"mean_deg": phi, "std_deg": sd, "se_deg": None if sd is None else sd / 3, "n_samples": 9,
                  "method": "free-surface line fit, central 60 % of chord"},
        "com_angle": {"mean_deg": None if phi is None else phi - 1.0, "std_deg": 0.5, "method": "com"},
        "dt": 2.3e-5, "steps": 40000 + run, "n_particles": 157, "wall_time_s": 60.0 + run, "threads": 1,
        "yade_version": "2023.02a", "host": "testhost", "machine": "x86_64 2 cores",
        "date": date or f"2026-12-13T05:{run:02d}:00+0000", "job": "",
    }


def write_fake_run(study_dir: Path, run: int, phi: float | None, sd: float | None, status: str = "ok",
                   flags=(), preset: str = PRESET, folder: str | None = None, params: dict | None = None,
                   date: str | None = None, checkable: bool = False) -> Path:
    """runs/<preset>/runNN/ with summary.json, a tiny timeseries.csv, snapshot.csv.gz and cross_section.png.
    ``checkable``: the measured samples average exactly to ``phi`` and the summary counts them, so the folder
    passes the pipeline's own check (analysis.study.run_check) and make ccd takes it as finished."""
    study = load_study(study_dir)
    if params is None:
        d = design_from_study(study).set_index("run").loc[run]
        params = {f.name: float(d[f.name]) for f in study.factors}
    out = study_dir / "runs" / preset / (folder or f"run{run:02d}")
    out.mkdir(parents=True)
    rng = np.random.default_rng(run)
    t = 0.0
    noise = {ph: rng.standard_normal(n) for ph, n in (("spinup", 4), ("measure", 5))}
    if checkable:
        noise["measure"] = noise["measure"] - noise["measure"].mean()
    for phase, n in (("settle", 3), ("spinup", 4), ("measure", 5)):
        for i in range(n):
            t += 0.02
            ang = "" if phase == "settle" or phi is None else float(phi + (sd or 0) * noise[phase][i])
            run_files.append_timeseries(str(out), {"time": t, "phase": phase, "iter": int(t * 1e4),
                                                   "angle_deg": ang, "com_angle_deg": ang})
    run_files.write_snapshot(str(out / "snapshot.csv.gz"), np.zeros((2, 3)), np.full(2, 2e-3), np.array([0, 0]))
    tiny_png(out / "cross_section.png")
    summ = fake_summary(run, {**study.fixed, **params}, phi, sd, status, flags, preset, description=folder,
                        date=date, study=study.name, poisson_ratio=float(study.material["poisson_ratio"]))
    if checkable:
        summ["angle"]["n_samples"] = 5 if phi is not None else 0
        summ["phases"] = {"end_s": t}
    run_files.write_summary(str(out), summ)
    return out


def table2_runs(study_dir: Path, skip=(), failed=(21,)) -> None:
    """All Table 2 runs as fake YADE runs; the paper's * runs flagged inconsistent, ``failed`` runs failed."""
    for r in T2.itertuples():
        if r.run in skip:
            continue
        status = "failed" if r.run in failed else ("inconsistent" if r.inconsistent else "ok")
        flags = ["bed slips on the wall: wall-layer rotation 0.31 of the drum's"] if status == "inconsistent" else []
        write_fake_run(study_dir, r.run, r.phi, r.phi_sd, status, flags)


def table2_study(folder: Path) -> Path:
    """A study copy (with its clump template) holding every Table 2 run as a fake YADE run."""
    d = make_study(folder, template=True)
    table2_runs(d)
    return d
