"""Dynamic angle of repose (analysis.model.angle) on synthetic drum beds of known angle.

Truth comes from the construction of tests.synthetic.synthetic_bed (spheres wholly below a plane at a
given angle inside a circle), never from the code under test.
"""
from __future__ import annotations

import functools
import json
import math
import os
import subprocess

import numpy as np
import pytest

from analysis.model.angle import com_angle, free_surface_angle, project, rise_direction, segment_half_angle_rad
from analysis.errors import InputError
from tests.synthetic.synthetic_bed import make_bed, paper_like_bed
from analysis.paths import ROOT

FILLS = (0.25, 0.30, 0.35, 0.40, 0.45)


@functools.lru_cache(maxsize=None)
def bed(angle, fill, diameter, seed, axis="y", length=None, **kw):
    if length is None:
        length = 0.1 if diameter <= 0.1 else 0.05
    return make_bed(angle, fill, 0.5 * diameter, axis=axis, length=length, seed=seed, **kw)


# ----------------------------------------------------------------------------- conventions
def test_rise_direction_is_where_positive_omega_lifts_the_wall():
    for axis, e in (("y", np.array([0.0, 1.0, 0.0])), ("x", np.array([1.0, 0.0, 0.0]))):
        d = rise_direction(axis)
        wall_point = 0.05 * d                      # a wall point on the +d side
        velocity = np.cross(+1.0 * e, wall_point)  # omega = +1 rad/s about +axis
        assert velocity[2] > 0                     # moving up
    assert np.allclose(rise_direction("y"), [-1, 0, 0])   # axis y: bed rises on the -x side
    assert np.allclose(rise_direction("x"), [0, 1, 0])


def test_segment_geometry_matches_closed_form():
    # half-filled drum: half angle pi/2; quarter: (alpha - sin alpha) = pi/2
    assert segment_half_angle_rad(0.5) == pytest.approx(math.pi / 2, abs=1e-10)
    half = segment_half_angle_rad(0.25)
    assert 2 * half - math.sin(2 * half) == pytest.approx(math.pi / 2, abs=1e-10)


def test_synthetic_bed_is_below_its_surface_and_non_overlapping():
    from scipy.spatial import cKDTree

    b = bed(52.6, 0.35, 0.1, 1)
    th = math.radians(b.angle_signed_deg)
    sz = project(b.points, "y")
    w = sz @ np.array([-math.sin(th), math.cos(th)])
    assert np.all(w + b.radii <= b.surface_offset_m + 1e-12)
    assert np.all(np.hypot(sz[:, 0], sz[:, 1]) + b.radii <= b.drum_radius + 1e-12)
    pairs = cKDTree(b.points).query_pairs(2 * b.radii.max(), output_type="ndarray")
    dist = np.linalg.norm(b.points[pairs[:, 0]] - b.points[pairs[:, 1]], axis=1)
    assert np.all(dist >= b.radii[pairs[:, 0]] + b.radii[pairs[:, 1]] - 1e-12)
    # the surface is actually reached: tops within one radius of the plane over the chord
    assert (b.surface_offset_m - (w + b.radii)).min() < 1e-4


# ----------------------------------------------------------------------------- free-surface method
CASES = []
for i, (angle, sign, diameter) in enumerate(
        [(a, s, d) for d in (0.1, 0.2) for a in (20.0, 35.0, 52.6, 70.0) for s in (1, -1)]):
    CASES.append((sign * angle, FILLS[i % len(FILLS)], diameter, 11 + i))
CASES += [(52.6, 0.30, 0.1, 101), (-52.6, 0.40, 0.1, 102), (45.0, 0.45, 0.1, 103), (-25.0, 0.25, 0.1, 104)]


@pytest.mark.parametrize("angle,fill,diameter,seed", CASES)
def test_free_surface_angle_recovers_known_angle(angle, fill, diameter, seed):
    b = bed(angle, fill, diameter, seed)
    res = free_surface_angle(b.points, b.radii, 0.5 * diameter)
    assert res["angle_signed_deg"] == pytest.approx(angle, abs=0.5)
    assert res["angle_deg"] == pytest.approx(abs(angle), abs=0.5)
    assert res["n_points"] >= 30
    # the fitted line lies at the surface plane to within one sphere radius
    assert abs(res["surface_offset_m"] - b.surface_offset_m) < b.radii.mean()
    # chord endpoints lie on the drum circle, its length is that of the segment
    ends = np.asarray(res["chord"]["endpoints_plot"])
    assert np.hypot(ends[:, 0], ends[:, 1]) == pytest.approx([0.5 * diameter] * 2, rel=1e-9)
    true_chord = diameter * math.sin(segment_half_angle_rad(fill))
    assert res["chord"]["length_m"] == pytest.approx(true_chord, rel=0.05)


def test_axis_x_and_plot_coordinates():
    b = bed(-40.0, 0.35, 0.1, 5, axis="x")
    res = free_surface_angle(b.points, b.radii, 0.05, axis="x")
    assert res["angle_signed_deg"] == pytest.approx(-40.0, abs=0.5)
    assert res["line_plot"]["coords"] == ["y", "z"]
    d = np.asarray(res["line"]["direction"])
    assert d[0] == pytest.approx(0.0, abs=1e-12) and d[2] > 0        # in the (y, z) plane, uphill
    # axis x, negative angle: the surface is higher at -y
    assert d[1] < 0


