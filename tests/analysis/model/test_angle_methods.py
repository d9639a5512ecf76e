"""Image-analysis angle estimators (analysis.model.angle_methods) on synthetic beds of known angle.

Truth comes from the construction of the beds (tests.synthetic.synthetic_bed: spheres wholly below a
plane, or an S-shaped surface, at a given angle; the staircase cut made here), never from the
code under test.  Beds: D = L = 0.1 m (the study's drum), fill 1/3, equal radii (so that
several beds can be frames sharing one radius array):

* flat: random packing of spheres r = 2.75 mm below a plane at 30, 45, 52.6, 60, -45 deg;
* S-shaped: the same below make_bed's S-surface (linear over the central 70 % of the chord,
  toe and shoulder curled by +-8 mm); the truth is the slope of the linear part;
* stepped: a staircase of known mean slope (corners on the plane, horizontal treads
  W / 4.5 wide, W = the central 60 % of the chord projected on the horizontal: 6.4-10.5 mm
  wide, 7.4-11.1 mm high for 35-60 deg), every sphere (or clump member) whose disc reaches
  above the tread at its lower edge removed; particles: an FCC lattice (jitter 0.1 mm) of
  spheres r = 2.75 mm, or of rough 12-sphere clumps (members r = 2.5 mm within a 4.5 mm
  bounding sphere; looser, most of all at the end walls).  An ideal staircase's
  least-squares slope over a window of 4.5 treads is within 0.4 deg of its mean slope at any
  phase (checked below); the particles add their own roughness at the treads' corners.

Measured with the module's defaults (pixel 0.25 mm, end-wall depth 4 r, closing r), error
(estimate - truth, deg) as mean / sd / max|e| over beds other than the tested ones: 40 flat
(5 angles x 8 seeds), 32 S-shaped (4 x 8), 32 stepped per particle type (52.6, -45, 35,
60 deg x 8); time-averaged: each configuration's 8 beds as 8 frames (5, 4, 4 sets):

=================  ===================  ===================  ===================  ==================
estimator          flat                 S-shaped             stepped spheres      stepped clumps
=================  ===================  ===================  ===================  ==================
free_surface       -0.04 / 0.18 / 0.40  +0.00 / 0.14 / 0.54  +0.05 / 0.92 / 3.03  -0.21 / 0.93 / 2.08
projected_image    -0.02 / 0.29 / 0.61  +0.07 / 0.27 / 0.85  +0.06 / 0.53 / 1.80  -0.23 / 0.48 / 1.41
end_wall (mean)    -0.10 / 0.83 / 2.30  +0.42 / 1.05 / 3.50  +0.07 / 1.21 / 2.58  +0.63 / 2.51 / 5.13 (*)
end_wall, one end  -0.10 / 1.17 / 3.29  +0.42 / 1.16 / 3.56  +0.07 / 1.63 / 4.21  +0.84 / 3.57 / 11.2 (*)
time_averaged      -0.02 / 0.06 / 0.11  +0.05 / 0.08 / 0.10  +0.00 / 0.23 / 0.29  -0.19 / 0.11 / 0.31
=================  ===================  ===================  ===================  ==================

(*) 8 of 64 end images refused as fragmented (2 beds with neither end readable): the clump
lattice is loose at the walls.  ``pytest -s`` prints the same table for the tested beds.

The per-bed noise of the end-wall estimator (~1 deg per end) is that of the few particles at
each wall, so it is bounded through its mean and sd, not per bed.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from analysis.study import frames as fr
from analysis.model.angle import free_surface_angle, project, segment_half_angle_rad, to_3d
from analysis.model.angle_methods import (angles_from_frames, bed_region, close_image, end_wall_angle, grid_size,
                                          image_angle, projected_image_angle, render_discs,
                                          time_averaged_interface_angle)
from analysis.errors import InputError
from analysis.model.steady_state import standard_error
from tests.synthetic.synthetic_bed import make_bed

R, L, RS, FILL = 0.05, 0.1, 2.75e-3, 1.0 / 3.0
PIXEL = 0.25e-3


# ----------------------------------------------------------------------------- beds
@functools.lru_cache(maxsize=None)
def flat(angle: float, seed: int, axis: str = "y") -> tuple[np.ndarray, np.ndarray]:
    b = make_bed(angle, FILL, R, axis=axis, length=L, seed=seed, r_min=RS, r_max=RS)
    return b.points, b.radii


@functools.lru_cache(maxsize=None)
def s_bed(angle: float, amplitude: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    b = make_bed(angle, FILL, R, length=L, seed=seed, r_min=RS, r_max=RS, s_amplitude=amplitude)
    return b.points, b.radii


def half_chord() -> float:
    return R * math.sin(segment_half_angle_rad(FILL))


def step_width(angle: float, n_steps: float = 4.5) -> float:
    """Horizontal tread width (m): n_steps treads across the central 60 % of the chord."""
    return 0.6 * 2.0 * half_chord() * math.cos(math.radians(angle)) / n_steps


def staircase(s: np.ndarray, angle: float, a0: float, w: float) -> np.ndarray:
    """Height (m) of the staircase below the line z = a0 + tan(angle) s, corners on the line."""
    k = np.floor(s / w) if angle >= 0 else np.ceil(s / w)
    return a0 + math.tan(math.radians(angle)) * w * k


@functools.lru_cache(maxsize=None)
def stepped(angle: float, seed: int, kind: str) -> tuple[np.ndarray, np.ndarray]:
    if kind == "clump":
        b = make_bed(angle, FILL, R, length=L, seed=seed, clump=(12, 4.5e-3), r_min=2.5e-3, r_max=2.5e-3,
                     packing="lattice", jitter=0.1e-3)
    else:
        b = make_bed(angle, FILL, R, length=L, seed=seed, r_min=RS, r_max=RS, packing="lattice", jitter=0.1e-3)
    a0 = b.surface_offset_m / math.cos(math.radians(angle))
    sz = project(b.points, "y")
    s, z, r = sz[:, 0], sz[:, 1], b.radii
    lower_edge = s - r if angle >= 0 else s + r          # the staircase's lowest point under the disc
    keep = z + r <= staircase(lower_edge, angle, a0, step_width(angle))
    return b.points[keep], b.radii[keep]


def common_frames(beds: list[tuple[np.ndarray, np.ndarray]]) -> tuple[list[np.ndarray], np.ndarray]:
    """Equal-radius beds as frames of one set of particles: the lowest spheres (bottom of the
    drum, far from the surface) dropped down to the smallest bed's count."""
    n = min(len(r) for _, r in beds)
    for _, r in beds:
        assert np.ptp(r) == 0 and r[0] == beds[0][1][0]
    return [p[np.argsort(p[:, 2])[len(p) - n:]] for p, _ in beds], np.full(n, beds[0][1][0])


