"""Cost of the JKR cohesion engine (yade_scripts.jkr_cohesion) on a settled 627-clump drum bed, side by side
in one process (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x bench/speed/jkr_cost.py STATE build
    yade_scripts/yade_job.py --threads=1 -x bench/speed/jkr_cost.py STATE time [STEPS] [ROUNDS] [OUT.json]
    yade_scripts/yade_job.py --threads=1 -x bench/speed/jkr_cost.py STATE profile [REPEATS] [OUT.json]

``build``: the centre-point paper-preset drum (627 clumps x 12 spheres, G = 6 MPa, gamma = 0.06 J/m^2), filled
with a shorter settling between fill rounds (0.03 s instead of 0.08 s, to keep the build to a few minutes),
settled (the preset's rule), turned at 25 rpm for 0.1 s, saved to STATE. ``time``: the variants, each reloaded
from STATE with the drum turning and interleaved ROUNDS times, 100 warm-up steps then STEPS timed steps:
- ``yade_dmt``: the saved engines (YADE's Mindlin law with includeAdhesion, the study's current model);
- ``mindlin_no_adhesion``: the law without adhesion and with neverErase, no engine (the JKR variants' base);
- ``jkr``: that base + JkrCohesion with hysteresis (w = gamma, friction on the repulsive part);
- ``jkr_edem``: the same without hysteresis (pairs interact from 1.2 |delta_c| apart: detection factor set).
Prints one JSON line per sample: ms per step, the variant's wall-time ratio to ``yade_dmt`` of the same round,
YADE's engine timing (the JKR PyRunner's own ms per step over the other engines' ms per step), real
interactions and the engine's contact counts; OUT (default bench/speed/results/jkr_cost.json): the samples and medians.
``profile``: where a walk's time goes: STATE loaded (JKR base, hysteresis), then the walk over the real
interactions timed (process CPU ms per walk, REPEATS times, no stepping in between) with more and more of the
engine's work: the list alone, reading ids/overlap/phys, + the normal, + two O.forces.addF, + a
tangensOfFrictionAngle get and set, and JkrCohesion.step itself (whose friction set is then skipped: the
overlaps do not move); OUT default bench/speed/results/jkr_cost_profile.json.
"""
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import yade.config
from yade import O

from analysis.model import contact_params as cp
from analysis.model import jkr
from analysis.study.run_files import write_text_atomic

from yade_scripts import contact_model as cm
from yade_scripts import jkr_cohesion as jc

CENTRE = dict(shear_modulus=6e6, restitution=0.5, static_friction=0.5, rolling_friction=0.125,
              interface_energy=0.06, poisson_ratio=0.25, run=27, description="jkr_cost")
VARIANTS = ("yade_dmt", "mindlin_no_adhesion", "jkr", "jkr_edem")

args = sys.argv[1:]
if len(args) < 2 or args[1] not in ("build", "time", "profile"):
    raise SystemExit("usage: jkr_cost.py STATE build | STATE time [STEPS] [ROUNDS] [OUT.json] | STATE profile [N] [OUT]")
state, mode = args[0], args[1]

if mode == "build":
    from yade_scripts.drum_run import DrumRun
    t0 = time.time()
    work = state + ".run"
    run = DrumRun(CENTRE, "studies/acerola_ccd", "paper", work, seed=20261218)
    run.preset = dict(run.preset, fill_settle_time=0.03)
    os.makedirs(run.work, exist_ok=True)
    run.build()
    run.settle()
    run.rotation.angularVelocity = run.omega
    O.run(int(0.1 / O.dt), True)
    O.tags["jkr_cost_radius"] = repr(run.radius)
    O.save(state + ".tmp.yade.gz")
    os.replace(state + ".tmp.yade.gz", state)
    print(json.dumps({"built": state, "clumps": len(run.clumps), "radius": run.radius, "dt": O.dt,
                      "wall_s": time.time() - t0}), flush=True)
    raise SystemExit(0)

GAMMA = CENTRE["interface_energy"]
W = jkr.work_of_adhesion(GAMMA, "eq12")


def load(variant):
    O.load(state)
    jc.reset_engines()
    if variant == "yade_dmt":
        return
    r = float(O.tags["jkr_cost_radius"])
    e = cp.young_from_shear(CENTRE["shear_modulus"], CENTRE["poisson_ratio"])
    e_star = cp.effective_modulus(e, CENTRE["poisson_ratio"], e, CENTRE["poisson_ratio"])
    hysteresis = variant != "jkr_edem"
    jc.configure_scene(W, e_star, r / 2, 2 * r, hysteresis)
    if variant == "mindlin_no_adhesion":
        return
    cm.runner_after_interaction_loop(
        "jkr", f"import yade_scripts.jkr_cohesion as _jc; _jc.jkr_step({W!r}, {hysteresis!r}, 'repulsive')", 1)


def commit() -> str:
    """The checkout's commit (+ "-dirty" if yade_scripts/ or bench/ differ from it)."""
    def git(*a):
        return subprocess.run(["git", *a], capture_output=True, text=True).stdout.strip()
    dirty = git("status", "--porcelain", "yade_scripts", "bench/speed/jkr_cost.py", "analysis/model/jkr.py")
    return git("rev-parse", "--short", "HEAD") + ("-dirty" if dirty else "")



