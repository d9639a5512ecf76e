"""Cost of Eq. 7's object-rolling engine on a steady drum bed, its settings side by side in one process (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x bench/speed/object_rolling_cost.py STATE [STEPS] [ROUNDS] [OUT.json] [VARIANTS] [OLD]

STATE: a saved paper-preset drum in steady rotation (made by bench/speed/drum_profile.py, or any drum run's
checkpoint). The variants, reloaded from STATE and interleaved ROUNDS times (so slow drifts of a shared
machine hit all of them), each 100 warm-up steps then STEPS timed steps:
- ``none``: YADE's engines only, the object-rolling PyRunner off (the step the overhead is measured on);
- ``hold10``: contact_model.ObjectRolling held 10 steps, demand with it (preset paper_object_rolling);
- ``hold1``: the same recomputed every step (preset paper_object_every_step);
- ``hold1_demand10``: torques every step, demand every 10 steps (preset paper_eq7);
- ``walk_every10``: the demand's walk over the contacts alone, every 10 steps, no torque (what of paper_eq7's
  engine cost is the walk; the rest, hold1_demand10 minus it, is applying the torques every step);
- with OLD, the path of a contact_model.py with the two earlier engines (e.g. ``git show
  0c87488:yade_scripts/contact_model.py > /tmp/old_contact_model.py``), its engines too: ``old_reference_every10``,
  ``old_reference_every1`` (apply_object_rolling_torques) and ``old_split_k10`` (its ObjectRolling), the same settings
  in that order.
VARIANTS: a comma list of them (default: none and the three new ones). Prints one JSON line per sample: ms per
step, the variant's overhead over ``none`` of the same round, YADE's engine timing (the object-rolling PyRunner's
own ms per step over the other engines' ms per step) and the engine's totals (torque applied and demanded over the
timed steps: an old and a new variant of the same settings start from the same state, so they agree to rounding);
OUT (default bench/speed/results/object_rolling.json): the samples, the medians of each variant, the load average before each
sample, machine and date. The torques use the centre point's mu_r; STATE may be a YADE-law bed (make bench's):
the engines' cost is their walk over the same contacts.
"""
import importlib.util
import json
import os
import platform
import statistics
import sys
import time

import yade.config
from yade import O

from analysis.study.run_files import write_text_atomic

import yade_scripts.contact_model as cm

state = sys.argv[1]
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 2
out_path = sys.argv[4] if len(sys.argv) > 4 else "bench/speed/results/object_rolling.json"
chosen = sys.argv[5].split(",") if len(sys.argv) > 5 else ["none", "hold10", "hold1", "hold1_demand10", "walk_every10"]
old = None
if len(sys.argv) > 6:                        # the two earlier engines, imported as module old_contact_model
    spec = importlib.util.spec_from_file_location("old_contact_model", sys.argv[6])
    old = sys.modules["old_contact_model"] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
MU_R = 0.125                     # the centre point's
NEW = {"hold10": (10, 10), "hold1": (1, 1), "hold1_demand10": (1, 10)}      # (hold, demand)
WALK = {"walk_every10": 10}                                                   # the demand alone, every N steps
OLD = {"old_reference_every10": ("_old.apply_object_rolling_torques({mu}, O.dt, 10)", 10),
       "old_reference_every1": ("_old.apply_object_rolling_torques({mu}, O.dt, 1)", 1),
       "old_split_k10": ("_old.object_rolling_step({mu}, O.dt, 10)", 1)}
chosen = sorted(chosen, key=lambda v: v != "none")      # the base first in every round
unknown = [v for v in chosen if v != "none" and v not in NEW and v not in WALK and not (old and v in OLD)]
if unknown:
    raise SystemExit(f"object_rolling_cost: variant {unknown[0]!r} (have: none, {', '.join([*NEW, *WALK])}"
                     f"{', ' + ', '.join(OLD) if old else '; the old_* ones need OLD'})")


