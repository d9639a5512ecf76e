"""The calibration step's own overhead against a YADE run (target: under 1 % of a run's wall time).

On a committed calibration (its ledger and every finished run of the preset, and the study's run library), times
what the loop computes between two batches of runs, in CPU seconds: reading the study's own run folders, the refit and the next
proposal (a fresh set of slots, so the arc or the mode is placed from scratch: the costliest round), the report
(page, record and map) and, once per calibration, reading the library (a run made before runs recorded their flow
has its flow observables computed from its frames) and the leave-one-out check. Against the median wall time of
the calibration's own runs (the library's when the study has none yet).

    /usr/bin/python3 bench/calibration/overhead.py [--study S] [--preset P] [--repeat 3] [--out FILE]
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

from analysis.results.evaluations import library_evaluations  # noqa: E402
from analysis.runs import calibrate as cr  # noqa: E402
from analysis.runs.request import build_request  # noqa: E402
from analysis.stats.sequential import Calibrator  # noqa: E402
from analysis.study.measurements import is_joint  # noqa: E402
from analysis.study.run_files import write_text_atomic  # noqa: E402
from grainlearning_bench import machine  # noqa: E402  (its sibling bench: host, cpu model, cores)



def _timed(fn, repeat: int) -> float:
    """The least CPU time (s, this process's threads together) of ``repeat`` calls: what a round costs whatever
    else the machine is doing (wall time would count the campaign's own runs sharing the cores)."""
    ts = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        ts.append(time.process_time() - t)
    return min(ts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default="studies/acerola_ccd")
    ap.add_argument("--preset", default="paper_eq7")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="bench/calibration/overhead.json")
    a = ap.parse_args()
    req = build_request(a.study, a.preset)
    study = req.study
    settings = dict(req.preset.settings)
    space, std = cr.space_of(study), cr.standard_of(study)
    runs_dir = study.directory / "runs" / a.preset
    measure = float(study.calibration["measure_time"])
    state = {}

    def read() -> None:
        state["r"] = cr.resumed_state(study, runs_dir, space, measure)
    t_read = _timed(read, a.repeat)
    evals, slots, rounds, _ = state["r"]
    t_lib = _timed(lambda: state.update(lib=library_evaluations(study, settings, is_joint(study))), 1)
    evals = state["lib"] + evals

    def calibrator(fresh: bool) -> Calibrator:
        return cr.make_calibrator(study, space, std, int(study.calibration["n_sets"]), lambda p, r: [], study.seed,
                                  list(evals), lambda s: None, slots=[] if fresh else slots, rounds=list(rounds))
    t_propose = _timed(lambda: calibrator(True).propose(2), a.repeat)
    cal = calibrator(False)
    if rounds and hasattr(cal, "mode"):
        cal.mode = rounds[-1].get("mode", "")
    with tempfile.TemporaryDirectory() as tmp:
        # a fresh calibrator each time: the report's surrogate fit is part of a round's cost
        t_report = _timed(lambda: cr.write_outputs(study, calibrator(False), "running", Path(tmp), runs_dir, None),
                          a.repeat)
    t_loo = _timed(lambda: cr.surrogate_check(study, evals, std, study.seed), 1)
    names = [p["name"] for r in rounds for p in r["proposals"]]
    cost = cr.campaign_cost(runs_dir, names)
    source = "the calibration's own runs"
    if not cost["minutes"]:
        lib_dirs = [study.directory / p for p in study.calibration.get("library", [])]
        cost = {"minutes": {k: v for d in lib_dirs for k, v in cr.campaign_cost(
            d, [n for n in sorted(os.listdir(d)) if n.startswith(cr.PREFIX)])["minutes"].items()}}
        source = "the library's calibration runs"
    run_s = 60.0 * statistics.median(cost["minutes"].values())
    per_round = t_read + t_propose + t_report
    rec = {"made": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "study": a.study, "preset": a.preset,
           "machine": f"{platform.machine()} {os.cpu_count()} cores", "cpu": machine()["cpu"],
           "finished_runs": len(evals), "library_runs": len(state["lib"]), "calibration_runs": len(names),
           "seconds": {"read_runs": t_read, "refit_and_propose": t_propose, "report": t_report,
                       "library_once": t_lib, "loo_check_once": t_loo, "per_round": per_round},
           "median_run_s": run_s, "median_run_from": source, "per_round_over_run_pct": 100.0 * per_round / run_s,
           "whole_calibration_over_runs_pct": 100.0 * (per_round * max(1, len(rounds)) + t_loo + t_lib)
           / (run_s * max(1, len(names))),
           "rounds": len(rounds), "repeat": a.repeat}
    write_text_atomic(a.out, json.dumps(rec, indent=1) + "\n")
    print(json.dumps(rec, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
