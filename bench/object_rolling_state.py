"""A steady drum bed of one paper run, with the same seed and fill as the study's run (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x bench/object_rolling_state.py RUN PRESET STATE [ROTATION_S]

Reads run RUN's parameters and seed from studies/acerola_ccd/runs/paper/runNN/summary.json, builds and fills
the drum with PRESET (e.g. paper_object_rolling), settles it as the run does, turns the drum for ROTATION_S
simulated seconds (default 0.6) and saves the scene to STATE (O.save). The states of
bench/object_rolling_cap_run{24,27}.json and bench/object_rolling_split_check_run24.json were made so
(2026-12-16, PRESET paper_object_rolling, 0.6 s; about 3.5 min each on one core).
"""
import json
import os
import sys
import time

from yade import O

from yade_scripts.drum_run import DrumRun

run_id, preset, state = int(sys.argv[1]), sys.argv[2], sys.argv[3]
rotation = float(sys.argv[4]) if len(sys.argv) > 4 else 0.6
summary = json.load(open(f"studies/acerola_ccd/runs/paper/run{run_id:02d}/summary.json", encoding="utf-8"))
params = dict(summary["params"], run=run_id, description=f"state{run_id}")
run = DrumRun(params, "studies/acerola_ccd", preset, f"{state}.work", seed=summary["seed"])
os.makedirs(run.work, exist_ok=True)
t0 = time.time()
run.build()
run.settle()
run.rotation.angularVelocity = run.omega
O.run(int(rotation / O.dt), True)
O.save(state)
print(f"saved {state}: t = {O.time:.4f} s, {O.iter} steps, {time.time() - t0:.0f} s wall", flush=True)
