"""The calibration step's own overhead against a YADE run (issue 24 target: under 1 % of a run's wall time).

On the committed paper_eq7 calibration (its ledger and every finished run of the preset), times what the loop
computes between two batches of runs: reading the run folders, the refit and the next proposal (a fresh set of
slots, so the arc is placed from scratch: the costliest round), the report (page, record and map) and, once per
calibration, the leave-one-out check. Against the median wall time of the calibration's own runs.

    /usr/bin/python3 bench/calibration/overhead.py [--repeat 3] [--out bench/calibration/overhead.json]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from analysis.runs import calibrate as cr  # noqa: E402
from analysis.stats.sequential import Calibrator  # noqa: E402
from analysis.study.definition import load_study  # noqa: E402
from analysis.study.run_files import write_text_atomic  # noqa: E402
from grainlearning_bench import machine  # noqa: E402  (its sibling bench: host, cpu model, cores)

STUDY, PRESET = "studies/acerola_ccd", "paper_eq7"


def _timed(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="bench/calibration/overhead.json")
    a = ap.parse_args()
    study = load_study(STUDY)
    space, std = cr.space_of(study), cr.standard_of(study)
    runs_dir = study.directory / "runs" / PRESET
    measure = float(study.calibration["measure_time"])
    state = {}

    def read() -> None:
        state["r"] = cr.resumed_state(study, runs_dir, space, measure)
    t_read = _timed(read, a.repeat)
    evals, slots, rounds, _ = state["r"]

    def calibrator(fresh: bool) -> Calibrator:
        return Calibrator(space, std, int(study.calibration["n_sets"]), lambda p, r: [], lambda k: f"calib{k:02d}",
                          seed=study.seed, evals=list(evals), slots=[] if fresh else slots, rounds=list(rounds),
                          log=lambda s: None)
    t_propose = _timed(lambda: calibrator(True).propose(2), a.repeat)
    cal = calibrator(False)
    with tempfile.TemporaryDirectory() as tmp:
        t_report = _timed(lambda: cr.write_outputs(study, cal, "running", Path(tmp), runs_dir, None), a.repeat)
    t_loo = _timed(lambda: cr.surrogate_check(study, evals, std, study.seed), 1)
    cost = cr.campaign_cost(runs_dir, [p["name"] for r in rounds for p in r["proposals"]])
    run_s = 60.0 * statistics.median(cost["minutes"].values())
    per_round = t_read + t_propose + t_report
    rec = {"made": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": f"{platform.machine()} {os.cpu_count()} cores",
           "cpu": machine()["cpu"], "finished_runs": len(evals), "calibration_runs": len(cost["minutes"]),
           "seconds": {"read_runs": t_read, "refit_and_propose": t_propose, "report": t_report,
                       "loo_check_once": t_loo, "per_round": per_round},
           "median_run_s": run_s, "per_round_over_run_pct": 100.0 * per_round / run_s,
           "whole_calibration_over_runs_pct": 100.0 * (per_round * len(rounds) + t_loo) / (run_s * len(cost["minutes"])),
           "rounds": len(rounds), "repeat": a.repeat}
    write_text_atomic(a.out, json.dumps(rec, indent=1) + "\n")
    print(json.dumps(rec, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
