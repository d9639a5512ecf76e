"""The split engine (ObjectRolling: demand every K steps) against the reference engine recomputed every step,
from one steady object-rolling drum bed (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x studies/acerola_ccd/measurements/object_rolling_split_check.py STATE MU_R OUT.json [STEPS]

For each engine (reference every = 1; split K = 10) the state is reloaded and run STEPS steps; printed and
written: the engines' applied and demanded torque summed over the steps, the share of updates at the cap,
and the particles' mean spin and the bed's angular momentum about the drum axis at the end.
"""
import json
import sys

import numpy as np
from yade import O, PyRunner, InteractionLoop

import yade_scripts.contact_model as cm

state, mu_r, out_path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
steps = int(sys.argv[4]) if len(sys.argv) > 4 else 400
res = {"state": state, "mu_r": mu_r, "steps": steps}
for name, command in (("reference_every1", f"_cm.apply_object_rolling_torques({mu_r}, O.dt, 1)"),
                      ("split_k10", f"_cm.object_rolling_step({mu_r}, O.dt, 10)")):
    O.load(state)
    cm.bind_particles()
    engines = [e for e in O.engines if getattr(e, "label", "") != "object_rolling"]
    at = next(k for k, e in enumerate(engines) if isinstance(e, InteractionLoop)) + 1
    O.engines = engines[:at] + [PyRunner(command="import yade_scripts.contact_model as _cm; " + command,
                                         iterPeriod=1, label="object_rolling")] + engines[at:]
    cm.take_object_rolling_stats()
    O.run(steps, True)
    st = cm.take_object_rolling_stats()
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