def test_signed_line_direction_for_axis_y():
    res = free_surface_angle(*(lambda b: (b.points, b.radii))(bed(30.0, 0.3, 0.1, 6)), 0.05)
    d = np.asarray(res["line"]["direction"])
    # +30 deg about axis y: rises towards -x at 30 deg
    assert d == pytest.approx([-math.cos(math.radians(30)), 0.0, math.sin(math.radians(30))], abs=0.01)


@pytest.mark.parametrize("seed", [0, 3])
def test_multisphere_bed_at_paper_angle(seed):
    b = paper_like_bed(52.6, seed=seed)
    assert len(b.radii) == 627 * 12
    res = free_surface_angle(b.points, b.radii, 0.05)
    assert res["angle_deg"] == pytest.approx(52.6, abs=0.5)


@pytest.mark.parametrize("angle,amplitude,seed", [(52.6, 8e-3, 70), (-40.0, 8e-3, 71), (30.0, -8e-3, 72),
                                                  (-60.0, -8e-3, 73)])
def test_s_shaped_bed_gives_central_slope(angle, amplitude, seed):
    b = bed(angle, 1 / 3, 0.1, seed, s_amplitude=amplitude)
    # the bed really is S-shaped: near the chord ends the top of the bed departs from the line
    th = math.radians(angle)
    sz = project(b.points, "y")
    u, w = sz @ np.array([math.cos(th), math.sin(th)]), sz @ np.array([-math.sin(th), math.cos(th)])
    half = b.drum_radius * math.sin(segment_half_angle_rad(1 / 3))
    toe = (u > -0.95 * half) & (u < -0.85 * half)
    if amplitude > 0:   # toe raised above the central line
        assert (w + b.radii)[toe].max() > b.surface_offset_m + 0.2 * amplitude
    else:               # toe dropped below it
        assert (w + b.radii)[toe].max() < b.surface_offset_m + 0.2 * amplitude
    res = free_surface_angle(b.points, b.radii, 0.05)
    assert res["angle_signed_deg"] == pytest.approx(angle, abs=0.5)


@pytest.mark.parametrize("angle,seed", [(52.6, 80), (-35.0, 81), (65.0, 82)])
def test_particles_in_flight_do_not_move_the_angle(angle, seed):
    b = bed(angle, 0.35, 0.1, seed, n_flying=3)
    assert b.flying.sum() >= 2
    base = free_surface_angle(b.points[~b.flying], b.radii[~b.flying], 0.05)
    res = free_surface_angle(b.points, b.radii, 0.05)
    assert res["n_dropped"] == b.flying.sum()       # removed as not part of the silhouette
    assert abs(res["angle_signed_deg"] - base["angle_signed_deg"]) <= 0.5
    assert res["angle_signed_deg"] == pytest.approx(angle, abs=0.5)
    # without the silhouette filter the trimmed fit still ignores them
    raw = free_surface_angle(b.points, b.radii, 0.05, drop_isolated=False)
    assert abs(raw["angle_signed_deg"] - base["angle_signed_deg"]) <= 0.5


def test_particles_just_above_the_surface_are_trimmed():
    b = bed(52.6, 0.35, 0.1, 83, n_flying=4, flying_gap=(0.2e-3, 0.8e-3))
    base = free_surface_angle(b.points[~b.flying], b.radii[~b.flying], 0.05)
    res = free_surface_angle(b.points, b.radii, 0.05)
    assert abs(res["angle_signed_deg"] - base["angle_signed_deg"]) <= 0.5


# ----------------------------------------------------------------------------- centre-of-mass method
def _poisson_se_deg(b):
    """Standard error of the centre-of-mass angle for independent particles (computed here)."""
    sz = project(b.points, b.axis)
    wt = b.radii ** 3
    com = (sz * wt[:, None]).sum(0) / wt.sum()
    th = math.radians(b.angle_signed_deg)
    across = (sz - com) @ np.array([math.cos(th), math.sin(th)])
    n_eff = wt.sum() ** 2 / (wt ** 2).sum()
    return math.degrees(math.sqrt((wt * across ** 2).sum() / wt.sum() / n_eff) / np.hypot(*com))


@pytest.mark.parametrize("angle,fill,diameter,seed", CASES[::3])
def test_com_angle_equals_surface_angle_for_flat_bed(angle, fill, diameter, seed):
    """Flat bed: centroid on the chord's perpendicular bisector, major axis along the chord.
    Tolerances: 4 standard errors (independent-particle estimate) for the centroid;
    1.5 deg for the principal axis (observed sd ~0.4 deg, max 1.1 deg over 72 beds)."""
    b = bed(angle, fill, diameter, seed)
    c = com_angle(b.points, b.radii, fill_fraction=fill, drum_radius=0.5 * diameter)
    assert c["com_signed_deg"] == pytest.approx(angle, abs=4 * _poisson_se_deg(b))
    assert c["principal_signed_deg"] == pytest.approx(angle, abs=1.5)
    assert c["com_se_deg"] == pytest.approx(_poisson_se_deg(b), rel=0.1)
    # sphere centres sit at least r from wall and surface: centroid a little deeper than the
    # continuum segment's, but within one radius
    assert abs(c["com_radius_m"] - c["flat_com_radius_m"]) < b.radii.mean()