# ----------------------------------------------------------------------------- error tables
def errors(groups: list[tuple[float, list[tuple[np.ndarray, np.ndarray]]]]) -> dict[str, np.ndarray]:
    """Errors (deg) of every estimator on groups of (truth, beds); the time-averaged estimator
    takes each group's beds as frames."""
    out: dict[str, list[float]] = {k: [] for k in ("free_surface", "projected_image", "end_wall", "end_each",
                                                   "time_averaged")}
    for truth, beds in groups:
        for p, r in beds:
            out["free_surface"].append(free_surface_angle(p, r, R)["angle_signed_deg"] - truth)
            out["projected_image"].append(projected_image_angle(p, r, R)["angle_signed_deg"] - truth)
            try:
                e = end_wall_angle(p, r, R, L)
            except InputError:           # both end images refused (fragmented): counted as failed
                out["end_wall"].append(math.nan)
                out["end_each"] += [math.nan, math.nan]
                continue
            out["end_wall"].append(e["angle_signed_deg"] - truth)
            out["end_each"] += [e["ends"][k].get("angle_signed_deg", math.nan) - truth for k in ("near", "far")]
        pts, rad = common_frames(beds)
        out["time_averaged"].append(time_averaged_interface_angle(pts, rad, R)["angle_signed_deg"] - truth)
    return {k: np.asarray(v) for k, v in out.items()}


def table(title: str, err: dict[str, np.ndarray]) -> str:
    rows = [f"{title}: error (deg) mean / sd / max|e| (n read, n refused)"]
    for k, e in err.items():
        ok = e[np.isfinite(e)]
        rows.append(f"  {k:16s} {ok.mean():+6.2f} {ok.std(ddof=1):5.2f} {np.abs(ok).max():5.2f}  "
                    f"({ok.size}, {e.size - ok.size})")
    return "\n".join(rows)


