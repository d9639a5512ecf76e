"""False-positive rate and power curves of ``analysis.stats.diagnosis`` on generated CCD data.

  PYTHONPATH=. /usr/bin/python3 bench/validation/diagnose_fpr.py [--seeds 500] [--power-seeds 40] [--out bench/validation/diagnose_false_positive.json]

False positives: pure noise (random DEM-size quadratic + N(0, 1) deg) on the paper's
design (k=5, 2^(5-1) E=ABCD core, 2 centre points, 28 runs) for ``--seeds`` seeds, and
on k=2,3,4,6 for a quarter as many; any effect other than ``none`` is a false positive.
Power: injected effects of size S noise SDs (noise 1 deg); "correct" = the right kind
and factor(s) (and run, for outliers); "any" = any effect claimed.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from multiprocessing import Pool

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from analysis.stats.datagen import generate  # noqa: E402
from analysis.stats.diagnosis import diagnose  # noqa: E402

N_MC = 1000
FACTORS5 = ["x1", "x2", "x3", "x4", "x5"]

# (label, k, kind, sizes [noise SD], extra axial, level, note)
POWER = [
    ("cubic", 5, "cubic", [0.5, 1.0, 1.5, 2.0, 3.0], (), None, "size * xf^3, xf cycles x1..x5"),
    ("outlier", 5, "outlier", [3.0, 5.0, 7.0, 9.0, 12.0], (), None, "size added to one random run"),
    ("run_order", 5, "run_order", [2.0, 4.0, 6.0, 8.0], (), None, "linear drift of size over the shuffled run order"),
    ("threshold_ccd", 5, "threshold", [10.0, 20.0, 40.0], (), 0.0,
     "size * max(0, -xf) on the plain CCD (5 levels): its only non-quadratic part is shared by all factors"),
    ("threshold_7level", 5, "threshold", [5.0, 10.0, 20.0, 30.0], (0.5,), 0.0,
     "size * max(0, -xf), CCD plus axial points at +-0.5 (7 levels per factor, 38 runs)"),
    ("aliased_k6", 6, "aliased", [0.5, 1.0, 1.5, 2.0], (), None,
     "size * xa*xb*xc on the k=6 CCD (2^(6-1) F=ABCDE): aliased with the complementary 3-factor interaction"),
]


def _one(job: tuple) -> dict:
    label, k, kind, size, extra, level, seed = job
    facs = [f"x{i + 1}" for i in range(k)]
    factor = None
    if kind in ("cubic", "threshold"):
        factor = facs[seed % k]
    elif kind == "aliased":
        i = seed % k
        factor = ":".join(facs[(i + j) % k] for j in range(3))
    df, inj = generate(k, kind, factor, -size if kind == "threshold" else size, 1.0, seed,
                       level=level, extra_axial=extra)
    r = diagnose(df, n_mc=N_MC, seed=10_000_000 + seed)
    e = r["effect"]
    got = e["kind"]
    if kind == "none":
        ok = got == "none"
    elif kind == "outlier":
        ok = got == "outlier" and e.get("runs") == [inj.run]
    elif kind == "aliased":
        ok = got in ("aliased", "interaction") and (set(e["factors"]) == set(inj.factors)
                                                    or any(set(a.split(":")) == set(inj.factors)
                                                           for a in e.get("aliased_with", [])))
    else:
        ok = got == kind and e.get("factors") == inj.factors
    return {"label": label, "k": k, "size": size, "seed": seed, "kind": got, "correct": bool(ok),
            "loo_drop": r["baseline"]["loo_rmse"] - r["augmented"]["loo_rmse"]}


def _wilson(x: int, n: int, z: float = 1.96) -> list[float]:
    p = x / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return [round(c - h, 4), round(c + h, 4)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=500)
    ap.add_argument("--power-seeds", type=int, default=40)
    ap.add_argument("--procs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default="bench/validation/diagnose_false_positive.json")
    a = ap.parse_args()
    t0 = time.time()
    jobs = [("none", 5, "none", 0.0, (), None, s) for s in range(a.seeds)]
    for k in (2, 3, 4, 6):
        jobs += [(f"none_k{k}", k, "none", 0.0, (), None, s) for s in range(a.seeds // 4)]
    for label, k, kind, sizes, extra, level, _ in POWER:
        jobs += [(label, k, kind, S, extra, level, s) for S in sizes for s in range(a.power_seeds)]
    with Pool(a.procs) as pool:
        res = pool.map(_one, jobs, chunksize=8)
    out: dict = {"alpha": 0.05, "noise_sd_deg": 1.0, "n_mc": N_MC,
                 "base": "random quadratic: intercept 54, linear U(-4,4), squares U(-3,3), interactions U(-1,1) deg",
                 "false_positive": {}, "power": {}}
    for label in ["none"] + [f"none_k{k}" for k in (2, 3, 4, 6)]:
        rs = [r for r in res if r["label"] == label]
        fp = sum(r["kind"] != "none" for r in rs)
        kinds: dict[str, int] = {}
        for r in rs:
            if r["kind"] != "none":
                kinds[r["kind"]] = kinds.get(r["kind"], 0) + 1
        out["false_positive"][label if label != "none" else "k5_paper_design"] = {
            "k": rs[0]["k"], "seeds": len(rs), "false_positives": fp, "rate": round(fp / len(rs), 4),
            "wilson95": _wilson(fp, len(rs)), "by_kind": kinds}
    for label, k, kind, sizes, extra, level, note in POWER:
        rows = []
        for S in sizes:
            rs = [r for r in res if r["label"] == label and r["size"] == S]
            rows.append({"size_sd": S, "seeds": len(rs), "correct": round(sum(r["correct"] for r in rs) / len(rs), 3),
                         "any_claim": round(sum(r["kind"] != "none" for r in rs) / len(rs), 3),
                         "reported": {kk: sum(r["kind"] == kk for r in rs) for kk in sorted({r["kind"] for r in rs})}})
        out["power"][label] = {"k": k, "injected": note, "curve": rows}
    out["seconds"] = round(time.time() - t0, 1)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=1)
    print(json.dumps(out["false_positive"], indent=1))
    for lab, v in out["power"].items():
        print(lab, [(r["size_sd"], r["correct"], r["any_claim"]) for r in v["curve"]])
    return 0


if __name__ == "__main__":
    sys.exit(main())