def test_com_angle_masses_and_exact_symmetric_case():
    # four equal masses placed symmetrically about the direction at 30 deg from the vertical
    th = math.radians(30.0)
    down = np.array([math.sin(th), -math.cos(th)])      # (s, z) direction of the centroid
    across = np.array([math.cos(th), math.sin(th)])
    sz = np.array([0.02 * down + 0.01 * across, 0.02 * down - 0.01 * across,
                   0.03 * down + 0.02 * across, 0.03 * down - 0.02 * across])
    pts = np.column_stack([-sz[:, 0], np.zeros(4), sz[:, 1]])   # axis y: x = -s
    c = com_angle(pts, np.full(4, 1e-3), masses=np.ones(4))
    assert c["com_signed_deg"] == pytest.approx(30.0, abs=1e-9)


# ----------------------------------------------------------------------------- bad input
def _ok():
    b = bed(52.6, 0.35, 0.1, 1)
    return b.points.copy(), b.radii.copy()


@pytest.mark.parametrize("mutate", ["empty", "nan", "axis_z", "axis_q", "outside", "radius", "drum", "shape"])
def test_bad_input_raises_input_error(mutate):
    p, r = _ok()
    kw = {"drum_radius": 0.05}
    if mutate == "empty":
        p, r = np.zeros((0, 3)), np.zeros(0)
    elif mutate == "nan":
        p[7, 2] = np.nan
    elif mutate == "axis_z":
        kw["axis"] = "z"
    elif mutate == "axis_q":
        kw["axis"] = "q"
    elif mutate == "outside":
        p[3] = [0.06, 0.0, 0.0]
    elif mutate == "radius":
        r[2] = -1e-3
    elif mutate == "drum":
        kw["drum_radius"] = 0.0
    elif mutate == "shape":
        p = p[:, :2]
    with pytest.raises(InputError) as exc:
        free_surface_angle(p, r, **kw)
    assert "\n" not in str(exc.value)
    if mutate in ("axis_z", "axis_q", "nan", "outside"):
        with pytest.raises(InputError):
            com_angle(p, r, axis=kw.get("axis", "y"), drum_radius=0.05)


# ----------------------------------------------------------------------------- CLI
def _cli(*args):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run(["/usr/bin/python3", "-m", "analysis", "angle", *args], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=60)


def _write_csv(path, points, radii, header="x,y,z,r"):
    np.savetxt(path, np.column_stack([points, radii]), delimiter=",", header=header, comments="")


def test_cli_angle_json(tmp_path):
    b = bed(-52.6, 0.35, 0.1, 2)
    csv_path, out = tmp_path / "bed.csv", tmp_path / "angle.json"
    _write_csv(csv_path, b.points, b.radii)
    proc = _cli("--points", str(csv_path), "--drum-diameter", "0.1", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    for key in ("angle_deg", "angle_signed_deg", "com_angle_deg", "n_points", "line"):
        assert key in data
    assert data["angle_deg"] == pytest.approx(52.6, abs=0.5)
    assert data["angle_signed_deg"] == pytest.approx(-52.6, abs=0.5)
    assert data["com_angle_deg"] == pytest.approx(52.6, abs=4 * _poisson_se_deg(b))
    assert len(data["line"]["point"]) == 3 and len(data["line"]["direction"]) == 3


@pytest.mark.parametrize("case,needle", [
    ("missing", "missing column(s) r"),
    ("text", "row 3 (line 4), column 'y': 'abc'"),
    ("diameter", "--drum-diameter"),
    ("axis", "--axis 'w'"),
    ("axis_z", "--axis 'z'"),
    ("outside", "outside the drum"),
])
def test_cli_bad_input_one_line_exit_2(tmp_path, case, needle):
    b = bed(52.6, 0.35, 0.1, 1)
    csv_path = tmp_path / "bed.csv"
    _write_csv(csv_path, b.points, b.radii)
    args = ["--points", str(csv_path), "--drum-diameter", "0.1", "--json", str(tmp_path / "o.json")]
    if case == "missing":
        np.savetxt(csv_path, b.points, delimiter=",", header="x,y,z", comments="")
    elif case == "text":
        lines = csv_path.read_text().splitlines()
        cells = lines[3].split(",")
        cells[1] = "abc"
        lines[3] = ",".join(cells)
        csv_path.write_text("\n".join(lines) + "\n")
    elif case == "diameter":
        args[3] = "-0.1"
    elif case == "axis":
        args += ["--axis", "w"]
    elif case == "axis_z":
        args += ["--axis", "z"]
    elif case == "outside":
        _write_csv(csv_path, b.points * 3.0, b.radii)
    proc = _cli(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0]
    assert "Traceback" not in proc.stderr