def profile(repeats: int, out_path: str) -> None:
    """The ``profile`` mode (see the module docstring)."""
    import gc

    load("mindlin_no_adhesion")
    O.run(20, True)
    eng = jc.JkrCohesion(W)
    eng.step()

    def cpu_ms(f):
        gc.disable()
        t0 = time.process_time()
        for _ in range(repeats):
            f()
        gc.enable()
        return 1e3 * (time.process_time() - t0) / repeats

    def walk(level):
        def run():
            add = O.forces.addF
            for i in O.interactions.all(True):
                a, b, g = i.id1, i.id2, i.geom
                g.penetrationDepth
                ph = i.phys
                ph.kno
                if level >= 1:
                    n = g.normal
                if level >= 2:
                    add(a, n * 0.0)
                    add(b, n * 0.0)
                if level >= 3:
                    ph.tangensOfFrictionAngle = ph.tangensOfFrictionAngle
        return run

    out = {"what": "CPU ms per walk over the real interactions of the settled bed, by how much of the JKR "
                   "engine's work it does (no stepping between walks)",
           "command": "yade_scripts/yade_job.py --threads=1 -x bench/speed/jkr_cost.py " + " ".join(sys.argv[1:]),
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(), "commit": commit(),
           "repeats": repeats,
           "real_interactions": len(O.interactions.all(True)),
           "load_before": open("/proc/loadavg").read().split()[:3],
           "cpu_ms_per_walk": {"list_only": cpu_ms(lambda: O.interactions.all(True)),
                               "read_ids_overlap_phys": cpu_ms(walk(0)), "+normal": cpu_ms(walk(1)),
                               "+two_addF": cpu_ms(walk(2)), "+tan_phi_get_set": cpu_ms(walk(3)),
                               "JkrCohesion.step": cpu_ms(eng.step)}}
    out["us_per_interaction"] = {k: 1e3 * v / out["real_interactions"] for k, v in out["cpu_ms_per_walk"].items()}
    write_text_atomic(out_path, json.dumps(out, indent=1) + "\n")
    print(json.dumps(out))


if mode == "profile":
    profile(int(args[2]) if len(args) > 2 else 40, args[3] if len(args) > 3 else "bench/speed/results/jkr_cost_profile.json")
    raise SystemExit(0)
steps = int(args[2]) if len(args) > 2 else 1000
rounds = int(args[3]) if len(args) > 3 else 2
out_path = args[4] if len(args) > 4 else "bench/speed/results/jkr_cost.json"


samples = []
for rnd in range(1, rounds + 1):
    base = None
    for variant in VARIANTS:
        load(variant)
        O.run(100, True)
        jc.take_stats()
        O.timingEnabled = True
        for e in O.engines:
            e.execTime = 0
        t0 = time.perf_counter()
        c0 = time.process_time()
        O.run(steps, True)
        ms = 1e3 * (time.perf_counter() - t0) / steps
        cpu_ms = 1e3 * (time.process_time() - c0) / steps
        O.timingEnabled = False
        engine_ms = {(e.label or type(e).__name__): e.execTime / 1e6 / steps for e in O.engines}
        base = ms if variant == "yade_dmt" else base
        st = jc.take_stats()
        calls = max(st["calls"], 1)
        samples.append({"bench": "jkr_cost", "variant": variant, "round": rnd, "steps": steps,
                        "ms_per_step": ms, "cpu_ms_per_step": cpu_ms, "ratio_to_yade_dmt": ms / base,
                        "engine_ms_per_step": engine_ms,
                        "jkr_share": engine_ms.get("jkr", 0.0)
                        / max(sum(v for k, v in engine_ms.items() if k != "jkr"), 1e-12),
                        "real_interactions": sum(1 for i in O.interactions if i.isReal),
                        "jkr_contacts_per_step": st["contacts"] / calls, "jkr_necks_per_step": st["necks"] / calls,
                        "jkr_broken": st["broken"], "walls_erased": st["erased_other"],
                        "threads": int(os.environ.get("OMP_NUM_THREADS", "1")), "state": os.path.basename(state),
                        "load_before": open("/proc/loadavg").read().split()[:3]})
        print(json.dumps(samples[-1]), flush=True)

summary = {"what": "JKR cohesion engine's cost per step on one settled 627-clump drum bed turning at 25 rpm, "
                   "interleaved in one process",
           "command": "yade_scripts/yade_job.py --threads=1 -x bench/speed/jkr_cost.py " + " ".join(sys.argv[1:]),
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(), "cores": os.cpu_count(),
           "commit": commit(), "yade_version": str(yade.config.version), "steps_per_sample": steps, "rounds": rounds,
           "gamma": GAMMA, "w": W,
           "median_ms_per_step": {v: statistics.median(s["ms_per_step"] for s in samples if s["variant"] == v)
                                  for v in VARIANTS},
           "median_ratio_to_yade_dmt": {v: statistics.median(s["ratio_to_yade_dmt"] for s in samples
                                                             if s["variant"] == v) for v in VARIANTS},
           # the engine's own time over the other engines' in the same steps (YADE's timing): robust to a
           # machine whose speed drifts between samples, unlike the wall-time ratio above
           "median_jkr_over_yade_step": {v: statistics.median(s["jkr_share"] for s in samples if s["variant"] == v)
                                         for v in ("jkr", "jkr_edem")},
           "samples": samples}
write_text_atomic(out_path, json.dumps(summary, indent=1) + "\n")
print(json.dumps({k: summary[k] for k in ("median_ms_per_step", "median_ratio_to_yade_dmt",
                                          "median_jkr_over_yade_step")}))
