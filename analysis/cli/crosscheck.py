"""CLI verb ``crosscheck``: the drum in LIGGGHTS 3.8.0 at chosen design points (issue 16, docs/crosscheck.md).

``/usr/bin/python3 -m analysis crosscheck run [--points 27,28,...] [--cohesion matched|off] [--preset paper]``
    runs (or resumes, or skips when finished) each point, one at a time, into
    ``<study>/crosscheck/liggghts_cdt/runNN[_cohoff]/``, then rewrites the table.
``... crosscheck table``   the table and figure (``<study>/report/crosscheck/``) from the points that exist.
``... crosscheck input --points 27 --out DIR``   writes a point's LIGGGHTS input files without running them.
``... crosscheck status``  finished / partial / pending points.
"""
from __future__ import annotations

import argparse
import os

from analysis.crosscheck import liggghts_input as li
from analysis.crosscheck import runner, table
from analysis.errors import InputError
from analysis.study.definition import load_study


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=("run", "table", "input", "status"), help="what to do")
    parser.add_argument("--study", default="studies/acerola_ccd", help="study folder")
    parser.add_argument("--points", default=None,
                        help=f"design runs, comma-separated, ranges allowed (default {','.join(map(str, table.DEFAULT_POINTS))})")
    parser.add_argument("--cohesion", default="matched", choices=li.COHESION_MODES,
                        help="SJKR energy density matched to Eq. 12's pull-off (default) or off")
    parser.add_argument("--lever", default="rstar", choices=li.LEVER_MODES,
                        help="rolling coefficient as written (rstar, default) or scaled to YADE's lever (yade)")
    parser.add_argument("--insert-floor", type=float, default=li.INSERT_FLOOR,
                        help="bottom of the insertion box in drum radii above the axis (default -0.05; 0.25 where a "
                             "steep heap blocks the insertion)")
    parser.add_argument("--preset", default="paper", help="preset whose drum, count and rules are used (default paper)")
    parser.add_argument("--liggghts", default=runner.LIGGGHTS, help="LIGGGHTS executable (default /usr/bin/liggghts)")
    parser.add_argument("--nice", type=int, default=19, help="nice level of the LIGGGHTS processes (default 19)")
    parser.add_argument("--root", default=None, help="where the point folders go (default <study>/crosscheck/liggghts_cdt)")
    parser.add_argument("--out", default=None, help="input: folder for the input files")


def parse_points(text: str | None) -> list[int]:
    """'27,28,21-24' -> [27, 28, 21, 22, 23, 24]; InputError on anything else."""
    if text is None or not str(text).strip():
        return list(table.DEFAULT_POINTS)
    out: list[int] = []
    for tok in str(text).split(","):
        tok = tok.strip()
        try:
            if "-" in tok:
                a, b = (int(v) for v in tok.split("-", 1))
                if b < a:
                    raise ValueError
                out += range(a, b + 1)
            else:
                out.append(int(tok))
        except ValueError:
            raise InputError(f"points: {tok!r} is not a run number or range (e.g. 27,28,21-24)") from None
    return out


def run(args) -> int:
    study = load_study(args.study)
    points = parse_points(args.points)
    cases = [li.make_case(study, p, args.preset, args.cohesion, lever=args.lever, insert_floor=args.insert_floor)
             for p in points]   # unknown points fail here
    root = args.root or os.path.join(str(study.directory), "crosscheck", runner.CODE)
    if args.action == "input":
        out = args.out or "."
        for c in cases:
            folder = os.path.join(out, c.label) if len(cases) > 1 else out
            os.makedirs(folder, exist_ok=True)
            files = dict(li.case_files(c))
            s = c.settings
            files["in.seg00"] = li.segment_input(
                c, restart_in=None, rotate=False, restart_every=c.sample_steps,
                max_steps=int(s["settle_max_time"] / c.dt / c.sample_steps + 2) * c.sample_steps)
            for name, text in files.items():
                with open(os.path.join(folder, name), "w", encoding="utf-8") as f:
                    f.write(text)
            print(f"{folder}: {', '.join(sorted(files))} (dt {c.dt:.4g} s, E {c.young:.4g} Pa, mu_r "
                  f"{c.params['rolling_friction']}, k_pp {c.k_pp:.4g} J/m^3)")
        return 0
    if args.action == "status":
        for c in cases:
            folder = runner.point_folder(root, c)
            state = ("done" if os.path.isfile(os.path.join(folder, "summary.json"))
                     else "partial" if os.path.isdir(folder + ".partial") else "pending")
            print(f"{c.label}: {state}")
        return 0
    if args.action == "run":
        exe = runner.find_liggghts(args.liggghts)
        failed = []
        for c in cases:
            s = runner.run_point(c, root, exe, nice=args.nice)
            a = s.get("angle") or {}
            print(f"crosscheck: {c.label}: {s['status']}, angle {a.get('mean_deg')} +- SE {a.get('se_deg')} deg, "
                  f"flags {s.get('flags')}", flush=True)
            if s["status"] == "failed":
                failed.append(c.label)
        if args.preset == "paper" and args.root is None:
            paths = table.write_table(study)
            print(f"crosscheck: table {paths['md']}")
        if failed:
            print(f"crosscheck: failed: {', '.join(failed)}")
            return 1
        return 0
    paths = table.write_table(study)
    print(f"crosscheck: {paths['md']}, {paths['csv']}, {paths['png']}")
    return 0
