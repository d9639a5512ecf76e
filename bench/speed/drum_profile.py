"""Profile the paper-preset drum at the centre point in steady rotation (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x bench/speed/drum_profile.py [STATE] [VERLET_FACTORS] [STEPS] [VARIANT]

Builds the centre-point scene (paper preset) once, settles it and turns the drum for 0.6 s, caching
the state in STATE (default /tmp/drum_profile_state.yade.gz); then for each Verlet factor (comma list,
in sphere radii) reloads that state, runs 300 steps to warm up and STEPS timed steps with YADE's
engine timing, and prints one JSON line per configuration: ms per step, interactions (all / real),
collider runs, and each engine's share of the time. VARIANT 'current' (default) is the drum as the study
runs it; 'no_facet_mask' switches the collider's self-interaction mask off, as the drum was before the
collision masks (the facets then hold potential facet-facet pairs): the 'before' of that speed change.
"""
import json
import os
import sys
import time

from yade import O, InsertionSortCollider, RotationEngine

from yade_scripts.drum_run import DrumRun

args = sys.argv[1:]
state = args[0] if args else "/tmp/drum_profile_state.yade.gz"
factors = [float(v) for v in (args[1] if len(args) > 1 else "0.1").split(",")]
steps = int(args[2]) if len(args) > 2 else 2000
variant = args[3] if len(args) > 3 else "current"
if variant not in ("current", "no_facet_mask"):
    raise SystemExit(f"drum_profile: variant {variant!r} (allowed: current, no_facet_mask)")
centre = dict(shear_modulus=6e6, restitution=0.5, static_friction=0.5, rolling_friction=0.125,
              interface_energy=0.06, poisson_ratio=0.25, run=27, description="profile")

if not os.path.exists(state):
    run = DrumRun(centre, "studies/acerola_ccd", "paper", "/tmp/drum_profile_run", seed=20260613)
    os.makedirs(run.work, exist_ok=True)
    run.build()
    run.settle()
    run.rotation.angularVelocity = run.omega
    O.run(int(0.6 / O.dt), True)
    O.save(state)

for f in factors:
    O.load(state)
    col = next(e for e in O.engines if isinstance(e, InsertionSortCollider))
    rot = next(e for e in O.engines if isinstance(e, RotationEngine))
    radius = min(b.shape.radius for b in O.bodies if b.isClumpMember)
    col.verletDist = f * radius
    if variant == "no_facet_mask":
        col.avoidSelfInteractionMask = 0
    O.run(300, True)
    O.timingEnabled = True
    for e in O.engines:
        e.execTime = 0
    n0 = col.numAction
    t0 = time.time()
    O.run(steps, True)
    wall = time.time() - t0
    total = sum(e.execTime for e in O.engines) or 1
    print(json.dumps({
        "variant": variant, "verlet_factor": f, "threads": int(os.environ.get("OMP_NUM_THREADS", "1")), "steps": steps,
        "ms_per_step": 1e3 * wall / steps, "sim_s_per_wall_s": steps * O.dt / wall,
        "wall_s_per_sim_s": wall / (steps * O.dt), "dt": O.dt,
        "interactions": len(O.interactions), "real": O.interactions.countReal(),
        "facet_facet": sum(1 for i in O.interactions.all(onlyReal=False)
                           if type(O.bodies[i.id1].shape).__name__ == "Facet" == type(O.bodies[i.id2].shape).__name__),
        "collider_runs": col.numAction - n0, "n_spheres": sum(1 for b in O.bodies if b.isClumpMember),
        "engine_share": {(e.label or type(e).__name__): round(e.execTime / total, 4) for e in O.engines},
    }), flush=True)
