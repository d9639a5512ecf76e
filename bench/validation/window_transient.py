"""Is the bed steady when a run's measuring window opens? For every finished run of a preset with a window of at
least ``--min-window`` s (the 5-s confirmation and calibration runs), the mean free-surface angle over the
window's first ``--head`` s against the rest of it, from the committed timeseries.csv (phase 'measure').

    PYTHONPATH=. /usr/bin/python3 bench/validation/window_transient.py studies/acerola_ccd/runs/paper_eq7 \
        > bench/validation/window_transient.json

A head that reads higher than the rest on most runs says the spin-up's steady criterion ends a little early, so
that short windows (the CCD's 1-2 s) carry part of a transient that long windows average away."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd


def window_split(run: Path, head: float) -> dict | None:
    t = pd.read_csv(run / "timeseries.csv")
    m = t[t["phase"] == "measure"].dropna(subset=["angle_deg"])
    if m.empty:
        return None
    t0 = float(m["time"].iloc[0])
    w = float(m["time"].iloc[-1]) - t0
    a, b = m[m["time"] < t0 + head]["angle_deg"], m[m["time"] >= t0 + head]["angle_deg"]
    return {"run": run.name, "window_s": round(w, 3), "mean_deg": float(m["angle_deg"].mean()),
            "head_deg": float(a.mean()), "rest_deg": float(b.mean()), "head_minus_rest": float(a.mean() - b.mean()),
            "slope_deg_per_s": float(np.polyfit(m["time"] - t0, m["angle_deg"], 1)[0])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs_dir")
    ap.add_argument("--head", type=float, default=1.5, help="seconds at the window's start (default 1.5)")
    ap.add_argument("--min-window", type=float, default=4.0, help="runs with a window at least this long (s)")
    a = ap.parse_args(argv)
    rows = []
    for run in sorted(Path(a.runs_dir).iterdir()):
        if run.is_dir() and (run / "summary.json").is_file() and (run / "timeseries.csv").is_file():
            r = window_split(run, a.head)
            if r and r["window_s"] >= a.min_window:
                rows.append(r)
    d = np.array([r["head_minus_rest"] for r in rows])
    out = {"what": f"mean angle over the measuring window's first {a.head:g} s minus the rest, runs with a window "
                   f">= {a.min_window:g} s", "command": "bench/validation/window_transient.py " + " ".join(sys.argv[1:]),
           "runs_dir": a.runs_dir, "n": len(rows),
           "head_minus_rest_mean_deg": float(d.mean()) if len(d) else None,
           "head_minus_rest_se_deg": float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else None,
           "head_higher": int((d > 0).sum()), "runs": rows}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
