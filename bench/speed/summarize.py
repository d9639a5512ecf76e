"""Benchmark bookkeeping for bench/speed/run_bench.sh (plain Python, no YADE).

    summarize.py --peer-log LOG --procs P --round R --load "1.0 0.9 0.8"   -> one JSON sample line (stdout)
    summarize.py --samples SAMPLES.jsonl --out bench/speed/results/drum_vs_liggghts.json         -> medians and ratios

A LIGGGHTS sample is the peer's rotation phase: its log has one 'Loop time of T on P procs for N steps'
line per run command (fill, settle, then the rotation chunks); the first rotation chunk is spin-up, the
others are steady rotation and are the sample. Ratios are YADE / LIGGGHTS of medians (and, per step, of each round's
pair, measured minutes apart), so > 1 means YADE is slower; 'per step' compares the cost of one step, 'per simulated second' also counts the time steps
(YADE's dt is 20 % of the Rayleigh time of its own clump spheres, the peer's is fixed at 2.7e-5 s).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import sys
import time

from analysis.study.run_files import write_text_atomic   # run with PYTHONPATH=. (bench/speed/run_bench.sh)

LOOP_RE = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
PEER_DT = 2.7e-5
PEER_ROT_CHUNKS = 4


def peer_sample(log: str, procs: int, rnd: int, load: str) -> dict:
    """ms per step over the peer's steady rotation chunks (all but the first of the last four runs)."""
    loops = []
    with open(log, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = LOOP_RE.match(line)
            if m:
                loops.append((float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))))
    if len(loops) < PEER_ROT_CHUNKS:
        raise SystemExit(f"summarize: {log}: {len(loops)} 'Loop time' lines, expected >= {PEER_ROT_CHUNKS} "
                         "(did LIGGGHTS finish?)")
    steady = loops[-(PEER_ROT_CHUNKS - 1):]
    wall = sum(t for t, *_ in steady)
    steps = sum(n for _, _, n, _ in steady)
    return {"code": "liggghts", "threads": procs, "round": rnd, "load_before": load, "steps": steps,
            "ms_per_step": 1e3 * wall / steps, "wall_s_per_sim_s": wall / (steps * PEER_DT), "dt": PEER_DT,
            "atoms": steady[-1][3], "chunks_ms_per_step": [round(1e3 * t / n, 3) for t, _, n, _ in steady]}


def aggregate(samples: list[dict]) -> dict:
    """Medians per (code, threads) and the YADE / LIGGGHTS ratios at equal threads/processes."""
    groups: dict = {}
    for s in samples:
        v = s.get("variant", "current")
        groups.setdefault((s["code"] + ("" if v == "current" else f"_{v}"), int(s["threads"])), []).append(s)
    med = {}
    for (code, th), ss in sorted(groups.items()):
        med[f"{code}_{th}"] = {
            "n_samples": len(ss),
            "ms_per_step_median": statistics.median(s["ms_per_step"] for s in ss),
            "ms_per_step_all": [round(s["ms_per_step"], 3) for s in ss],
            "wall_s_per_sim_s_median": statistics.median(s["wall_s_per_sim_s"] for s in ss),
            "dt": ss[0]["dt"],
        }
    ratios = {}
    # "1_before_collision_masks": the same ratio for the code as it was before the masks, measured in this run
    for key, yade, peer in (("1", "yade_1", "liggghts_1"), ("2", "yade_2", "liggghts_2"),
                            ("1_before_collision_masks", "yade_no_facet_mask_1", "liggghts_1")):
        y, p = med.get(yade), med.get(peer)
        if y and p:
            ratios[key] = {"per_step": y["ms_per_step_median"] / p["ms_per_step_median"],
                           "per_simulated_second": y["wall_s_per_sim_s_median"] / p["wall_s_per_sim_s_median"]}
    by_round: dict = {}
    for s in samples:
        if s.get("variant", "current") == "current":
            by_round.setdefault((int(s["threads"]), s["round"]), {})[s["code"]] = s
    paired = {}
    for (th, rnd), pair in sorted(by_round.items()):
        if "yade" in pair and "liggghts" in pair:
            paired.setdefault(str(th), []).append(round(pair["yade"]["ms_per_step"] / pair["liggghts"]["ms_per_step"], 3))
    for th, r in ratios.items():
        r["per_step_each_round"] = paired.get(th, [])
    y1, y2 = med.get("yade_1"), med.get("yade_2")
    yb = med.get("yade_no_facet_mask_1")
    masks = ({"before_ms_per_step": yb["ms_per_step_median"], "after_ms_per_step": y1["ms_per_step_median"],
              "speedup": yb["ms_per_step_median"] / y1["ms_per_step_median"],
              "per_round": [round(b["ms_per_step"] / a["ms_per_step"], 3) for a, b in _pairs(samples, "no_facet_mask")]}
             if yb and y1 else None)
    profile = [{k: s[k] for k in ("variant", "threads", "round", "engine_share", "facet_facet", "interactions", "real", "collider_runs",
                                  "n_spheres") if k in s} for s in samples if s["code"] == "yade"]
    return {
        "what": "paper-preset YADE drum (centre point, steady rotation, 627 clumps x 12 spheres) vs the LIGGGHTS "
                "3.8.0 peer case of the same drum, interleaved in one run (bench/speed/run_bench.sh)",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": f"{platform.machine()} {os.cpu_count()} cores",
        "cpu": _cpu_model(), "yade": "2023.02a", "liggghts": "3.8.0 (Debian 12)",
        "medians": med, "ratio_yade_over_liggghts": ratios,
        "yade_two_thread_speedup": (y1["ms_per_step_median"] / y2["ms_per_step_median"]) if y1 and y2 else None,
        "yade_collision_masks": masks,
        "yade_profile": profile, "samples": samples,
    }


def _pairs(samples: list[dict], variant: str) -> list[tuple[dict, dict]]:
    """(current, variant) YADE 1-thread samples of the same round."""
    cur = {s["round"]: s for s in samples if s["code"] == "yade" and int(s["threads"]) == 1
           and s.get("variant", "current") == "current"}
    return [(cur[s["round"]], s) for s in samples if s["code"] == "yade" and s.get("variant") == variant
            and s["round"] in cur]


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer-log")
    ap.add_argument("--procs", type=int, default=1)
    ap.add_argument("--round", type=int, default=1)
    ap.add_argument("--load", default="")
    ap.add_argument("--samples")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    if a.peer_log:
        print(json.dumps(peer_sample(a.peer_log, a.procs, a.round, a.load)))
        return 0
    if not (a.samples and a.out):
        ap.error("give --peer-log, or --samples and --out")
    with open(a.samples, encoding="utf-8") as f:
        samples = [json.loads(line) for line in f if line.strip()]
    res = aggregate(samples)
    write_text_atomic(a.out, json.dumps(res, indent=1) + "\n")
    for th, r in res["ratio_yade_over_liggghts"].items():
        print(f"bench: {th} thread(s)/process(es): YADE / LIGGGHTS = {r['per_step']:.2f} per step, "
              f"{r['per_simulated_second']:.2f} per simulated second")
    print(f"bench: wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