def load(variant):
    """STATE with the variant's engine after the InteractionLoop; a function taking its totals since the last call."""
    O.load(state)
    O.engines = [e for e in O.engines if getattr(e, "label", "") != "object_rolling"]
    if variant in NEW:
        hold, demand = NEW[variant]
        settings = {"object_rolling_hold": hold, "object_rolling_demand": demand}
        cm.install_engine(settings, MU_R)
        return cm.engine_for(settings, MU_R).take_stats
    if variant in WALK:
        settings = {"object_rolling_hold": WALK[variant], "object_rolling_demand": WALK[variant]}
        cm.runner_after_interaction_loop(
            "object_rolling",
            f"import yade_scripts.contact_model as _cm; _cm.engine_for({settings!r}, {MU_R!r}).step(O.dt, apply=False)",
            WALK[variant])
        return cm.engine_for(settings, MU_R).take_stats
    if variant in OLD:
        old.bind_particles()
        command, period = OLD[variant]
        cm.runner_after_interaction_loop("object_rolling", "import old_contact_model as _old; " + command.format(mu=MU_R),
                                         period)
        return old.take_object_rolling_stats
    return dict


samples = []
for r in range(1, rounds + 1):
    base = None
    for variant in chosen:
        load_before = open("/proc/loadavg").read().split()[:3]
        take = load(variant)
        O.run(100, True)
        O.timingEnabled = True
        for e in O.engines:
            e.execTime = 0
        take()
        t0 = time.perf_counter()
        O.run(steps, True)
        ms = 1e3 * (time.perf_counter() - t0) / steps
        totals = take()
        O.timingEnabled = False
        engine_ms = {(e.label or type(e).__name__): e.execTime / 1e6 / steps for e in O.engines}
        base = ms if variant == "none" else base
        samples.append({"bench": "object_rolling_cost", "variant": variant, "round": r, "steps": steps,
                        "ms_per_step": ms, "overhead_vs_none": ms / base - 1.0 if base else None,
                        "engine_ms_per_step": engine_ms,
                        "object_rolling_share": engine_ms.get("object_rolling", 0.0)
                        / max(sum(v for k, v in engine_ms.items() if k != "object_rolling"), 1e-12),
                        "engine_totals": totals,
                        "threads": int(os.environ.get("OMP_NUM_THREADS", "1")), "state": os.path.basename(state),
                        "load_before": load_before})
        print(json.dumps(samples[-1]), flush=True)


def median(key, variants):
    values = {v: [s[key] for s in samples if s["variant"] == v and s[key] is not None] for v in variants}
    return {v: statistics.median(x) for v, x in values.items() if x}


torqued = [v for v in chosen if v != "none"]
summary = {"what": "object-rolling engines' cost per step on one steady drum bed, interleaved in one process",
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(), "cpu": platform.processor(),
           "cores": os.cpu_count(), "yade_version": str(yade.config.version), "steps_per_sample": steps,
           "rounds": rounds, "mu_r": MU_R, "variants": chosen,
           "old_engines_from": sys.argv[6] if old else None,
           "load_before_samples": [s["load_before"] for s in samples],
           "median_ms_per_step": median("ms_per_step", chosen),
           "median_overhead_vs_none": median("overhead_vs_none", torqued),
           # the engine's own time over the other engines' in the same steps (YADE's timing): robust to a
           # machine whose speed drifts between samples, unlike the wall-time ratio above
           "median_engine_over_yade_step": median("object_rolling_share", torqued),
           "applied_Nm_per_round": {v: [s["engine_totals"].get("applied_Nm") for s in samples if s["variant"] == v]
                                    for v in torqued},
           "samples": samples}
write_text_atomic(out_path, json.dumps(summary, indent=1) + "\n")
print(json.dumps({k: summary[k] for k in ("median_ms_per_step", "median_overhead_vs_none",
                                          "median_engine_over_yade_step", "applied_Nm_per_round")}))