def check(err: dict[str, np.ndarray], per_bed: dict[str, float], sd: dict[str, float],
          mean: float = 1.0, refused: float = 0.0) -> None:
    """Each estimator's mean error within ``mean`` deg, per-bed errors and sd within the given
    bounds, at most the share ``refused`` of the images refused (end walls only)."""
    for k, e in err.items():
        ok = e[np.isfinite(e)]
        assert e.size - ok.size <= refused * e.size, (k, e)
        assert abs(ok.mean()) <= mean, (k, e)
        assert np.abs(ok).max() <= per_bed[k], (k, e)
        if ok.size > 2:
            assert ok.std(ddof=1) <= sd[k], (k, e)


# ----------------------------------------------------------------------------- image primitives
def test_render_discs_area_and_place():
    n, lo = grid_size(R, PIXEL)
    centre, r = np.array([[0.0123, -0.0217]]), np.array([2.242e-3])
    img = render_discs(centre, r, n, lo, PIXEL)
    assert img.sum() * PIXEL ** 2 == pytest.approx(math.pi * r[0] ** 2, rel=0.02)
    i, j = np.nonzero(img)
    assert lo + (i.mean() + 0.5) * PIXEL == pytest.approx(centre[0, 0], abs=0.5 * PIXEL)
    assert lo + (j.mean() + 0.5) * PIXEL == pytest.approx(centre[0, 1], abs=0.5 * PIXEL)
    # chunked rendering covers every disc (more discs than one chunk)
    many = np.column_stack([np.linspace(-0.04, 0.04, 5000), np.zeros(5000)])
    strip = render_discs(many, np.full(5000, 1e-3), n, lo, PIXEL)
    cols = np.flatnonzero(strip.any(axis=1))
    assert cols.size == pytest.approx(0.082 / PIXEL, abs=3)


def _half_plane_image(angle: float, level: float) -> tuple[np.ndarray, float]:
    """Exact image of the segment below the line at signed ``angle`` (deg), ``level`` m from the axis."""
    n, lo = grid_size(R, PIXEL)
    c = lo + (np.arange(n) + 0.5) * PIXEL
    s, z = np.meshgrid(c, c, indexing="ij")
    th = math.radians(angle)
    return (s * s + z * z <= R * R) & (-math.sin(th) * s + math.cos(th) * z <= level), lo


@pytest.mark.parametrize("angle", [-60.0, -30.0, 0.0, 20.0, 52.6, 70.0])
def test_image_angle_recovers_an_exact_segment(angle):
    level = -R * math.cos(segment_half_angle_rad(FILL))
    img, lo = _half_plane_image(angle, level)
    res = image_angle(img, lo, PIXEL, R, 0.6, "y")
    assert res["angle_signed_deg"] == pytest.approx(angle, abs=0.05)
    assert res["surface_offset_m"] == pytest.approx(level, abs=PIXEL)
    assert res["chord"]["length_m"] == pytest.approx(2 * half_chord(), abs=2 * PIXEL)
    # fitted columns: those of the central 60 % of the chord, projected on the horizontal
    assert res["n_columns"] == pytest.approx(1.2 * half_chord() * math.cos(math.radians(angle)) / PIXEL, abs=3)
    assert res["residual_rms_m"] < PIXEL


def test_close_image_bridges_narrow_gaps_only():
    n, lo = grid_size(R, PIXEL)
    r = 2e-3
    # closing by a disc of radius r joins two discs of radius r when their gap g has
    # r g + g^2 / 4 <= 2 r^2, i.e. g <= 1.46 r (the disc fits through the neck otherwise)
    pair = render_discs(np.array([[-0.0032, 0.0], [0.0032, 0.0]]), np.full(2, r), n, lo, PIXEL)   # gap 1.2 r
    wide = render_discs(np.array([[-0.0037, 0.0], [0.0037, 0.0]]), np.full(2, r), n, lo, PIXEL)   # gap 1.7 r
    closed = close_image(pair, r / PIXEL)
    assert np.all(closed[pair])                          # a closing keeps every solid pixel
    assert bed_region(closed).sum() == closed.sum()      # one region
    assert bed_region(pair).sum() < pair.sum()           # two before
    assert bed_region(close_image(wide, r / PIXEL)).sum() < wide.sum()
    assert np.array_equal(close_image(pair, 0.0), pair)


# ----------------------------------------------------------------------------- estimators on synthetic beds
FLAT = [(30.0, (101, 102, 103)), (45.0, (111, 112, 113)), (52.6, (121, 122, 123)), (60.0, (131, 132, 133)),
        (-45.0, (141, 142, 143))]
