"""A stand-in drum job for make calibrate's orchestration tests (local yade-batch and SLURM): it answers its job-table
line like the analytic oracle calibration_oracles.drum, written as a run summary, in about a second; FAIL_RUN=<name>
fails that run (exit 3), FAKE_SLEEP=<s> makes each run last that long (a round that is still running). With the
paper_eq7 CCD of a study copy given as fake finished runs of the same oracle."""
from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

from analysis.paths import ROOT
from analysis.stats.design import design_from_study
from analysis.study import run_files
from analysis.study.definition import load_study
from tests.synthetic import calibration_oracles as oracles
from tests.synthetic.fake_runs import fake_summary, make_study

PRESET = "paper_eq7"

FAKE_JOB = textwrap.dedent('''
    """Stand-in drum job: the oracle's answer for its table line, written as a run summary; FAIL_RUN fails a run."""
    import os, sys, time
    sys.path.insert(0, {root!r})
    from analysis.study import run_files
    from analysis.study.jobtable import read_jobtable
    from tests.synthetic import calibration_oracles as oracles
    table, line = os.environ["YADE_BATCH"].rsplit(":", 1)
    row = next(r for r in read_jobtable(table) if r["_line"] == int(line))
    if row["description"] == os.environ.get("FAIL_RUN"):
        sys.exit(3)
    time.sleep(float(os.environ.get("FAKE_SLEEP", "0")))
    params = {{k: row[k] for k in ("shear_modulus", "restitution", "static_friction", "rolling_friction",
              "interface_energy", "poisson_ratio")}}
    ans = oracles.drum(params, int(row["run"]))
    out = row["out"]
    os.makedirs(out)
    open(os.path.join(out, "timeseries.csv"), "w").write("time,angle_deg\\n")
    run_files.write_summary(out, {{"status": "ok" if not ans["flags"] else "inconsistent", "run": row["run"],
        "description": row["description"], "preset": row["preset"], "params": params, "flags": ans["flags"],
        "angle": {{"mean_deg": ans["angle_deg"], "std_deg": 1.0, "se_deg": ans["se_deg"], "n_samples": 10}},
        "wall_rotation_ratio": ans["wall_ratio"], "measure_time": row.get("measure_time"),
        "dt": 2e-5, "steps": 100, "wall_time_s": 1.0}})
''')


def fake_launcher(folder: Path) -> Path:
    """The stand-in job as an executable (yade-batch and the SLURM array run it as ``exe --threads=N -x drum.py``)."""
    fake = Path(folder) / "fake_calibration_job.py"
    fake.write_text("#!/usr/bin/python3\n" + FAKE_JOB.format(root=str(ROOT)))
    fake.chmod(0o755)
    return fake


def study_with_ccd(folder: Path) -> Path:
    """A study copy whose paper_eq7 CCD is finished: each design run the oracle's answer at its own seed."""
    d = make_study(folder, template=True)
    study = load_study(d)
    for _, r in design_from_study(study).iterrows():
        params = {f.name: float(r[f.name]) for f in study.factors}
        ans = oracles.drum(params, int(r["run"]))
        s = fake_summary(int(r["run"]), params, ans["angle_deg"], 1.8, "ok" if not ans["flags"] else "inconsistent",
                         ans["flags"], PRESET)
        s["angle"]["se_deg"] = ans["se_deg"]
        s["wall_rotation_ratio"] = ans["wall_ratio"]
        out = d / "runs" / PRESET / f"run{int(r['run']):02d}"
        out.mkdir(parents=True)
        run_files.write_summary(str(out), s)
    return d


# three sets along the 52.6-deg set, high mu_r / low mu_s to low mu_r / high mu_s (as make calibrate's slots)
FAMILY = [{"static_friction": 0.44, "rolling_friction": 0.085}, {"static_friction": 0.67, "rolling_friction": 0.054},
          {"static_friction": 0.95, "rolling_friction": 0.053}]
CENTRE = {"shear_modulus": 6e6, "restitution": 0.5, "interface_energy": 0.06}


def write_family(study_dir: Path, n_confirmed: int = 3, preset: str = PRESET) -> list[dict]:
    """report/<preset>/calibration.json with the first ``n_confirmed`` FAMILY sets confirmed (means 52.5, 52.6,
    52.7 +- 0.35 deg, wall 0.95, 3 runs each), as make calibrate writes it; the confirmed records."""
    conf = [{"slot": k + 1, "params": {**CENTRE, **p}, "mean_deg": 52.5 + 0.1 * k, "se_deg": 0.35,
             "wall_ratio": 0.95, "calls": 3, "runs": [f"studies/x/runs/{preset}/calib0{k + 1}"]}
            for k, p in enumerate(FAMILY[:n_confirmed])]
    rep = Path(study_dir) / "report" / preset
    rep.mkdir(parents=True, exist_ok=True)
    (rep / "calibration.json").write_text(json.dumps({"stopped": "confirmed" if conf else "budget",
                                                      "confirmed": conf}))
    return conf


def set_speeds_replicates(study_dir: Path, n: int) -> None:
    """The study copy's [speeds] replicates set to ``n`` (the tests count runs; the real study may ask more)."""
    toml = Path(study_dir) / "study.toml"
    text = toml.read_text(encoding="utf-8")
    at = text.index("\n[speeds]")
    tail, k = re.subn(r"(?m)^replicates = \d+", f"replicates = {n}", text[at:], count=1)
    assert k == 1, "no [speeds] replicates line in the study copy"
    toml.write_text(text[:at] + tail, encoding="utf-8")
