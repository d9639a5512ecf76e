"""CLI verb ``angle``: dynamic angle of repose of a drum bed from a CSV of spheres.

``/usr/bin/python3 -m analysis angle --points CSV --drum-diameter D [--axis y] --json OUT [--png PNG]``

The CSV has a header with (at least) columns x, y, z, r (sphere centres and radii, metres);
other columns are ignored.  The JSON holds ``angle_deg`` (free-surface method, >= 0),
``angle_signed_deg``, ``com_angle_deg`` (centre-of-mass method), ``n_points``, ``line`` and
the other fields of :func:`analysis.model.angle.free_surface_angle`.  Conventions: analysis/model/angle.py.
"""
from __future__ import annotations

import argparse
import csv
import json
import math

import numpy as np

from analysis.model.angle import AXES, com_angle, draw_cross_section, free_surface_angle
from analysis.errors import InputError

COLUMNS = ("x", "y", "z", "r")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--points", required=True, help="CSV with columns x,y,z,r (m)")
    parser.add_argument("--drum-diameter", required=True, help="drum inner diameter D (m, > 0)")
    parser.add_argument("--axis", default="y", help="drum axis: x or y (default y; gravity is -z)")
    parser.add_argument("--central-fraction", default="0.6", help="fitted share of the surface chord (0-1]")
    parser.add_argument("--json", required=True, help="output JSON path")
    parser.add_argument("--png", default=None, help="optional cross-section figure (PNG)")


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{what} {text!r} is not a number") from None


def read_points_csv(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Sphere centres (N, 3) and radii (N,) from a CSV with columns x, y, z, r (m)."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise InputError(f"{path}: empty file (expected a header with columns x,y,z,r)")
        names = [h.strip() for h in header]
        missing = [c for c in COLUMNS if c not in names]
        if missing:
            raise InputError(f"{path}: missing column(s) {','.join(missing)} (header has {','.join(names)}; "
                             "expected x,y,z,r in m)")
        idx = [names.index(c) for c in COLUMNS]
        rows = []
        for line_no, row in enumerate(reader, start=2):
            if not row or all(not cell.strip() for cell in row):
                continue
            values = []
            for col, i in zip(COLUMNS, idx):
                cell = row[i].strip() if i < len(row) else ""
                try:
                    v = float(cell)
                except ValueError:
                    v = math.nan
                if not math.isfinite(v) or (col == "r" and v <= 0):
                    allowed = "a finite radius > 0 m" if col == "r" else "a finite number (m)"
                    raise InputError(f"{path}: row {line_no - 1} (line {line_no}), column '{col}': {cell!r} "
                                     f"(expected {allowed})")
                values.append(v)
            rows.append(values)
    if not rows:
        raise InputError(f"{path}: no data rows (expected at least one sphere x,y,z,r)")
    data = np.array(rows, dtype=float)
    return data[:, :3], data[:, 3]


def run(args: argparse.Namespace) -> int:
    diameter = _number(args.drum_diameter, "--drum-diameter")
    if not (math.isfinite(diameter) and diameter > 0):
        raise InputError(f"--drum-diameter {args.drum_diameter!r} out of range (expected > 0 m)")
    if args.axis not in AXES:
        extra = ": the drum axis cannot be vertical with gravity along -z" if args.axis == "z" else ""
        raise InputError(f"--axis {args.axis!r}{extra} (allowed: x, y)")
    fraction = _number(args.central_fraction, "--central-fraction")
    points, radii = read_points_csv(args.points)
    try:
        result = free_surface_angle(points, radii, 0.5 * diameter, axis=args.axis, central_fraction=fraction)
        com = com_angle(points, radii, axis=args.axis, drum_radius=0.5 * diameter)
    except InputError as exc:
        raise InputError(f"{args.points}: {exc}") from None
    out = dict(result)
    out.update({"com_angle_deg": com["com_angle_deg"], "com_signed_deg": com["com_signed_deg"],
                "com_se_deg": com["com_se_deg"], "principal_signed_deg": com["principal_signed_deg"],
                "points_file": args.points, "drum_diameter_m": diameter})
    with open(args.json, "w") as fh:
        json.dump(out, fh, indent=2)
        fh.write("\n")
    if args.png:
        draw_cross_section(points, radii, 0.5 * diameter, result, args.png, title=args.points)
    print(f"angle {result['angle_deg']:.2f} deg (signed {result['angle_signed_deg']:+.2f}), "
          f"centre-of-mass {com['com_angle_deg']:.2f} deg, {result['n_points']} surface points -> {args.json}")
    return 0