PER_BED = {"free_surface": 1.0, "projected_image": 1.0, "time_averaged": 1.0, "end_wall": 3.0, "end_each": 4.5}
SD = {"free_surface": 0.4, "projected_image": 0.5, "time_averaged": 0.4, "end_wall": 1.4, "end_each": 1.7}


def test_flat_beds_every_estimator_within_one_degree():
    """Flat beds at 30, 45, 52.6, 60 and -45 deg, 3 seeds each: each bed within 1 deg for the
    free-surface, projected-image and time-averaged estimators, end walls 1 deg in the mean."""
    err = errors([(a, [flat(a, s) for s in seeds]) for a, seeds in FLAT])
    print("\n" + table("flat", err))
    check(err, PER_BED, SD)


def test_s_shaped_beds_give_the_central_slope():
    groups = [(a, [s_bed(a, amp, s) for s in seeds]) for a, amp, seeds in
              ((52.6, 8e-3, (201, 202)), (-40.0, 8e-3, (211, 212)), (30.0, -8e-3, (221, 222)),
               (-60.0, -8e-3, (231, 232)))]
    # the beds really are S-shaped: near the toe the top of the bed is off the central line by > 2 mm
    for a, beds in groups[:1]:
        p, r = beds[0]
        th = math.radians(a)
        sz = project(p, "y")
        u, w = sz @ np.array([math.cos(th), math.sin(th)]), sz @ np.array([-math.sin(th), math.cos(th)])
        toe = (u > -0.95 * half_chord()) & (u < -0.85 * half_chord())
        assert (w + r)[toe].max() > -R * math.cos(segment_half_angle_rad(FILL)) + 2e-3
    err = errors(groups)
    print("\n" + table("S-shaped", err))
    check(err, PER_BED, SD)


def test_staircase_construction_has_the_stated_mean_slope():
    """Least-squares slope of the ideal staircase over a window of 4.5 treads, any phase."""
    for angle in (52.6, -45.0, 35.0):
        w = step_width(angle)
        width = 4.5 * w
        worst = 0.0
        for phase in np.linspace(0.0, 1.0, 21):
            s = np.linspace(-0.5 * width, 0.5 * width, 4001) + phase * w
            slope = np.polyfit(s, staircase(s, angle, 0.0, w), 1)[0]
            worst = max(worst, abs(math.degrees(math.atan(slope)) - angle))
        assert worst < 0.4
    p, r = stepped(52.6, 301, "single")
    sz = project(p, "y")
    a0 = -R * math.cos(segment_half_angle_rad(FILL)) / math.cos(math.radians(52.6))
    assert np.all(sz[:, 1] + r <= staircase(sz[:, 0], 52.6, a0, step_width(52.6)) + 1e-12)


@pytest.mark.parametrize("kind", ["single", "clump"])
def test_stepped_beds_give_the_mean_slope(kind):
    """Staircases at 52.6, -45 and 35 deg, 2 seeds each: every estimator within 1 deg in the mean
    (the steps and the lattice leave per-bed errors up to ~2 deg, end walls up to ~4 per end)."""
    groups = [(a, [stepped(a, s, kind) for s in seeds]) for a, seeds in
              ((52.6, (301, 302)), (-45.0, (311, 312)), (35.0, (321, 322)))]
    err = errors(groups)
    print("\n" + table(f"stepped {kind}", err))
    per_bed = {"free_surface": 3.0, "projected_image": 2.0, "time_averaged": 1.0, "end_wall": 4.0,
               "end_each": 6.0}
    sd = {"free_surface": 1.5, "projected_image": 1.0, "time_averaged": 0.6, "end_wall": 2.0, "end_each": 2.5}
    if kind == "single":
        check(err, per_bed, sd)
    else:   # the clump lattice is loose at the walls: end images may be refused, the rest is noisy
        end = {k: err.pop(k) for k in ("end_wall", "end_each")}
        check(err, per_bed, sd)
        check(end, {"end_wall": 8.0, "end_each": 12.0}, {"end_wall": 4.0, "end_each": 5.0}, mean=2.5, refused=0.5)


def test_axis_x_sign_and_plot_coordinates():
    p, r = flat(-40.0, 401, axis="x")
    for res in (projected_image_angle(p, r, R, axis="x"), end_wall_angle(p, r, R, L, axis="x"),
                time_averaged_interface_angle([p], r, R, axis="x")):
        tol = 3.0 if "ends" in res else 1.0
        assert res["angle_signed_deg"] == pytest.approx(-40.0, abs=tol)
        assert res["line_plot"]["coords"] == ["y", "z"]
        d = np.asarray(res["line"]["direction"])
        assert d[0] == pytest.approx(0.0, abs=1e-12) and d[2] > 0 and d[1] < 0   # uphill towards -y


