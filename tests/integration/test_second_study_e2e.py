"""The package's second study, studies/glass_beads_drum, end to end with no code of its own: ``make ccd
STUDY=<a copy of it> PRESET=smoke`` runs its 2-factor design through yade-batch and the drum, collects it and
writes its report, with no [paper] section anywhere.

The study is not acerola: one-sphere glass beads (a one-member clump template), another drum and speed, a 2-factor
full-factorial CCD (10 runs) from its study.toml, contact parameters that are not factors held in [fixed], and no
paper to compare with, so every paper-specific part of the report must be skipped cleanly.

No bigger than what it proves: as the acerola end-to-end test does, most of the design (8 of the 10 runs) is
given as finished runs (angles on a known plane in the coded factors, tests/synthetic/fake_runs.py), so make ccd
simulates the centre pair (runs 9, 10) for real, in one yade-batch round of two jobs: the study's own smoke preset
(30 beads, 0.5 s simulated a run). The whole smoke design, simulated, is ``make ccd
STUDY=studies/glass_beads_drum PRESET=smoke`` (1.8 min on the 2-core machine under load, 2026-12-18).
"""
import json
import shutil
import subprocess
import time

import pandas as pd

from analysis.paths import ROOT
from analysis.study.definition import load_study
from tests.synthetic.fake_runs import write_fake_run

STUDY = ROOT / "studies" / "glass_beads_drum"
PRESET = "smoke"
SIMULATED = (9, 10)


def test_glass_beads_study_runs_end_to_end_without_a_paper(tmp_path):
    study = tmp_path / "glass_beads_drum"
    shutil.copytree(STUDY, study, ignore=shutil.ignore_patterns("runs", "results", "report"))
    s = load_study(study)
    assert not s.has_paper and s.paper_table is None and len(s.factors) == 2 and set(s.fixed) == {
        "shear_modulus", "restitution", "interface_energy"}
    from analysis.stats.design import design_from_study
    design = design_from_study(s)
    for r in design.itertuples():
        if r.run not in SIMULATED:                  # a known plane: 30 + 6 x1 + 3 x2 deg
            write_fake_run(study, int(r.run), 30.0 + 6.0 * r.x1 + 3.0 * r.x2, 1.0, preset=PRESET, checkable=True)
    t0 = time.time()
    done = subprocess.run(["make", "-s", "ccd", f"STUDY={study}", f"PRESET={PRESET}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    wall = time.time() - t0
    out = done.stdout + done.stderr
    assert f"10 runs, {10 - len(SIMULATED)} already finished, {len(SIMULATED)} to run" in out, out[-3000:]
    res = pd.read_csv(study / "results" / PRESET / "results.csv")
    assert list(res["run"]) == list(range(1, 11)) and list(res.columns[1:3]) == ["x1", "x2"]
    failed = res[res["status"] == "failed"]
    assert done.returncode == (1 if len(failed) else 0), out[-3000:]
    sim = res[res["run"].isin(SIMULATED)]
    assert (sim["yade_version"] == "2023.02a").all() and (sim["host"] != "testhost").all()
    assert (sim["n_particles"] == 30).all() and sim.loc[sim["status"] != "failed", "phi"].between(0, 90).all()
    for r in SIMULATED:                              # the fixed parameters reached the drum
        summ = json.loads((study / "runs" / PRESET / f"run{r:02d}" / "summary.json").read_text())
        assert summ["params"]["shear_modulus"] == 1.0e6 and summ["params"]["interface_energy"] == 0.0
        assert summ["params"]["static_friction"] == 0.3 and summ["study"] == "glass_beads_drum"
    rep = study / "report" / PRESET
    md = (rep / "report.md").read_text()
    assert md.startswith("# Dynamic angle of repose of glass beads") and "**complete: 10 of 10 runs**" in md
    for paper_only in ("Table 2", "EDEM", "Eq. 13", "paper's questions", "acerola", "52.6"):
        assert paper_only not in md, paper_only
    for head in ("## Response surface fitted to the YADE results", "## Calibrated parameter sets (surface = 27 deg)",
                 "## Residual diagnosis", "## Figures", "## Inside the runs", "## Provenance"):
        assert head in md, head
    a = json.loads((rep / "analysis.json").read_text())
    assert a["paper"] is None and a["n_design"] == 10 and a["surface"]["fitted"]
    assert a["surface"]["fit"]["factors"] == ["x1", "x2"] and a["diagnosis"]["k"] == 2
    inside = md.split("## Inside the runs", 1)[1].split("\n## ", 1)[0]
    links = [ln.split("](", 1)[1].split(")", 1)[0] for ln in inside.splitlines() if "[flow](" in ln]
    assert len(links) == int((sim["status"] != "failed").sum()) and all((rep / p).is_file() for p in links)
    print(f"second study e2e: make ccd {wall:.0f} s")
