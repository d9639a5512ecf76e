"""``loop screen``: simulate candidate presets at the decisive design runs through the one launcher
(the design's own run ids, seeds and fills, in ``runs/<candidate>/runNN``, where a later full CCD of the
winner finds them), then measure and rank them (analysis.results.screen) and write
``report/model_loop/screen/screen.{json,md,png}``."""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Sequence

from analysis.errors import InputError
from analysis.report import screen_report
from analysis.results import screen as sc
from analysis.results.residual_loop import residual_frame
from analysis.runs.pipeline import run_ccd
from analysis.runs.request import build_request
from analysis.study.definition import load_study
from analysis.study.run_files import json_safe, REPORT_DIGITS, write_text_atomic


def plan(study_dir: str, specs: Sequence[str], points: Sequence[int] | None = None,
         baseline: str | None = None) -> tuple[str, list[dict], list[sc.Candidate], list[sc.Contrast]]:
    """(baseline, the points with why, the candidates, the study's contrasts) from the study's [screen] rules;
    ``points`` given: those instead of the rules' choice. Every preset and contrast is checked against the
    design before anything runs."""
    study = load_study(study_dir)
    rules = study.screen
    if not rules and baseline is None:
        raise InputError(f"{study.path}: no [screen] section (its baseline preset and point rules): add one, "
                         f"or give --baseline and --points")
    base = baseline or rules["baseline"]
    runs = set(build_request(study_dir, base).runs)      # the baseline resolves (its runs are only read)
    if points:
        why = [{"run": int(r), "why": "given"} for r in points]
    else:
        if not rules:
            raise InputError("--points: needed without a [screen] section in study.toml")
        df = residual_frame(study_dir, [base], flow=False)
        why = sc.select_points(df, base, study.factor_keys, rules, study.paper.get("removed_runs", ()))
    auto = [p["run"] for p in why]
    cands = [sc.parse_candidate(s, auto) for s in specs]
    for c in cands:
        build_request(study_dir, c.preset)     # each candidate resolves before anything runs
        bad = [r for r in c.points if r not in runs]
        if bad:
            raise InputError(f"candidate '{c.preset}': run {bad[0]} is not a run of the design (1..{max(runs)})")
    contrasts = []
    for k in rules.get("contrasts", []):
        k = sc.Contrast(str(k["name"]), tuple(int(r) for r in k["plus"]), tuple(int(r) for r in k["minus"]),
                        float(k["min_fraction"]))
        bad = sorted(r for r in k.weights if r not in runs)
        if bad:
            raise InputError(f"{study.path}: [screen] contrasts {k.name!r}: run {bad[0]} is not a run of the design "
                             f"(1..{max(runs)})")
        contrasts.append(k)
    return base, why, cands, contrasts


def run_screen(study_dir: str, specs: Sequence[str], points: Sequence[int] | None = None,
               baseline: str | None = None, jobs: int = 1, threads: int = 1, simulate: bool = True,
               out_dir: str | None = None, command: str = "python3 -m analysis loop screen", out=sys.stdout) -> int:
    """Simulate what is missing (``simulate``), then measure, rank and write. Exit status: 0, or 1 when a
    candidate's run failed or is still missing."""
    base, why, cands, contrasts = plan(study_dir, specs, points, baseline)
    print(f"[screen] baseline {base}; points {', '.join(str(p['run']) for p in why)}; candidates "
          f"{', '.join(c.preset + '@' + ','.join(map(str, c.points)) for c in cands)}", file=out, flush=True)
    rc = 0
    if simulate:
        for k, c in enumerate(cands, 1):
            print(f"[screen] candidate {k}/{len(cands)}: {c.preset} at runs {','.join(map(str, c.points))}",
                  file=out, flush=True)
            rc = max(rc, run_ccd(study_dir, c.preset, jobs=jobs, threads=threads, runs=list(c.points),
                                 report=False, out=out))
    study = load_study(study_dir)
    rec = sc.screen(study_dir, base, cands, float(study.screen.get("min_gain_deg", 1.0)), why,
                    study.paper.get("removed_runs", ()), int(study.screen.get("max_regime_loss", 1)),
                    study.screen.get("regime_reasons", {}), contrasts)
    rec["made"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    folder = Path(out_dir or os.path.join(study.directory, "report", "model_loop", "screen"))
    folder.mkdir(parents=True, exist_ok=True)
    safe = json_safe(rec, REPORT_DIGITS)
    write_text_atomic(str(folder / "screen.json"), json.dumps(safe, indent=1) + "\n")
    write_text_atomic(str(folder / "screen.md"), screen_report.markdown(safe, command) + "\n")
    screen_report.figure(safe, folder / "screen.png")
    for c in rec["candidates"]:
        if c["pending"]:
            print(f"[screen] {c['preset']}: pending runs {','.join(map(str, c['pending']))}", file=out)
            continue
        p, a, g = c["predicted"], c["predicted_all"], c["regime"]
        print(f"[screen] {c['preset']}: level {c['level']['mean']:+.2f} +- {c['level']['se']:.2f} deg; predicted "
              f"consistent-run RMSE {p['rmse_now']:.2f} -> {p['rmse']:.2f} +- {p['rmse_se']:.2f}, all-run "
              f"{a['rmse_now']:.2f} -> {a['rmse']:.2f} +- {a['rmse_se']:.2f} deg; regime agreement "
              f"{g['baseline']['agree']} -> {g['predicted']['agree']} of {g['predicted']['of']}; "
              f"{c['cost_core_h']:.2f} core-h", file=out)
        for k in c["contrasts"]:
            got = (f"not run at {','.join(map(str, k['missing']))}" if k["missing"] else
                   f"{k['value']:+.2f} +- {k['se']:.2f}" + (" (reproduced)" if k["reproduced"] else ""))
            print(f"[screen]   {k['name']}: EDEM {k['edem']:+.2f}, {base} {k['baseline']:+.2f}, {c['preset']} {got}",
                  file=out)
    r = rec["recommendation"]
    if r:
        why = (f"gain < {r['min_gain_deg']:g} deg" + (", no contrast reproduced" if r["contrasts_checked"] else "")
               if r["on"] is None else f"regime agreement {r['regime_baseline']} -> {r['regime_predicted']}, more than "
                    f"{r['max_regime_loss']} lost")
        print(f"[screen] best {r['preset']} (gain {r['gain_deg']:+.2f} consistent-run, {r['gain_all_deg']:+.2f} "
              f"all-run deg): " + ("run its full design" if r["full_design"] else f"no full design ({why})"),
              file=out)
    print(f"[screen] wrote {folder}/screen.json, screen.md, screen.png", file=out, flush=True)
    return 1 if rc or rec["pending"] else 0
