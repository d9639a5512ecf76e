"""End to end: ``make ccd`` over the whole 28-run design, then again (nothing recomputed), then
``make confirm``: the calibrated set simulated again and reported.

This is the README's main command at test size: design -> job table -> yade-batch -> collect -> report
(surface, diagnosis, inside the runs) -> resume -> confirmation. It runs preset ``e2e`` (below: the smoke
preset's drum with 24 clumps and about half its simulated time; the smallest bed on which every stage still
has something to do) on a copy of the study, so the project's own run folders are never touched. The full
smoke preset stays for ``make ccd PRESET=smoke``.

No bigger than the stages it proves: 24 of the 28 design runs are already there as finished runs (the paper's
Table 2 angles posing as YADE's, tests/synthetic/fake_runs.py), so ``make ccd`` simulates the other four (runs
21, 22, 27, 28: a slipping bed, a steep one and the centre pair) through yade-batch, and the statistics stages
get a whole design to fit. Every YADE stage still runs for real (job table, launcher, drum, frames, publish,
collect, report, resume, the confirmation run); 24 more tiny drums would prove nothing more (simulated, they took 207 s
of a 14-min suite on a 2-core AMD EPYC box).
"""
import json
import os
import shutil
import subprocess
import time

import pandas as pd
import pytest
from analysis.paths import ROOT
from tests.synthetic.fake_runs import T2, write_fake_run

PRESET = "e2e"
SIMULATED = (21, 22, 27, 28)                # the runs make ccd simulates; the rest are given as finished
E2E_PRESET = """
[presets.e2e]                   # tests/integration/test_ccd_smoke_e2e.py only
n_particles = 24
drum_diameter = 0.05
drum_length = 0.025
drum_segments = 32
sample_interval = 0.02
settle_min_time = 0.03
settle_max_time = 0.15
spinup_min_time = 0.15
spinup_max_time = 0.25
steady_window = 0.06
steady_tol_deg = 3.0
measure_min_time = 0.1
measure_max_time = 0.12
target_se_deg = 2.0
"""


def test_make_ccd_runs_the_design_reports_and_resumes(tmp_path):
    study = tmp_path / "acerola_ccd"
    shutil.copytree(os.path.join(ROOT, "studies", "acerola_ccd"), study,
                    ignore=shutil.ignore_patterns("runs", "results", "report"))
    with open(study / "study.toml", "a", encoding="utf-8") as f:
        f.write(E2E_PRESET)
    for r in T2.itertuples():
        if r.run not in SIMULATED:
            write_fake_run(study, r.run, float(r.phi), float(r.phi_sd), "inconsistent" if r.inconsistent else "ok",
                           ["bed slips on the wall: wall-layer rotation 0.31 of the drum's"] if r.inconsistent else [],
                           preset=PRESET, checkable=True)
    t0 = time.time()
    first = subprocess.run(["make", "-s", "ccd", f"STUDY={study}", f"PRESET={PRESET}"], cwd=ROOT,
                           capture_output=True, text=True, timeout=1500)
    wall = time.time() - t0
    out = first.stdout + first.stderr
    assert f"28 runs, {28 - len(SIMULATED)} already finished, {len(SIMULATED)} to run" in out
    res = pd.read_csv(study / "results" / PRESET / "results.csv")
    assert len(res) == 28 and list(res["run"]) == list(range(1, 29))
    failed = res[res["status"] == "failed"]
    assert first.returncode == (1 if len(failed) else 0), out[-3000:]
    assert (res["status"].isin(["ok", "inconsistent", "failed"])).all()
    ok = res[res["status"] != "failed"]
    assert ok["phi"].between(0, 90).all() and len(ok) >= 24
    simulated = res[res["run"].isin(SIMULATED)]
    assert (simulated["yade_version"] == "2023.02a").all() and (simulated["host"] != "testhost").all()
    report = (study / "report" / PRESET / "report.md").read_text()
    assert "Table 2" in report
    # the residual diagnosis ran on the YADE runs the surface is fitted on (24+ of them: above its 23-run floor):
    # the non-failed runs, less run 21 when it is inconsistent (the paper removed its run 21); then also on all
    r21_out = bool(((ok["run"] == 21) & (ok["status"] == "inconsistent")).any())
    diag = json.loads((study / "report" / PRESET / "diagnosis.json").read_text())
    assert diag["n_runs"] == len(ok) - r21_out
    assert f"| YADE (this project, preset `{PRESET}`), the runs the surface is fitted on |" in report
    every = study / "report" / PRESET / "diagnosis_all_runs.json"
    assert every.is_file() == r21_out and (not r21_out or json.loads(every.read_text())["n_runs"] == len(ok))
    # every simulated run carries frames; the report links each one's flow figure and animation, which exist
    inside = report.split("## Inside the runs", 1)[1].split("\n## ", 1)[0]
    links = [ln.split("](", 1)[1].split(")", 1)[0] for ln in inside.splitlines() if "[flow](" in ln]
    n_sim_ok = int((simulated["status"] != "failed").sum())
    assert len(links) == n_sim_ok and all((study / "report" / PRESET / p).is_file() for p in links)
    assert (study / "report" / PRESET / links[0].replace("flow.png", "animation.gif")).is_file()
    print(f"e2e CCD wall time {wall:.0f} s")
    stamps = {p: p.stat().st_mtime_ns for p in (study / "runs" / PRESET).glob("run*/summary.json")}
    second = subprocess.run(["make", "-s", "ccd", f"STUDY={study}", f"PRESET={PRESET}", "NO_REPORT=1"], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert f"28 runs, {28 - len(failed)} already finished" in second.stdout
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps     # no finished run was touched
    conf = subprocess.run(["make", "-s", "confirm", f"STUDY={study}", f"PRESET={PRESET}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    if conf.returncode == 2:
        # a legitimate answer on a noisy smoke surface (e.g. a constant reduced model far from 52.6): one line,
        # nothing simulated; the confirmation itself is then checked by tests/analysis/runs/test_confirm.py
        err = [ln for ln in conf.stderr.splitlines() if ln.strip() and not ln.startswith("make")]
        assert len(err) == 1 and "confirm:" in err[0] and "Traceback" not in conf.stderr, conf.stderr[-2000:]
        assert not (study / "runs" / PRESET / "confirm01").exists()
        print(f"make confirm on the smoke surface: {err[0]}")
        return
    assert conf.returncode == 0, (conf.stdout + conf.stderr)[-3000:]
    plan = json.loads((study / "runs" / PRESET / "confirm.json").read_text())
    summ = json.loads((study / "runs" / PRESET / "confirm01" / "summary.json").read_text())
    s1 = plan["sets"][0]
    assert summ["run"] == 901 and summ["params"]["static_friction"] == pytest.approx(s1["static_friction"])
    assert abs(s1["pred"] - 52.6) < 1e-3
    report = (study / "report" / PRESET / "report.md").read_text()
    conf_section = report.split("## Confirmation runs", 1)[1].split("\n## ", 1)[0]
    assert "confirm01" in conf_section and f"{summ['angle']['mean_deg']:.2f}" in conf_section
    again = subprocess.run(["make", "-s", "confirm", f"STUDY={study}", f"PRESET={PRESET}", "NO_REPORT=1"], cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "1 already run, 0 to run" in again.stdout
