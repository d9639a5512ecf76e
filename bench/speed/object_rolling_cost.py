"""Cost of Eq. 7's object-rolling engines on a steady drum bed, side by side in one process (a YADE script).

    yade_scripts/yade_job.py --threads=1 -x bench/speed/object_rolling_cost.py STATE [STEPS] [ROUNDS] [OUT.json]

STATE: a saved paper-preset drum in steady rotation (made by bench/speed/drum_profile.py, or any drum run's
checkpoint). The variants, reloaded from STATE and interleaved ROUNDS times (so slow drifts of a shared
machine hit all of them), each 100 warm-up steps then STEPS timed steps:
- ``none``: YADE's engines only, the object-rolling PyRunner off (the step the overhead is measured on);
- ``reference_every10``: apply_object_rolling_torques held 10 steps (preset paper_object_rolling);
- ``reference_every1``: the same recomputed every step (preset paper_object_every_step);
- ``split_k10``: ObjectRolling, torques every step, demand every 10 steps (preset paper_eq7).
Prints one JSON line per sample: ms per step, the variant's overhead over ``none`` of the same round, and
YADE's engine timing (the object-rolling PyRunner's own ms per step over the other engines' ms per step);
OUT (default bench/speed/results/object_rolling.json): the samples, the median ms per step of each variant and the median
of its per-round overhead over ``none``, with machine and date. The torques use the centre point's mu_r;
STATE may be a YADE-law bed (make bench's): the engines' cost is their walk over the same contacts.
"""
import json
import os
import platform
import statistics
import sys
import time

import yade.config
from yade import O, PyRunner, InteractionLoop

from analysis.study.run_files import write_text_atomic

import yade_scripts.contact_model as cm

state = sys.argv[1]
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 2
out_path = sys.argv[4] if len(sys.argv) > 4 else "bench/speed/results/object_rolling.json"
MU_R = 0.125                     # the centre point's
VARIANTS = {"none": None,
            "reference_every10": (f"import yade_scripts.contact_model as _cm; _cm.apply_object_rolling_torques({MU_R}, O.dt, 10)", 10),
            "reference_every1": (f"import yade_scripts.contact_model as _cm; _cm.apply_object_rolling_torques({MU_R}, O.dt, 1)", 1),
            "split_k10": (f"import yade_scripts.contact_model as _cm; _cm.object_rolling_step({MU_R}, O.dt, 10)", 1)}


def load(variant):
    O.load(state)
    cm.bind_particles()
    engines = [e for e in O.engines if getattr(e, "label", "") != "object_rolling"]
    spec = VARIANTS[variant]
    if spec is not None:
        at = next(k for k, e in enumerate(engines) if isinstance(e, InteractionLoop)) + 1
        engines = engines[:at] + [PyRunner(command=spec[0], iterPeriod=spec[1], label="object_rolling")] + engines[at:]
    O.engines = engines


samples = []
for r in range(1, rounds + 1):
    base = None
    for variant in VARIANTS:
        load(variant)
        O.run(100, True)
        O.timingEnabled = True
        for e in O.engines:
            e.execTime = 0
        t0 = time.perf_counter()
        O.run(steps, True)
        ms = 1e3 * (time.perf_counter() - t0) / steps
        O.timingEnabled = False
        engine_ms = {(e.label or type(e).__name__): e.execTime / 1e6 / steps for e in O.engines}
        base = ms if variant == "none" else base
        samples.append({"bench": "object_rolling_cost", "variant": variant, "round": r, "steps": steps,
                        "ms_per_step": ms, "overhead_vs_none": ms / base - 1.0, "engine_ms_per_step": engine_ms,
                        "object_rolling_share": engine_ms.get("object_rolling", 0.0)
                        / max(sum(v for k, v in engine_ms.items() if k != "object_rolling"), 1e-12),
                        "threads": int(os.environ.get("OMP_NUM_THREADS", "1")), "state": os.path.basename(state),
                        "load_before": open("/proc/loadavg").read().split()[:3]})
        print(json.dumps(samples[-1]), flush=True)

summary = {"what": "object-rolling engines' cost per step on one steady drum bed, interleaved in one process",
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(), "cpu": platform.processor(),
           "cores": os.cpu_count(), "yade_version": str(yade.config.version), "steps_per_sample": steps,
           "rounds": rounds, "mu_r": MU_R,
           "median_ms_per_step": {v: statistics.median(s["ms_per_step"] for s in samples if s["variant"] == v)
                                  for v in VARIANTS},
           "median_overhead_vs_none": {v: statistics.median(s["overhead_vs_none"] for s in samples
                                                            if s["variant"] == v) for v in VARIANTS if v != "none"},
           # the engine's own time over the other engines' in the same steps (YADE's timing): robust to a
           # machine whose speed drifts between samples, unlike the wall-time ratio above
           "median_engine_over_yade_step": {v: statistics.median(s["object_rolling_share"] for s in samples
                                                                 if s["variant"] == v) for v in VARIANTS if v != "none"},
           "samples": samples}
write_text_atomic(out_path, json.dumps(summary, indent=1) + "\n")
print(json.dumps({k: summary[k] for k in ("median_ms_per_step", "median_overhead_vs_none",
                                          "median_engine_over_yade_step")}))
