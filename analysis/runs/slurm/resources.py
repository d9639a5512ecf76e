"""``--cpus-per-task``, ``--mem`` and ``--time`` of one array task, derived from what was measured here.

``sbatch`` lets the user override any of them without editing anything: its own environment variables
(SBATCH_TIMELIMIT, SBATCH_MEM_PER_NODE, ...) take precedence over ``#SBATCH`` lines.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

from analysis.model.contact_params import rayleigh_time
from analysis.study.presets import load_template
from analysis.study.request import Preset

# ---- measured on the 2-core Debian 12 VM (YADE 2023.02a, 2026-12-13), the basis of --time and --mem ----
# The code's cost: a step costs about the same per clump (contact detection and the contact law scale with the
# clumps). Measured on the slowest run so far, studies/acerola_ccd/runs/paper/run01 (its summary.json:
# wall_time_s 2572.6 for 97 170 steps of its n_particles 627 clumps, 1 thread, three YADE jobs sharing the two
# cores): 26.5 ms a step, 42.2 us a clump-step; the other measured runs are faster (9-23 ms a step).
STEP_S_PER_CLUMP = 2572.6 / 97170 / 627   # s of wall time per step and clump
STARTUP_S = 120.0                         # interpreter + YADE import + scene set-up, with margin
TIME_SAFETY = 1.25                        # on top of every phase running to its maximum
TIME_MIN_MINUTES = 5
# Peak resident memory, of studies/acerola_ccd jobs: 334 MB for a paper-preset job (627 clumps, VmHWM), 324 MB
# for a tiny-preset job (15 clumps, ru_maxrss): ~325 MB is the interpreter with YADE loaded, ~0.02 MB per clump (12 spheres and their contacts).
RSS_BASE_MB = 325.0
RSS_PER_CLUMP_MB = 0.02
MEM_FACTOR = 2.0
COLLECT_MEM = "2G"                        # results + report (pandas, statsmodels, matplotlib)
COLLECT_TIME = "0:30:00"


@dataclass
class Resources:
    cpus: int
    mem: str               # sbatch --mem value, e.g. '1024M'
    time_limit: str        # sbatch --time value, [D-]H:MM:SS
    time_why: str
    mem_why: str


def _hms(minutes: int) -> str:
    d, rest = divmod(int(minutes), 24 * 60)
    h, m = divmod(rest, 60)
    return f"{d}-{h:02d}:{m:02d}:00" if d else f"{h}:{m:02d}:00"


def resources(study, preset: Preset, shear_moduli: list[float], threads: int) -> Resources:
    """--cpus-per-task, --mem and --time of one array task of the resolved ``preset`` (the largest over the runs
    given by their shear moduli [Pa]: the stiffest run has the smallest time step, so the most steps)."""
    s = preset.settings
    template = load_template(os.path.join(study.directory, s["template"]))
    r_min = min(sph[3] for sph in template["spheres"])
    nu = float(study.material["poisson_ratio"])
    rho = float(study.material["real_density"])
    dt = s["dt_fraction"] * rayleigh_time(r_min, rho, max(shear_moduli), nu)
    t_max = (s["fill_rounds"] * s["fill_settle_time"] + s["settle_max_time"] + s["spinup_max_time"]
             + s["measure_max_time"])
    steps = t_max / dt
    step_s = STEP_S_PER_CLUMP * s["n_particles"]
    wall = TIME_SAFETY * steps * step_s + STARTUP_S
    minutes = max(TIME_MIN_MINUTES, 5 * math.ceil(wall / 300.0))
    mem_mb = 256 * math.ceil(MEM_FACTOR * (RSS_BASE_MB + RSS_PER_CLUMP_MB * s["n_particles"]) / 256)
    time_why = (f"every phase at its maximum ({t_max:.3g} s simulated) at the smallest dt ({dt:.3g} s) = "
                f"{steps:.3g} steps x {step_s * 1e3:.3g} ms per step ({s['n_particles']} clumps x "
                f"{STEP_S_PER_CLUMP * 1e6:.3g} us, the slowest measured, 1 thread) x {TIME_SAFETY} + "
                f"{STARTUP_S:.0f} s start-up = {wall / 60:.1f} min")
    mem_why = (f"{MEM_FACTOR:g} x ({RSS_BASE_MB:.0f} MB + {RSS_PER_CLUMP_MB} MB x {s['n_particles']} clumps); "
               f"measured peak 334 MB at 627 clumps, 324 MB at 15")
    return Resources(threads, f"{mem_mb}M", _hms(minutes), time_why, mem_why)
