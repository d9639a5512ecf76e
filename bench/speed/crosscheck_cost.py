"""CPU time per step and per simulated second of YADE and LIGGGHTS on the same drum, measured in one sitting.

    /usr/bin/python3 bench/speed/crosscheck_cost.py --yade-state STATE --liggghts-dir DIR --run 28 [--steps 2000]
        [--rounds 2] [--nice 19] [--out bench/speed/results/crosscheck_cost.json]

YADE: bench/speed/drum_profile.py on STATE (a steady centre-point bed of the paper preset, YADE's own law; built by
``yade_scripts/yade_job.py -x bench/speed/drum_profile.py STATE 0.1 10``). LIGGGHTS: a turning segment of the
cross-check input of design run ``--run`` from the newest restart under DIR/restart/ (copied from a point's checkpoint
in its measuring phase; DIR also holds that point's drum.stl and clump.txt). Each code is run twice per round,
for 10 and for 10 + STEPS steps, and the CPU time (user + system, from the kernel's rusage of the child) of the
short run is subtracted from the long one's, so start-up, loading and warm-up cancel: what is left is the CPU
cost of STEPS steps on a steady bed, whatever the load of the machine (both at the same nice level, interleaved
round by round). One thread / one process each.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import platform
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from analysis.crosscheck import liggghts_input as li  # noqa: E402
from analysis.crosscheck.runner import LIGGGHTS, liggghts_version, restart_step  # noqa: E402
from analysis.paths import LAUNCHER, ROOT  # noqa: E402
from analysis.study.definition import load_study  # noqa: E402


def timed(args: list[str], cwd: str, env: dict | None = None) -> dict:
    t0 = time.time()
    with open(os.devnull, "wb") as null:
        p = subprocess.Popen(args, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=null)
        out = p.stdout.read().decode("utf-8", "replace")
        _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise SystemExit(f"crosscheck_cost: {' '.join(args)} exited {p.returncode}")
    return {"cpu_s": ru.ru_utime + ru.ru_stime, "wall_s": time.time() - t0, "stdout": out}


def yade(state: str, steps: int, nice: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = timed(["nice", "-n", str(nice), sys.executable, str(LAUNCHER), "--threads=1", "-x", "bench/speed/drum_profile.py",
               state, "0.1", str(steps)], str(ROOT), env)
    line = next(ln for ln in r["stdout"].splitlines() if ln.startswith("{"))
    r["profile"] = json.loads(line)
    return r


def liggghts(folder: str, case, steps: int, nice: int) -> dict:
    restarts = glob.glob(os.path.join(folder, "restart", "**", "r.*.bin"), recursive=True)   # restart/segNN/ too
    restart = max(restarts, key=restart_step)
    text = li.segment_input(case, restart_in=os.path.relpath(restart, folder), rotate=True, max_steps=steps,
                            restart_every=10 ** 9, dump_dir="dumps")
    with open(os.path.join(folder, "in.cost"), "w", encoding="utf-8") as f:
        f.write(text)
    os.makedirs(os.path.join(folder, "dumps"), exist_ok=True)
    return timed(["nice", "-n", str(nice), LIGGGHTS, "-in", "in.cost", "-log", "log.cost", "-screen", os.devnull],
                 folder)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--yade-state", required=True)
    ap.add_argument("--liggghts-dir", required=True)
    ap.add_argument("--run", type=int, default=28)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--nice", type=int, default=19)
    ap.add_argument("--out", default="bench/speed/results/crosscheck_cost.json")
    a = ap.parse_args()
    case = li.make_case(load_study(ROOT / "studies" / "acerola_ccd"), a.run)
    rounds = []
    for k in range(a.rounds):
        load = open("/proc/loadavg").read().split()[:3]
        y0, y1 = yade(a.yade_state, 10, a.nice), yade(a.yade_state, 10 + a.steps, a.nice)
        g0, g1 = liggghts(a.liggghts_dir, case, 10, a.nice), liggghts(a.liggghts_dir, case, 10 + a.steps, a.nice)
        dt_y = y1["profile"]["dt"]
        r = {"round": k + 1, "load_before": load, "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
             "yade_cpu_ms_per_step": 1e3 * (y1["cpu_s"] - y0["cpu_s"]) / a.steps,
             "liggghts_cpu_ms_per_step": 1e3 * (g1["cpu_s"] - g0["cpu_s"]) / a.steps,
             "yade_dt": dt_y, "liggghts_dt": case.dt,
             "yade_wall_ms_per_step_inside": y1["profile"]["ms_per_step"],
             "raw": {"yade": [y0["cpu_s"], y1["cpu_s"], y0["wall_s"], y1["wall_s"]],
                     "liggghts": [g0["cpu_s"], g1["cpu_s"], g0["wall_s"], g1["wall_s"]]}}
        r["yade_cpu_s_per_sim_s"] = r["yade_cpu_ms_per_step"] * 1e-3 / dt_y
        r["liggghts_cpu_s_per_sim_s"] = r["liggghts_cpu_ms_per_step"] * 1e-3 / case.dt
        r["ratio_per_step"] = r["yade_cpu_ms_per_step"] / r["liggghts_cpu_ms_per_step"]
        r["ratio_per_sim_s"] = r["yade_cpu_s_per_sim_s"] / r["liggghts_cpu_s_per_sim_s"]
        print(json.dumps({k2: v for k2, v in r.items() if k2 != "raw"}), flush=True)
        rounds.append(r)
    med = {k: statistics.median(r[k] for r in rounds) for k in
           ("yade_cpu_ms_per_step", "liggghts_cpu_ms_per_step", "yade_cpu_s_per_sim_s", "liggghts_cpu_s_per_sim_s",
            "ratio_per_step", "ratio_per_sim_s")}
    out = {"about": __doc__, "steps": a.steps, "rounds": rounds, "median": med, "nice": a.nice,
           "yade_case": "bench/speed/drum_profile.py: centre point, paper preset (YADE's own law), steady rotation",
           "liggghts_case": f"crosscheck input of design run {a.run} (cdt, SJKR matched), from a measuring-phase restart",
           "liggghts_version": liggghts_version(LIGGGHTS), "uname": " ".join(platform.uname()),
           "nproc": os.cpu_count(), "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
    print(json.dumps(med))
    return 0


if __name__ == "__main__":
    sys.exit(main())
