"""Cost of the paper-preset drum step against the number of particles (a YADE script).

    yade_scripts/yade_job.py --threads=N -x bench/speed/drum_scaling.py STATE_DIR SIZES STEPS build|time

The centre-point drum (paper preset, G = 6 MPa) with n clumps in a drum of the paper's diameter whose
length grows with n (L = 0.1 m x n / 627), so every size has the paper's fill level and cross-section:
the cost per particle is measured on the same bed, not on a fuller drum.
``build``: for each n of SIZES (comma list) without a cached state, fill, settle and turn the drum for
0.4 s, then save the scene to STATE_DIR/drum_<n>.yade.gz (slow; may run on a loaded machine).
``time``: for each n, load the state, 200 warm-up steps, then STEPS timed steps with YADE's engine
timing; one JSON line per size: ms per step, sphere-steps per second, simulated seconds per wall
second, interactions held / real, each engine's share. Units: SI, times in wall seconds.
"""
import json
import os
import sys
import time

from yade import O

from yade_scripts.drum_run import DrumRun

PAPER_N, PAPER_L = 627, 0.1
CENTRE = dict(shear_modulus=6e6, restitution=0.5, static_friction=0.5, rolling_friction=0.125,
              interface_energy=0.06, poisson_ratio=0.25, run=27, description="scaling")

args = sys.argv[1:]
if len(args) != 4 or args[3] not in ("build", "time"):
    raise SystemExit("usage: drum_scaling.py STATE_DIR SIZES STEPS build|time")
state_dir, steps, mode = args[0], int(args[2]), args[3]
try:
    sizes = [int(v) for v in args[1].split(",")]
except ValueError:
    raise SystemExit(f"drum_scaling: SIZES {args[1]!r}: expected integers such as 150,300,627") from None
os.makedirs(state_dir, exist_ok=True)


def state_path(n: int) -> str:
    return os.path.join(state_dir, f"drum_{n}.yade.gz")


for n in sizes:
    if mode == "build":
        if os.path.exists(state_path(n)):
            continue
        t0 = time.time()
        run = DrumRun(CENTRE, "studies/acerola_ccd", "paper", os.path.join(state_dir, f"run_{n}"), seed=20260613)
        run.preset = dict(run.preset, n_particles=n, drum_length=PAPER_L * n / PAPER_N)
        os.makedirs(run.work, exist_ok=True)
        run.build()
        run.settle()
        run.rotation.angularVelocity = run.omega
        O.run(int(0.4 / O.dt), True)
        O.save(state_path(n) + ".tmp.yade.gz")
        os.replace(state_path(n) + ".tmp.yade.gz", state_path(n))
        print(json.dumps({"built": n, "drum_length": run.drum_l, "wall_s": time.time() - t0}), flush=True)
        continue
    O.load(state_path(n))
    O.run(200, True)
    O.timingEnabled = True
    for e in O.engines:
        e.execTime = 0
    n_spheres = sum(1 for b in O.bodies if b.isClumpMember)
    t0 = time.time()
    O.run(steps, True)
    wall = time.time() - t0
    total = sum(e.execTime for e in O.engines) or 1
    print(json.dumps({
        "n_clumps": sum(1 for b in O.bodies if b.isClump), "n_spheres": n_spheres,
        "threads": int(os.environ.get("OMP_NUM_THREADS", "1")), "steps": steps,
        "ms_per_step": 1e3 * wall / steps, "sphere_steps_per_s": n_spheres * steps / wall,
        "sim_s_per_wall_s": steps * O.dt / wall, "dt": O.dt,
        "interactions": len(O.interactions), "real": O.interactions.countReal(),
        "engine_share": {(e.label or type(e).__name__): round(e.execTime / total, 4) for e in O.engines},
    }), flush=True)
