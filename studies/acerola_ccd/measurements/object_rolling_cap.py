"""Eq. 7's demand against the object-rolling engine's cap, on a steady object-rolling drum bed (a YADE script).

    yade_scripts/yade_job.py -x studies/acerola_ccd/measurements/object_rolling_cap.py STATE MU_R OUT.json [SAMPLES] [EVERY] [DEMAND]

STATE: a saved drum in steady rotation with ``rolling_model = "object"`` (its PyRunner's period is the hold
interval EVERY unless given; DEMAND, the steps between demand updates, defaults to EVERY: the engine of preset
paper_object_rolling at 10). The scene then runs contact_model.ObjectRolling at (EVERY, DEMAND). From it, SAMPLES times (default 20, each after 50 steps of the saved scene's own dynamics), per
particle in contact:
- demand D = mu_r sum_c R_c |Fn_c| [N m] (R_c: contact point to the clump's centre of mass), split into
  particle-particle and wall contacts;
- the engine's cap C_N = I_min |omega| / (N dt) for N = 1 and the scene's hold interval EVERY;
- the contact torque on the particle along its spin, M = (sum_m (x_m - X) x F_m + T_m) . omega_hat, the
  other contacts' share that holds a braked particle (its own held torque excluded);
and writes, overall and by depth below the fitted free surface (in particle diameters): the share of
particles at the cap, the applied / demanded torque, and the wall's share of the demand. SI units.
"""
import json
import sys

import numpy as np
from yade import O, Sphere

from analysis.model import angle as angle_mod

state, mu_r, out_path = sys.argv[1], float(sys.argv[2]), sys.argv[3]
samples = int(sys.argv[4]) if len(sys.argv) > 4 else 20
O.load(state)
runner = next((e for e in O.engines if getattr(e, "label", "") == "object_rolling"), None)
every = int(sys.argv[5]) if len(sys.argv) > 5 else int(runner.iterPeriod)
settings = {"object_rolling_hold": every, "object_rolling_demand": int(sys.argv[6]) if len(sys.argv) > 6 else every}
import yade_scripts.contact_model as cm  # noqa: E402
cm.install_engine(settings, mu_r)         # the saved runner runs the engine of these settings
cm.ensure_engine(settings, mu_r)          # held torques are not in the saved scene: put back
clumps = [b.id for b in O.bodies if b is not None and b.isClump]
members = {c: list(O.bodies[c].shape.members.keys()) for c in clumps}
d_p = 7.83e-3
edges = np.array([0, 1, 2, 4, 8, 100.0])   # depth bins, particle diameters
rows = []
for k in range(samples):
    O.run(50, True)
    pp, pw = {}, {}
    for i in O.interactions.all(True):
        cpt, fn = i.geom.contactPoint, i.phys.normalForce.norm()
        ids = (i.id1, i.id2)
        wall = any(not isinstance(O.bodies[b].shape, Sphere) for b in ids)
        for b in ids:
            body = O.bodies[b]
            if not isinstance(body.shape, Sphere):
                continue
            c = body.clumpId
            acc = pw if wall else pp
            acc[c] = acc.get(c, 0.0) + (cpt - O.bodies[c].state.pos).norm() * fn
    pts = np.array([O.bodies[m].state.pos for c in clumps for m in members[c]])
    rad = np.array([O.bodies[m].shape.radius for c in clumps for m in members[c]])
    fs = angle_mod.free_surface_angle(pts, rad, 0.05, axis="y")
    p0 = np.array(fs["line"]["point"])
    u = np.array(fs["line"]["direction"]); u[1] = 0.0; u /= np.linalg.norm(u)
    nrm = np.array([-u[2], 0.0, u[0]])
    if nrm[2] < 0:
        nrm = -nrm
    for c in set(pp) | set(pw):
        st = O.bodies[c].state
        w = np.array(st.angVel)
        wn = float(np.linalg.norm(w))
        if wn == 0.0:
            continue
        what = w / wn
        X = np.array(st.pos)
        tq = np.zeros(3)
        for m in members[c]:
            tq += np.cross(np.array(O.bodies[m].state.pos) - X, np.array(O.forces.f(m))) + np.array(O.forces.t(m))
        inertia = min(st.inertia)
        dem_pp, dem_pw = mu_r * pp.get(c, 0.0), mu_r * pw.get(c, 0.0)
        rows.append({"sample": k, "depth_dp": float(-(X - p0) @ nrm) / d_p, "omega": wn,
                     "demand": dem_pp + dem_pw, "demand_wall": dem_pw,
                     "cap_1": inertia * wn / O.dt, "cap_every": inertia * wn / (every * O.dt),
                     "contact_torque_along_spin": float(tq @ what)})
    print(f"sample {k + 1}/{samples}: t = {O.time:.4f} s, {len(rows)} particle rows", flush=True)


def stats(sel):
    d = np.array([r["demand"] for r in sel])
    out = {"n": len(sel)}
    if not len(sel):
        return out
    for key in ("cap_1", "cap_every"):
        c = np.array([r[key] for r in sel])
        out[key] = {"share_capped": float(np.mean(c < d)), "applied_over_demanded": float(np.minimum(c, d).sum() / d.sum())}
    m = np.array([r["contact_torque_along_spin"] for r in sel])
    ce = np.array([r["cap_every"] for r in sel])
    out["cap_every_plus_contact"] = {"share_capped": float(np.mean(ce + np.maximum(m, 0) < d)),
                                     "applied_over_demanded": float(np.minimum(ce + np.maximum(m, 0), d).sum() / d.sum())}
    out["wall_share_of_demand"] = float(sum(r["demand_wall"] for r in sel) / d.sum())
    out["median_demand_Nm"] = float(np.median(d))
    out["median_omega"] = float(np.median([r["omega"] for r in sel]))
    out["median_contact_torque_over_demand"] = float(np.median(m / d))
    return out


res = {"state": state, "mu_r": mu_r, "every": every, "dt": O.dt, "time_s": O.time, "samples": samples,
       "all": stats(rows),
       "by_depth_dp": {f"{edges[j]:g}-{edges[j + 1]:g}": stats([r for r in rows if edges[j] <= r["depth_dp"] < edges[j + 1]])
                       for j in range(len(edges) - 1)},
       "above_surface": stats([r for r in rows if r["depth_dp"] < 0])}
text = json.dumps(res, indent=1)
print(text)
with open(out_path, "w", encoding="utf-8") as f:
    f.write(text + "\n")