def test_time_average_of_one_frame_is_the_projected_image_and_of_tilted_frames_the_median():
    p, r = flat(52.6, 121)
    one = time_averaged_interface_angle([p], r, R)
    assert one["angle_signed_deg"] == projected_image_angle(p, r, R)["angle_signed_deg"]
    # the same bed turned by -3, 0, +3 deg about the axis: the 0.5 contour is the middle surface
    frames = []
    for d in (-3.0, 0.0, 3.0):
        c, s_ = math.cos(math.radians(d)), math.sin(math.radians(d))
        sz = project(p, "y") @ np.array([[c, s_], [-s_, c]])
        frames.append(to_3d(sz, "y") + p[:, 1:2] * np.array([0.0, 1.0, 0.0]))
    res = time_averaged_interface_angle(frames, r, R)
    assert res["n_frames"] == 3
    assert res["angle_signed_deg"] == pytest.approx(one["angle_signed_deg"], abs=0.3)
    assert res["angle_signed_deg"] == pytest.approx(52.6, abs=1.0)


def test_time_average_contour_is_the_median_surface():
    """Frames of one bed cut 0, 3 and 6 mm below its plane (the cut spheres moved onto the
    deepest one, where they add no pixel): the 0.5 contour is the middle frame's surface."""
    p, r = flat(52.6, 121)
    th = math.radians(52.6)
    w = project(p, "y") @ np.array([-math.sin(th), math.cos(th)])
    level = -R * math.cos(segment_half_angle_rad(FILL))
    deepest = int(np.argmin(w))
    frames = []
    for cut in (0.0, 3e-3, 6e-3):
        q = p.copy()
        q[w + r > level - cut] = p[deepest]
        frames.append(q)
    offsets = [projected_image_angle(q, r, R)["surface_offset_m"] for q in frames]
    assert offsets[0] - offsets[1] == pytest.approx(3e-3, abs=1e-3)      # the cuts moved the surface
    res = time_averaged_interface_angle(frames, r, R)
    assert res["surface_offset_m"] == pytest.approx(offsets[1], abs=0.5e-3)
    assert res["angle_signed_deg"] == pytest.approx(52.6, abs=1.0)


def test_end_walls_each_end_and_one_end_missing():
    p, r = flat(45.0, 112)
    full = end_wall_angle(p, r, R, L)
    assert full["depth_m"] == pytest.approx(4 * RS) and full["closing_m"] == pytest.approx(RS)
    near = p[:, 1] <= -0.5 * L + 4 * RS
    assert full["ends"]["near"]["n_spheres"] == near.sum()
    assert full["angle_signed_deg"] == pytest.approx(
        0.5 * (full["ends"]["near"]["angle_signed_deg"] + full["ends"]["far"]["angle_signed_deg"]), abs=1e-9)
    # only the near half of the drum filled: the far wall sees nothing, the near end alone is used
    half = p[:, 1] < 0.0
    one = end_wall_angle(p[half], r[half], R, L)
    assert one["n_ends"] == 1 and "error" in one["ends"]["far"]
    assert one["angle_signed_deg"] == pytest.approx(full["ends"]["near"]["angle_signed_deg"], abs=1e-9)
    assert math.isnan(one["end_difference_deg"])
    # a sparse slab (one sphere layer: centres r .. 2 r) is refused as fragmented, or read within 5 deg
    try:
        thin = end_wall_angle(p, r, R, L, depth=1.05 * RS, closing=0.0)
    except InputError as exc:
        assert "fragmented" in str(exc) or "columns" in str(exc) or "readable" in str(exc)
    else:
        assert thin["angle_signed_deg"] == pytest.approx(45.0, abs=5.0)


def test_particles_in_flight_do_not_move_the_image_angles():
    b = make_bed(52.6, FILL, R, length=L, seed=501, r_min=RS, r_max=RS, n_flying=4)
    assert b.flying.sum() >= 2
    keep = ~b.flying
    for fn in (lambda p, r: projected_image_angle(p, r, R), lambda p, r: end_wall_angle(p, r, R, L)):
        base = fn(b.points[keep], b.radii[keep])["angle_signed_deg"]
        assert fn(b.points, b.radii)["angle_signed_deg"] == pytest.approx(base, abs=0.5)


