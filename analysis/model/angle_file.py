"""``python3 -m analysis angle``: the dynamic angle of repose of a drum bed given as a CSV of spheres.

The CSV has a header with (at least) columns x, y, z, r (sphere centres and radii, metres); other columns are
ignored. The JSON holds ``angle_deg`` (free-surface method, >= 0), ``angle_signed_deg``, ``com_angle_deg``
(centre-of-mass method), ``n_points``, ``line`` and the other fields of
:func:`analysis.model.angle.free_surface_angle`. Conventions: analysis/model/angle.py.
"""
from __future__ import annotations

import csv
import json
import math
from typing import Callable

import numpy as np

from analysis.errors import InputError
from analysis.model.angle import AXES, com_angle, free_surface_angle

COLUMNS = ("x", "y", "z", "r")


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


def measure_points_file(points_csv: str, drum_diameter: str, axis: str = "y", central_fraction: str = "0.6",
                        json_path: str = "angle.json", draw: Callable | None = None) -> str:
    """Measure the bed of ``points_csv`` in a drum of ``drum_diameter`` [m] (text, as given) about ``axis``,
    fitting the central share ``central_fraction`` of the surface chord; write ``json_path`` and, with ``draw``,
    call ``draw(points, radii, drum_radius, result)`` (the cross-section figure: analysis.report.cross_section);
    the one line to print."""
    diameter = _number(drum_diameter, "--drum-diameter")
    if not (math.isfinite(diameter) and diameter > 0):
        raise InputError(f"--drum-diameter {drum_diameter!r} out of range (expected > 0 m)")
    if axis not in AXES:
        extra = ": the drum axis cannot be vertical with gravity along -z" if axis == "z" else ""
        raise InputError(f"--axis {axis!r}{extra} (allowed: x, y)")
    fraction = _number(central_fraction, "--central-fraction")
    points, radii = read_points_csv(points_csv)
    try:
        result = free_surface_angle(points, radii, 0.5 * diameter, axis=axis, central_fraction=fraction)
        com = com_angle(points, radii, axis=axis, drum_radius=0.5 * diameter)
    except InputError as exc:
        raise InputError(f"{points_csv}: {exc}") from None
    out = dict(result)
    out.update({"com_angle_deg": com["com_angle_deg"], "com_signed_deg": com["com_signed_deg"],
                "com_se_deg": com["com_se_deg"], "principal_signed_deg": com["principal_signed_deg"],
                "points_file": points_csv, "drum_diameter_m": diameter})
    with open(json_path, "w") as fh:
        json.dump(out, fh, indent=2)
        fh.write("\n")
    if draw is not None:
        draw(points, radii, 0.5 * diameter, result)
    return (f"angle {result['angle_deg']:.2f} deg (signed {result['angle_signed_deg']:+.2f}), "
            f"centre-of-mass {com['com_angle_deg']:.2f} deg, {result['n_points']} surface points -> {json_path}")
