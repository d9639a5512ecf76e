"""Medians and growth of the drum step's cost with particle count (plain Python, no YADE).

    scaling_summary.py --samples SAMPLES.jsonl --out DIR     -> DIR/scaling.json, DIR/scaling.png

Samples are bench/speed/drum_scaling.py's 'time' lines (one per size, thread count and round). The growth
exponent b of ms_per_step ~ a n^b is the least-squares slope in log-log over the sizes (b = 1: linear).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

from analysis.study.run_files import write_text_atomic   # run with PYTHONPATH=. (bench/speed/run_scaling.sh)


def aggregate(samples: list[dict]) -> dict:
    groups: dict = {}
    for s in samples:
        groups.setdefault((int(s["threads"]), int(s["n_clumps"])), []).append(s)
    rows = []
    for (th, n), ss in sorted(groups.items()):
        ms = statistics.median(s["ms_per_step"] for s in ss)
        rows.append({"threads": th, "n_clumps": n, "n_spheres": ss[0]["n_spheres"], "n_samples": len(ss),
                     "ms_per_step_median": ms, "ms_per_step_all": [round(s["ms_per_step"], 3) for s in ss],
                     "us_per_clump_step": 1e3 * ms / n,
                     "sphere_steps_per_s": ss[0]["n_spheres"] / (ms * 1e-3),
                     "sim_s_per_wall_s": ss[0]["dt"] / (ms * 1e-3), "dt": ss[0]["dt"],
                     "interactions": ss[0]["interactions"], "real": ss[0]["real"],
                     "ns_per_held_interaction": 1e6 * ms / ss[0]["interactions"],
                     "engine_share": ss[0]["engine_share"]})
    growth = {}
    for th in sorted({r["threads"] for r in rows}):
        rr = [r for r in rows if r["threads"] == th]
        if len(rr) >= 2:
            b, _ = np.polyfit(np.log([r["n_clumps"] for r in rr]), np.log([r["ms_per_step_median"] for r in rr]), 1)
            growth[str(th)] = {"exponent": float(b), "sizes": [r["n_clumps"] for r in rr]}
    speedup = {}
    for n in sorted({r["n_clumps"] for r in rows}):
        one = [r for r in rows if r["n_clumps"] == n and r["threads"] == 1]
        two = [r for r in rows if r["n_clumps"] == n and r["threads"] == 2]
        if one and two:
            speedup[str(n)] = one[0]["ms_per_step_median"] / two[0]["ms_per_step_median"]
    return {"rows": rows, "growth_exponent": growth, "two_thread_speedup": speedup}


def figure(res: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for th, mk in ((1, "o-"), (2, "s--")):
        rr = [r for r in res["rows"] if r["threads"] == th]
        if not rr:
            continue
        n = [r["n_clumps"] for r in rr]
        g = res["growth_exponent"].get(str(th), {}).get("exponent")
        a.loglog(n, [r["ms_per_step_median"] for r in rr], mk, label=f"{th} thread{'s' if th > 1 else ''}"
                 + (f" (slope {g:.2f})" if g is not None else ""))
        b.semilogx(n, [r["us_per_clump_step"] for r in rr], mk, label=f"{th} thread{'s' if th > 1 else ''}")
    for ax in (a, b):
        ax.axvline(627, color="0.7", lw=0.8, ls=":")
        ax.set_xlabel("clumps (12 spheres each; drum length grows with the count)")
        ax.legend(fontsize=8)
    a.set_ylabel("ms per step (median)")
    b.set_ylabel("us per clump per step")
    a.set_title("YADE drum step cost vs particle count", fontsize=10)
    b.set_title("cost per particle (dotted: the paper's 627)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", required=True)
    ap.add_argument("--out", required=True, help="folder for scaling.json and scaling.png")
    a = ap.parse_args()
    with open(a.samples, encoding="utf-8") as f:
        samples = [json.loads(line) for line in f if line.strip()]
    if not samples:
        raise SystemExit(f"scaling_summary: {a.samples}: no samples")
    res = {"what": "paper-preset YADE drum at the centre point, steady rotation, n clumps in a drum of the paper's "
                   "diameter and length 0.1 m x n / 627 (the paper's bed at every size)",
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": f"{platform.machine()} {os.cpu_count()} cores",
           "host": platform.node(), **aggregate(samples), "samples": samples}
    os.makedirs(a.out, exist_ok=True)
    write_text_atomic(os.path.join(a.out, "scaling.json"), json.dumps(res, indent=1))
    figure(res, os.path.join(a.out, "scaling.png"))
    for r in res["rows"]:
        print(f"{r['threads']} thr {r['n_clumps']:5d} clumps: {r['ms_per_step_median']:.2f} ms/step, "
              f"{r['us_per_clump_step']:.2f} us/clump/step, {r['sphere_steps_per_s'] / 1e6:.2f} M sphere-steps/s, "
              f"{r['ns_per_held_interaction']:.0f} ns per held interaction")
    print("growth exponents:", {k: round(v["exponent"], 2) for k, v in res["growth_exponent"].items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
