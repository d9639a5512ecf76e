"""CLI verb ``angle``: dynamic angle of repose of a drum bed from a CSV of spheres.

``/usr/bin/python3 -m analysis angle --points CSV --drum-diameter D [--axis y] --json OUT [--png PNG]``

The CSV has a header with (at least) columns x, y, z, r (sphere centres and radii, metres);
other columns are ignored.  The JSON holds ``angle_deg`` (free-surface method, >= 0),
``angle_signed_deg``, ``com_angle_deg`` (centre-of-mass method), ``n_points``, ``line`` and
the other fields of :func:`analysis.model.angle.free_surface_angle` (analysis.model.angle_file).  Conventions:
analysis/model/angle.py.
"""
from __future__ import annotations

import argparse

from analysis.model.angle_file import measure_points_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--points", required=True, help="CSV with columns x,y,z,r (m)")
    parser.add_argument("--drum-diameter", required=True, help="drum inner diameter D (m, > 0)")
    parser.add_argument("--axis", default="y", help="drum axis: x or y (default y; gravity is -z)")
    parser.add_argument("--central-fraction", default="0.6", help="fitted share of the surface chord (0-1]")
    parser.add_argument("--json", required=True, help="output JSON path")
    parser.add_argument("--png", default=None, help="optional cross-section figure (PNG)")


def run(args: argparse.Namespace) -> int:
    def draw(points, radii, drum_radius: float, result: dict) -> None:
        from analysis.report.cross_section import draw_cross_section      # matplotlib: only when drawing
        draw_cross_section(points, radii, drum_radius, result, args.png, title=args.points)

    print(measure_points_file(args.points, args.drum_diameter, args.axis, args.central_fraction, args.json,
                              draw if args.png else None))
    return 0
