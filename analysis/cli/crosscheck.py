"""CLI verb ``crosscheck``: the drum in LIGGGHTS 3.8.0 at chosen design points: a referee (docs/crosscheck.md).

``/usr/bin/python3 -m analysis crosscheck run --study DIR [--points 27,28,...] [--cohesion matched|off]
[--preset NAME]`` runs (or resumes, or skips when finished) each point, one at a time, into
    ``<study>/crosscheck/liggghts_cdt/runNN[_cohoff]/``, then rewrites the table.
``... crosscheck table --study DIR``   the table and figure (``<study>/report/crosscheck/``) from the points that exist.
``... crosscheck input --study DIR --points 27 --out DIR``   writes a point's LIGGGHTS input files without running them.
``... crosscheck status --study DIR``  finished / partial / pending points.
The points, the preset and the table's YADE columns come from the study's ``[crosscheck]`` table.
"""
from __future__ import annotations

import argparse

from analysis.crosscheck import liggghts_input as li
from analysis.crosscheck import runner
from analysis.crosscheck.campaign import crosscheck


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=("run", "table", "input", "status"), help="what to do")
    parser.add_argument("--study", required=True, help="study folder (holds study.toml with a [crosscheck] table)")
    parser.add_argument("--points", default=None,
                        help="design runs, comma-separated, ranges allowed (default: the study's [crosscheck] points)")
    parser.add_argument("--cohesion", default="matched", choices=li.COHESION_MODES,
                        help="SJKR energy density matched to Eq. 12's pull-off (default) or off")
    parser.add_argument("--lever", default="rstar", choices=li.LEVER_MODES,
                        help="rolling coefficient as written (rstar, default) or scaled to YADE's lever (yade)")
    parser.add_argument("--insert-floor", type=float, default=li.INSERT_FLOOR,
                        help="bottom of the insertion box in drum radii above the axis (default -0.05; 0.25 where a "
                             "steep heap blocks the insertion)")
    parser.add_argument("--preset", default=None,
                        help="preset whose drum, count and rules are used (default: the study's [crosscheck] preset)")
    parser.add_argument("--liggghts", default=runner.LIGGGHTS, help="LIGGGHTS executable (default /usr/bin/liggghts)")
    parser.add_argument("--nice", type=int, default=19, help="nice level of the LIGGGHTS processes (default 19)")
    parser.add_argument("--root", default=None, help="where the point folders go (default <study>/crosscheck/liggghts_cdt)")
    parser.add_argument("--out", default=None, help="input: folder for the input files")


def run(args) -> int:
    return crosscheck(args.action, args.study, args.points, args.preset, args.cohesion, args.lever, args.insert_floor,
                      args.liggghts, args.nice, args.root, args.out)
