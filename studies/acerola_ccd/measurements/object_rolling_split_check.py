"""The split setting of the object-rolling engine (demand every K = 10 steps, preset paper_eq7) against the engine
recomputed every step (preset paper_object_every_step), from one steady object-rolling drum bed (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x studies/acerola_ccd/measurements/object_rolling_split_check.py STATE MU_R OUT.json [STEPS]

For each setting (contact_model.ObjectRolling at hold 1 and demand 1, then demand 10) the state is reloaded and
run STEPS steps; printed and written: the engine's applied and demanded torque summed over the steps, the share
of updates at the cap, and the particles' mean spin and the bed's angular momentum about the drum axis at the end.
(bench/object_rolling_split_check_run24.json was made by two separate engines, the reference
apply_object_rolling_torques at every step and the split ObjectRolling, now one engine at two settings: their names
are kept as its keys.)
"""
import json
import sys

import numpy as np
from yade import O

import yade_scripts.contact_model as cm

state, mu_r, out_path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
steps = int(sys.argv[4]) if len(sys.argv) > 4 else 400
res = {"state": state, "mu_r": mu_r, "steps": steps}
for name, demand in (("reference_every1", 1), ("split_k10", 10)):
    settings = {"object_rolling_hold": 1, "object_rolling_demand": demand}
    O.load(state)
    cm.install_engine(settings, mu_r)            # the saved runner (or a new one) running this setting
    cm.engine_for(settings, mu_r).take_stats()
    O.run(steps, True)
    st = cm.engine_for(settings, mu_r).take_stats()
    clumps = [b for b in O.bodies if b is not None and b.isClump]
    w = np.array([b.state.angVel for b in clumps])
    lz = sum(b.state.mass * (b.state.pos[2] * b.state.vel[0] - b.state.pos[0] * b.state.vel[2]) for b in clumps)
    res[name] = {"applied_Nm_sum": st["applied_Nm"], "demanded_Nm_sum": st["demanded_Nm"],
                 "share_capped": st["capped"] / st["particles"], "mean_spin_y": float(w[:, 1].mean()),
                 "mean_abs_spin": float(np.linalg.norm(w, axis=1).mean()), "bed_angular_momentum_y": float(lz)}
    print(name, res[name], flush=True)
r, s = res["reference_every1"], res["split_k10"]
res["split_over_reference"] = {k: s[k] / r[k] for k in r if r[k]}
print(json.dumps(res["split_over_reference"]))
with open(out_path, "w", encoding="utf-8") as f:
    f.write(json.dumps(res, indent=1) + "\n")
