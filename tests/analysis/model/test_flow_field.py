"""analysis.model.flow_field (and its figure): velocity field, flowing layer, surface velocity and wall slip on
synthetic beds of KNOWN flow (tests.synthetic.synthetic_flow).

Expected values come from the beds' construction in closed form (the sign change of a linear profile
that meets the rigid rotation, the mean depth of uniformly placed centres, hand-made frames), never from
the code under test.
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from analysis.model import flow_field as ff
from analysis.model.angle import free_surface_angle, segment_half_angle_rad
from analysis.errors import InputError
from analysis.report.flow_figures import flow_figure, run_flow_figure
from analysis.study.frames import FRAMES_FILE, PHASES, Frames
from tests.synthetic.synthetic_bed import make_bed
from tests.synthetic.synthetic_flow import shear_bed_frames

R = 0.05
FILL = 0.35
OMEGA = 25.0 * 2.0 * math.pi / 60.0
H0 = -R * math.cos(segment_half_angle_rad(FILL))        # surface offset of the synthetic beds (below the axis)
SPHERE_R = 3.915e-3                                     # the synthetic clumps: one sphere of d = 7.83 mm
CELL = 5e-3
D_P = 7.83e-3                                           # the particle depths are given in [m]
PARTICLE = ff.Particle(D_P, 3.24e-7)                    # (the acerola study's d_p and clump volume)


def sign_change_depth(u_surf: float, layer: float) -> float:
    """Depth where v_s = U + (omega (h0 - L) - U) xi / L is zero."""
    return u_surf * layer / (u_surf - OMEGA * (H0 - layer))


def v_stream(xi: float, u_surf: float, layer: float) -> float:
    return u_surf + (OMEGA * (H0 - layer) - u_surf) * xi / layer


def _hand_frames(pos, vel, times=None, drum_quat=None, radius=2.242e-3) -> Frames:
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    nf, n = pos.shape[:2]
    times = np.arange(1, nf + 1) * 0.04 if times is None else np.asarray(times, float)
    dq = np.tile([1.0, 0, 0, 0], (nf, 1)) if drum_quat is None else np.asarray(drum_quat, float)
    return Frames(time=times, iter=np.arange(nf), phase=np.full(nf, PHASES.index("measure"), np.int8),
                  drum_quat=dq, pos=pos.astype(np.float32), quat=np.tile([1.0, 0, 0, 0], (nf, n, 1)).astype(np.float32),
                  vel=vel.astype(np.float32), angvel=np.zeros((nf, n, 3), np.float32),
                  member_offsets=np.zeros((n, 1, 3)), member_radii=np.full((n, 1), radius))


# --------------------------------------------------------------------------- the field
def test_cell_means_counts_and_solid_fraction_of_hand_made_frames():
    # clump 0 sits in the cell [0, 5) x [0, 5) mm in both frames with vx 1 then 3; clump 1 in the cell
    # [-10, -5) x [-5, 0) mm with vz -2; clump 2 leaves the grid in frame 1 (outside x, z in [-R, R]).
    pos = [[[0.001, 0, 0.004], [-0.006, 0.01, -0.001], [0.0, 0.0, -0.03]],
           [[0.004, 0, 0.001], [-0.009, -0.01, -0.004], [0.2, 0.0, 0.0]]]
    vel = [[[1.0, 5.0, 0.0], [0.0, 0.0, -2.0], [7.0, 0, 0]], [[3.0, -5.0, 0.0], [0.0, 0.0, -2.0], [9.0, 0, 0]]]
    f = _hand_frames(pos, vel)
    vf = ff.velocity_field(f, np.array([0, 1]), R, cell=CELL, drum_length=0.1, clump_volume=1e-7)
    ix = int(np.searchsorted(vf.x_edges, 0.0, side="right")) - 1
    assert vf.x_edges[ix] == pytest.approx(0.0, abs=1e-12) and vf.z_edges[ix] == pytest.approx(0.0, abs=1e-12)
    assert vf.count[ix, ix] == 2 and vf.vx[ix, ix] == pytest.approx(2.0) and vf.vz[ix, ix] == pytest.approx(0.0)
    assert vf.count[ix - 1, ix - 2] == 2 and vf.vz[ix - 1, ix - 2] == pytest.approx(-2.0)
    assert vf.count.sum() == 5                                       # the sample off the grid is dropped
    assert np.isnan(vf.vx[vf.count == 0]).all()
    # two samples over two frames = one clump per frame in the cell: 1e-7 m^3 / (25e-6 m^2 x 0.1 m)
    assert vf.solid_fraction[ix, ix] == pytest.approx(1e-7 / (CELL ** 2 * 0.1))
    assert vf.x_edges[0] <= -R and vf.x_edges[-1] >= R


def test_field_of_a_rigidly_turning_bed_is_the_rotation():
    f = shear_bed_frames(n_clumps=600, n_frames=20, angle_deg=40.0, seed=2)
    vf = ff.velocity_field(f, np.arange(20), R, cell=CELL, clump_volume=PARTICLE.volume)
    ok = vf.count >= 20
    assert ok.sum() > 50
    xx, zz = np.meshgrid(vf.x_centres, vf.z_centres)
    err = np.hypot(vf.vx - OMEGA * zz, vf.vz + OMEGA * xx)[ok]
    assert err.max() <= OMEGA * CELL / math.sqrt(2.0)               # the mean position is inside the cell
    assert err.mean() < 0.15 * OMEGA * CELL
    assert vf.count.sum() == 600 * 20


# --------------------------------------------------------------------------- the surface line
@pytest.mark.parametrize("angle", [38.0, -33.0])
def test_surface_line_from_the_angle_result_and_its_frame(angle):
    bed = make_bed(angle, FILL, packing="lattice", seed=4)
    res = free_surface_angle(bed.points, bed.radii, R)
    line = ff.SurfaceLine.from_angle_result(res)
    assert line.angle_signed_deg == pytest.approx(res["angle_signed_deg"], abs=1e-9)
    assert line.offset_m == pytest.approx(res["surface_offset_m"], abs=1e-9)
    s = ff.SurfaceLine(angle, H0)
    t, n = s.downhill, s.normal
    assert t[1] < 0 and n[1] > 0 and abs(t @ n) < 1e-15             # downhill goes down, normal up
    assert np.sign(t[0]) == np.sign(angle)                         # + angle: higher at -x, flows to +x
    p = s.foot - 0.01 * n + 0.02 * t                               # 10 mm deep, 20 mm downhill
    u, xi = s.coords(p[None, :])
    assert u[0] == pytest.approx(0.02) and xi[0] == pytest.approx(0.01)
    ends = s.chord(R)
    assert np.hypot(ends[:, 0], ends[:, 1]) == pytest.approx([R, R]) and ends[0, 1] > ends[1, 1]


def test_drum_speed_from_its_quaternions():
    times = np.linspace(0.1, 3.1, 31)
    half = 0.5 * 4.0 * times                                       # 4 rad/s about +y, ~2 turns: unwrapped
    dq = np.column_stack([np.cos(half), np.zeros(31), np.sin(half), np.zeros(31)])
    f = _hand_frames(np.zeros((31, 1, 3)), np.zeros((31, 1, 3)), times=times, drum_quat=dq)
    assert ff.drum_omega(f, np.arange(31)) == pytest.approx(4.0, rel=1e-9)
    with pytest.raises(InputError):
        ff.drum_omega(f, np.arange(1))


# --------------------------------------------------------------------------- flowing layer and surface velocity
SHEAR_CASES = [(40.0, 0.020, 0.30), (45.0, 0.012, 0.15), (32.0, 0.025, 0.50)]


@pytest.mark.parametrize("angle,layer,u_surf", SHEAR_CASES)
def test_flowing_layer_depth_and_surface_velocity_of_a_known_shear_profile(angle, layer, u_surf):
    f = shear_bed_frames(n_clumps=700, n_frames=30, angle_deg=angle, layer_depth=layer, surface_speed=u_surf,
                         seed=int(angle))
    truth = sign_change_depth(u_surf, layer)
    # centres uniform over xi in [r, d_p) in the top layer: their mean depth is (r + d_p) / 2
    v_top = v_stream(0.5 * (SPHERE_R + D_P), u_surf, layer)
    given = ff.analyse_flow(f, R, PARTICLE, surface=ff.SurfaceLine(angle, H0))
    assert given.layer.status == "layer"
    assert abs(given.layer.depth_m - truth) < 0.2 * CELL
    assert given.layer.depth_dp == pytest.approx(given.layer.depth_m / 7.83e-3)
    assert given.surface_velocity_m_s == pytest.approx(v_top, rel=0.03)
    fitted = ff.analyse_flow(f, R, PARTICLE)                                 # surface: mean of the per-frame fits
    assert fitted.surface_source != "given"
    assert abs(fitted.surface.angle_signed_deg - angle) < 0.5 and abs(fitted.surface.offset_m - H0) < 1e-3
    assert abs(fitted.layer.depth_m - truth) < CELL
    assert fitted.surface_velocity_m_s == pytest.approx(v_top, rel=0.06)
    assert fitted.omega == pytest.approx(OMEGA, rel=1e-9)


def test_a_rigidly_turning_bed_has_no_flowing_layer_and_no_slip():
    f = shear_bed_frames(n_clumps=600, n_frames=20, angle_deg=40.0, seed=5)
    fa = ff.analyse_flow(f, R, PARTICLE, surface=ff.SurfaceLine(40.0, H0))
    assert fa.layer.status == "none" and fa.layer.depth_m == 0.0 and fa.layer.depth_dp == 0.0
    assert fa.wall_rotation_ratio == pytest.approx(1.0, abs=1e-5)
    # the top layer moves uphill with the drum: omega (h0 - xi) at the centres' mean depth
    assert fa.surface_velocity_m_s == pytest.approx(OMEGA * (H0 - 0.5 * (SPHERE_R + D_P)), rel=0.03)
    ok = fa.profile.count >= 10
    assert fa.profile.v_stream[ok] == pytest.approx(OMEGA * (H0 - fa.profile.depth[ok]), rel=1e-4)


def test_a_wall_layer_turning_at_0_4_of_the_drum_reads_0_4():
    # interior at the drum's speed, the clumps within 2.5 member radii of the wall at 0.4 of it: a
    # selection wider than 2.5 radii would mix interior clumps in and read more than 0.4
    f = shear_bed_frames(n_clumps=600, n_frames=20, angle_deg=40.0, wall_ratio=0.4,
                         wall_width=2.5 * SPHERE_R, seed=6)
    assert ff.wall_rotation_ratio(f, np.arange(20), R) == pytest.approx(0.4, abs=1e-5)
    assert ff.wall_rotation_ratio(f, np.arange(20), R, layer_radii=4.0) > 0.45
    slow = shear_bed_frames(n_clumps=600, n_frames=20, angle_deg=40.0, wall_ratio=0.4, wall_width=R, seed=6)
    assert ff.wall_rotation_ratio(slow, np.arange(20), R, omega=OMEGA) == pytest.approx(0.4, abs=1e-5)
    with pytest.raises(InputError):
        ff.wall_rotation_ratio(f, np.arange(20), R, omega=0.0)


def test_layer_depth_reading_of_hand_made_profiles():
    def prof(depth, v, count=None):
        depth, v = np.asarray(depth, float), np.asarray(v, float)
        c = np.full(len(v), 50.0) if count is None else np.asarray(count, float)
        return ff.Profile(np.arange(len(v) + 1) * 1e-3, depth, v, c, 5e-3)

    lay = ff.flowing_layer_depth(prof([1e-3, 2e-3, 3e-3], [2.0, 1.0, -1.0]), D_P)
    assert lay.status == "layer" and lay.depth_m == pytest.approx(2.5e-3) and lay.depth_dp == pytest.approx(2.5 / 7.83)
    # a thin first bin (too few samples) is skipped
    lay = ff.flowing_layer_depth(prof([0.5e-3, 1e-3, 2e-3, 3e-3], [-9.0, 2.0, 1.0, -1.0], [3, 50, 50, 50]), D_P)
    assert lay.depth_m == pytest.approx(2.5e-3)
    slide = ff.flowing_layer_depth(prof([1e-3, 2e-3], [0.3, 0.1]), D_P)
    assert slide.status == "no_sign_change" and math.isnan(slide.depth_m)
    assert ff.flowing_layer_depth(prof([1e-3], [0.3], [2]), D_P).status == "empty"


def test_no_measuring_frames_is_one_clear_error():
    f = shear_bed_frames(n_clumps=50, n_frames=3, phases=["settle", "spinup", "spinup"])
    with pytest.raises(InputError, match="measure"):
        ff.analyse_flow(f, R, PARTICLE)


# --------------------------------------------------------------------------- the figure
def test_flow_figure_and_run_folder(tmp_path):
    f = shear_bed_frames(n_clumps=300, n_frames=12, angle_deg=40.0, layer_depth=0.02, surface_speed=0.3, seed=8)
    run = tmp_path / "run01"
    run.mkdir()
    np.savez_compressed(run / FRAMES_FILE, **{k.name: getattr(f, k.name) for k in dataclasses.fields(f)})
    (run / "summary.json").write_text(json.dumps(
        {"preset_settings": {"drum_diameter": 2 * R, "drum_length": 0.1, "speed_rpm": 25.0}}))
    png, fa = run_flow_figure(str(run), tmp_path / "flow.png", particle=PARTICLE)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 30_000
    assert fa.omega == pytest.approx(OMEGA) and fa.drum_radius == pytest.approx(R)
    assert abs(fa.layer.depth_m - sign_change_depth(0.3, 0.02)) < CELL
    rigid = ff.analyse_flow(shear_bed_frames(n_clumps=200, n_frames=6, seed=9), R, PARTICLE)
    assert flow_figure(rigid, tmp_path / "rigid.png", title="rigid").stat().st_size > 30_000
    with pytest.raises(InputError):
        run_flow_figure(str(tmp_path), tmp_path / "none.png")