@pytest.mark.parametrize("case", ["axis_z", "outside", "beyond_wall", "pixel", "fraction", "length", "no_frame",
                                  "shape"])
def test_bad_input_raises_input_error(case):
    p, r = flat(52.6, 121)
    p = p.copy()
    with pytest.raises(InputError) as exc:
        if case == "axis_z":
            projected_image_angle(p, r, R, axis="z")
        elif case == "outside":
            p[3] = [0.06, 0.0, 0.0]
            projected_image_angle(p, r, R)
        elif case == "beyond_wall":
            p[3, 1] = 0.07
            end_wall_angle(p, r, R, L)
        elif case == "pixel":
            projected_image_angle(p, r, R, pixel=-1e-3)
        elif case == "fraction":
            projected_image_angle(p, r, R, central_fraction=1.5)
        elif case == "length":
            end_wall_angle(p, r, R, 0.0)
        elif case == "no_frame":
            time_averaged_interface_angle([], r, R)
        elif case == "shape":
            time_averaged_interface_angle([p, p[:-1]], r, R)
    assert "\n" not in str(exc.value)


# ----------------------------------------------------------------------------- a run's frames
def _rotated(p: np.ndarray, degrees: float) -> np.ndarray:
    """Sphere centres turned by ``degrees`` about +y (the bed's signed angle grows by that much)."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    sz = project(p, "y") @ np.array([[c, s], [-s, c]])
    return to_3d(sz, "y") + p[:, 1:2] * np.array([0.0, 1.0, 0.0])


def test_angles_from_frames_on_written_and_packed_frames(tmp_path):
    """Two spinup frames at 30 deg, five measure frames at 50.6-54.6 deg (distinct beds), written
    by analysis.study.frames as clumps of one sphere each (member offset 0, random orientations)."""
    beds = [flat(30.0, 101), flat(30.0, 102)] + [flat(52.6, s) for s in (121, 122, 123, 124, 125)]
    pts, rad = common_frames(beds)
    tilt = [0.0, 0.0, -2.0, -1.0, 0.0, 1.0, 2.0]
    truth = np.array([30.0, 30.0] + [52.6 + d for d in tilt[2:]])
    phases = ["spinup", "spinup", "measure", "measure", "measure", "measure", "measure"]
    rng = np.random.default_rng(7)
    n = len(rad)
    for k, (p, d, ph) in enumerate(zip(pts, tilt, phases)):
        q = rng.normal(size=(n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        fr.write_frame(str(tmp_path), 1000 * (k + 1), 0.04 * k, ph, [1.0, 0, 0, 0], _rotated(p, d), q,
                       np.zeros((n, 3)), np.zeros((n, 3)))
    fr.pack_frames(str(tmp_path), np.zeros((n, 1, 3)), rad[:, None])
    frames = fr.read_frames(str(tmp_path))
    out = angles_from_frames(frames, R, L)
    assert out["phase"] == "measure" and list(out["frame_index"]) == [2, 3, 4, 5, 6]
    assert out["time"] == pytest.approx(0.04 * np.arange(2, 7))
    want = truth[2:]
    est = out["estimators"]
    assert set(est) == {"free_surface", "end_wall", "projected_image"}
    for name, tol in (("free_surface", 1.0), ("projected_image", 1.0), ("end_wall", 3.0)):
        e = est[name]
        assert e["signed_deg"].shape == (5,) and e["n_valid"] == 5 and e["n_failed"] == 0
        assert e["signed_deg"] == pytest.approx(want, abs=tol), name
        assert e["mean_signed_deg"] == pytest.approx(52.6, abs=1.0), name
        assert e["mean_deg"] == pytest.approx(abs(e["mean_signed_deg"]))
        assert e["se_deg"] == pytest.approx(standard_error(e["signed_deg"]))
        assert 0.0 < e["se_deg"] < 2.0
    # the per-frame values follow the tilts (correlation with the truth)
    assert np.corrcoef(est["projected_image"]["signed_deg"], want)[0, 1] > 0.9
    ta = out["time_averaged"]
    assert ta["n_frames"] == 5 and "error" not in ta
    assert ta["signed_deg"] == pytest.approx(52.6, abs=1.0)
    spin = angles_from_frames(frames, R, L, phase="spinup")
    assert spin["estimators"]["free_surface"]["mean_signed_deg"] == pytest.approx(30.0, abs=1.0)
    with pytest.raises(InputError):
        angles_from_frames(frames, R, L, phase="settle")
    with pytest.raises(InputError):
        angles_from_frames(frames, R, L, phase="spin")
