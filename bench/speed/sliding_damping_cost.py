"""Cost of a damping engine on a turning 627-clump drum bed, with and without it side by side in one process (a
YADE script): the sliding-damping engine (yade_scripts.sliding_damping, preset tangential_damping = 'always'), with
ENGINE 'elastic' the normal-damping engine (yade_scripts.normal_damping, cap_normal_force = 'elastic'), or with
ENGINE 'capped' the capped-damping engine (yade_scripts.capped_damping, tangential_damping = 'capped').

    yade_scripts/yade_job.py --threads=1 -x bench/speed/sliding_damping_cost.py STATE [STEPS] [ROUNDS] [OUT.json]
        [ENGINE]

STATE: a drum run's checkpoint (e.g. runs/paper_eq7_slipdamp/runNN.partial/checkpoint-*.yade.bin.gz). If its drum
is not turning yet it is set turning at 25 rpm and run 0.2 s first (the contacts then slide as in the flow), and
that state is what every sample reloads. The variants, interleaved ROUNDS times: ``none`` (the engine's PyRunner
taken out: paper_eq7's step; for 'elastic' the law at betan = 0, for 'capped' at betas = 0 with the contacts'
friction scaled, whose cost is the law's) and ENGINE (the engine
every step), each 100 warm-up steps then STEPS timed steps. Prints one JSON line per sample: ms per step (wall), YADE's engine timing (the engine's own ms per step
over the other engines'), real interactions and the share of them the engine damped (clipped, for 'elastic'); OUT
(default bench/speed/results/sliding_damping.json, normal_damping.json or capped_damping.json): the samples and
medians.
"""
import json
import math
import os
import platform
import statistics
import sys
import time

import yade.config
from yade import O

from analysis.study.run_files import write_text_atomic
from yade_scripts import capped_damping as cd
from yade_scripts import normal_damping as nd
from yade_scripts import sliding_damping as sd

state = sys.argv[1]
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 500
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 2
which = sys.argv[5] if len(sys.argv) > 5 else "always"
NAME = {"always": "sliding", "elastic": "normal", "capped": "capped"}[which]
out_path = (sys.argv[4] if len(sys.argv) > 4 and sys.argv[4] != "-" else f"bench/speed/results/{NAME}_damping.json")
VARIANTS = ("none", which)
WARM = "/tmp/sliding_damping_cost_warm.yade.bin.gz"

O.load(state)
if which == "elastic":      # the state is a cap_normal_force = 'elastic' run's: its runner carries betan
    runner = next(e for e in O.engines if getattr(e, "label", "") == nd.LABEL)
    BETAN = nd.betan_of(runner)
    LABEL, install, engine, counted = nd.LABEL, (lambda: nd.install(BETAN)), (lambda: nd.engine(BETAN)), "clipped"
elif which == "capped":     # any run's state: its contacts carry betas; the law is set as the engine needs it in both
    BETAS = next(iter(O.interactions.all(True))).phys.betas
    if any(getattr(e, "label", "") == nd.LABEL for e in O.engines):
        sys.exit("sliding_damping_cost: ENGINE 'capped' needs a state without the normal-damping engine")
    O.engines = [e for e in O.engines if getattr(e, "label", "") != sd.LABEL]     # a slipdamp run's: paper_eq7's law
    cd.install(BETAS)
    LABEL, install, engine, counted = cd.LABEL, (lambda: cd.install(BETAS)), (lambda: cd.engine(BETAS)), "sliding"
else:
    LABEL, install, engine, counted = sd.LABEL, sd.install, sd.engine, "sliding"
rot = next(e for e in O.engines if e.label == "drum_rotation")
if rot.angularVelocity == 0.0:
    rot.angularVelocity = 25.0 * 2.0 * math.pi / 60.0
    install()
    O.run(int(round(0.2 / O.dt)), True)
O.save(WARM)


def load(variant: str) -> None:
    O.load(WARM)
    O.engines = [e for e in O.engines if getattr(e, "label", "") != LABEL]
    if variant != "none":
        install()


samples = []
for r in range(1, rounds + 1):
    for variant in VARIANTS:
        load(variant)
        O.run(100, True)
        engine().take_stats()
        O.timingEnabled = True
        for e in O.engines:
            e.execTime = 0
        t0 = time.perf_counter()
        O.run(steps, True)
        ms = 1e3 * (time.perf_counter() - t0) / steps
        O.timingEnabled = False
        engine_ms = {(e.label or type(e).__name__): e.execTime / 1e6 / steps for e in O.engines}
        own = engine_ms.get(LABEL, 0.0)
        st = engine().take_stats()
        samples.append({"variant": variant, "round": r, "steps": steps, "ms_per_step": ms,
                        "engine_ms_per_step": engine_ms,
                        "engine_over_rest": own / max(sum(v for k, v in engine_ms.items() if k != LABEL), 1e-12),
                        "real_interactions": len(O.interactions.all(True)),
                        "damped_share": st[counted] / st["contacts"] if st["contacts"] else None,
                        "load_before": open("/proc/loadavg").read().split()[:3]})
        print(json.dumps(samples[-1]), flush=True)


def median(key: str, variant: str):
    v = [s[key] for s in samples if s["variant"] == variant and s[key] is not None]
    return statistics.median(v) if v else None


summary = {"what": f"the {NAME}-damping engine's cost per step on one turning "
                   "drum bed, interleaved in one process",
           "command": "yade_scripts/yade_job.py --threads=1 -x bench/speed/sliding_damping_cost.py "
                      + " ".join(sys.argv[1:]),
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(), "cores": os.cpu_count(),
           "yade_version": str(yade.config.version), "steps_per_sample": steps, "rounds": rounds,
           "median_ms_per_step": {v: median("ms_per_step", v) for v in VARIANTS},
           "median_engine_over_rest": median("engine_over_rest", which),
           "median_damped_share": median("damped_share", which),
           "samples": samples}
summary[f"wall_ratio_{which}_over_none"] = summary["median_ms_per_step"][which] / summary["median_ms_per_step"]["none"]
write_text_atomic(out_path, json.dumps(summary, indent=1) + "\n")
print(json.dumps({k: summary[k] for k in ("median_ms_per_step", f"wall_ratio_{which}_over_none",
                                          "median_engine_over_rest", "median_damped_share")}))
