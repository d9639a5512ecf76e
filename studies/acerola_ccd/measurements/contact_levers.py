"""Eq. 7's lever on the contacts of a steady drum bed (a YADE script).

    yade_scripts/yade_job.py -x studies/acerola_ccd/measurements/contact_levers.py STATE [OUT.json]

STATE: a saved paper-preset centre-point drum in steady rotation (bench/speed/drum_profile.py writes one, e.g.
/tmp/drum_bench/yade_state_<hash>.yade.gz from make bench). For every real contact and each clump member in
it, R_i = |contact point - centre of mass of the member's clump| (EDEM's lever of the rolling torque,
Eq. 7), and the normal force. Prints (and writes) the mean and normal-force-weighted R_i [mm] and their
ratios to the member radius, for particle-particle ('pp') and particle-wall ('pw') contacts: the factor
the 'particle' rolling lever (a constant, analysis.model.clump_shape.mean_surface_lever: 2.318) stands for.
"""
import json
import sys

import numpy as np
from yade import O, Sphere

O.load(sys.argv[1])
rows = []
for i in O.interactions:
    if not i.isReal:
        continue
    cp, fn = i.geom.contactPoint, i.phys.normalForce.norm()
    pp = all(isinstance(O.bodies[k].shape, Sphere) for k in (i.id1, i.id2))
    for bid in (i.id1, i.id2):
        b = O.bodies[bid]
        if isinstance(b.shape, Sphere) and b.isClumpMember:
            rows.append(("pp" if pp else "pw", (cp - O.bodies[b.clumpId].state.pos).norm(), fn, b.shape.radius))
kinds = np.array([r[0] for r in rows])
vals = np.array([r[1:] for r in rows], float)
radius = float(vals[0, 2])
out = {"state": sys.argv[1], "time_s": O.time, "member_radius_mm": 1e3 * radius}
for kind in ("pp", "pw", "all"):
    m = kinds == kind if kind != "all" else np.ones(len(kinds), bool)
    lever, force = vals[m, 0], vals[m, 1]
    out[kind] = {"n": int(m.sum()), "mean_R_mm": 1e3 * lever.mean(),
                 "force_weighted_R_mm": 1e3 * (lever * force).sum() / force.sum(),
                 "factor_mean": lever.mean() / radius, "factor_force_weighted": (lever * force).sum() / force.sum() / radius,
                 "R_percentiles_5_25_50_75_95_mm": [round(1e3 * x, 2) for x in np.percentile(lever, [5, 25, 50, 75, 95])]}
text = json.dumps(out, indent=1)
print(text)
if len(sys.argv) > 2:
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        f.write(text + "\n")
