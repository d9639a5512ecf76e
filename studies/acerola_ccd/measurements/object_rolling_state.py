"""A steady drum bed of one paper run, with the same seed and fill as the study's run (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x studies/acerola_ccd/measurements/object_rolling_state.py RUN_DIR PRESET STATE [ROTATION_S]

RUN_DIR: a finished run folder, STUDY/runs/<preset>/runNN (e.g. studies/acerola_ccd/runs/paper/run24). Reads
the run's id, parameters and seed from its summary.json, builds and fills the drum of its study (three folders
up) with PRESET (e.g. paper_object_rolling), settles it as the run does, turns the drum for ROTATION_S
simulated seconds (default 0.6) and saves the scene to STATE (O.save). The states of
studies/acerola_ccd/measurements/object_rolling_cap_run{24,27}.json and studies/acerola_ccd/measurements/object_rolling_split_check_run24.json were made so
(2026-12-16, PRESET paper_object_rolling, 0.6 s; about 3.5 min each on one core).
"""
import json
import os
import sys
import time

from yade import O

from yade_scripts.drum_run import DrumRun

run_dir, preset, state = os.path.normpath(sys.argv[1]), sys.argv[2], sys.argv[3]
rotation = float(sys.argv[4]) if len(sys.argv) > 4 else 0.6
with open(os.path.join(run_dir, "summary.json"), encoding="utf-8") as f:
    summary = json.load(f)
run_id = int(summary["run"])
study_dir = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(run_dir))))   # STUDY/runs/<preset>/runNN
params = dict(summary["params"], run=run_id, description=f"state{run_id}")
run = DrumRun(params, study_dir, preset, f"{state}.work", seed=summary["seed"])
os.makedirs(run.work, exist_ok=True)
t0 = time.time()
run.build()
run.settle()
run.rotation.angularVelocity = run.omega
O.run(int(rotation / O.dt), True)
O.save(state)
print(f"saved {state}: t = {O.time:.4f} s, {O.iter} steps, {time.time() - t0:.0f} s wall", flush=True)
