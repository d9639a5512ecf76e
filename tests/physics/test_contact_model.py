"""YADE 2023.02a single-contact checks of yade_scripts.contact_model against closed forms.

Closed forms: the Hertz + damping ODE (analysis.model.contact_params.hertz_restitution), Hertz/Mindlin
stiffness (Eqs. 1, 2, 5), Eq. 12's pull-off, the lens volume of two overlapping spheres, free fall,
the Rayleigh time. Every scene is reset by the builders in yade_scripts.single_contact.
"""
import math

import pytest

yade = pytest.importorskip("yade")
from yade import O, utils  # noqa: E402

from analysis.model import contact_params as cp  # noqa: E402
from yade_scripts import contact_model as cm  # noqa: E402
from yade_scripts import single_contact as sc  # noqa: E402

E_LEVELS = (0.018, 0.2, 0.5, 0.8, 0.982)
DRY = dict(interface_energy=0.0)


# ---------------------------------------------------------------- 1. damping
@pytest.mark.parametrize("e", E_LEVELS)
def test_paper_beta_rebounds_as_clipped_hertz_ode(e):
    """betan = paper_beta(e): YADE's rebound equals the clipped Hertz ODE, which is above e at low e."""
    p = sc.params(restitution=e, **DRY)
    expected = cp.hertz_restitution(cp.paper_beta(e), clip=True)
    assert sc.head_on_restitution(p, "paper") == pytest.approx(expected, abs=2e-3)
    assert sc.wall_restitution(p, "paper") == pytest.approx(expected, abs=2e-3)


def test_paper_beta_overshoots_low_restitution():
    """The known difference: with YADE's clip, e = 0.018 asked gives ~0.18."""
    p = sc.params(restitution=0.018, **DRY)
    assert sc.head_on_restitution(p, "paper") > 0.15


@pytest.mark.parametrize("e", E_LEVELS)
def test_exact_convention_rebounds_with_asked_e(e):
    p = sc.params(restitution=e, **DRY)
    assert sc.head_on_restitution(p, "exact") == pytest.approx(e, abs=2e-3)
    assert sc.wall_restitution(p, "exact") == pytest.approx(e, abs=2e-3)


def test_unclipped_eq4_gives_asked_e_exactly():
    """Eqs. 1 + 4 as written (no clip, as EDEM's equations read) give e itself."""
    for e in E_LEVELS:
        assert cp.hertz_restitution(cp.paper_beta(e), clip=False) == pytest.approx(e, abs=1e-6)


@pytest.mark.parametrize("e", (0.2, 0.5, 0.8))
def test_yade_en_thornton_fit_close_to_asked(e):
    p = sc.params(restitution=e, **DRY)
    assert sc.head_on_restitution(p, "yade") == pytest.approx(e, abs=3e-3)


def test_yade_en_is_low_at_high_restitution():
    """Thornton's fit: 0.982 asked rebounds with ~0.974 (outside 0.005 of the asked value)."""
    assert sc.head_on_restitution(sc.params(restitution=0.982, **DRY), "yade") < 0.977


# ---------------------------------------------------------------- 2. clumps
def test_clump_end_on_without_fix_is_too_elastic_and_fix_restores_e():
    p = sc.params(restitution=0.5, **DRY)
    # without the fix, m* = one member's mass (1/12 of the clump's): beta_eff = beta/sqrt(12)
    raw = sc.clump_wall_restitution(p, "exact", fix=False)
    assert raw == pytest.approx(cp.hertz_restitution(cp.beta_for_restitution(0.5) / math.sqrt(12)), abs=3e-3)
    assert raw > 0.75
    assert sc.clump_wall_restitution(p, "exact", fix=True) == pytest.approx(0.5, abs=3e-3)
    assert sc.clump_clump_restitution(p, "exact", fix=False) > 0.75
    assert sc.clump_clump_restitution(p, "exact", fix=True) == pytest.approx(0.5, abs=3e-3)


def test_flat_clump_landing_is_overdamped_with_particle_mass():
    """12 simultaneous contacts, each damped with the clump mass (as EDEM's m*): beta_eff = beta sqrt(12)."""
    p = sc.params(restitution=0.5, **DRY)
    assert sc.clump_wall_restitution(p, "exact", fix=False, flat=True) == pytest.approx(0.5, abs=3e-3)
    expected = cp.hertz_restitution(cp.beta_for_restitution(0.5) * math.sqrt(12))
    assert sc.clump_wall_restitution(p, "exact", fix=True, flat=True) == pytest.approx(expected, abs=3e-3)


def test_member_mass_fix_leaves_gravity_energy_and_rayleigh_step_right():
    p = sc.params(**DRY)
    mat, _ = sc.scene(p, "exact", gravity=(0, 0, -9.81))
    cid = sc.line_clump(mat, (0, 0, 0), 0)
    dt_before = utils.RayleighWaveTimeStep()
    assert dt_before == pytest.approx(sc.rayleigh(p), rel=1e-4)  # smallest member sphere
    assert cm.use_clump_masses_for_damping() == 12
    mass = O.bodies[cid].state.mass
    assert all(O.bodies[i].state.mass == mass for i in O.bodies[cid].shape.members.keys())
    # YADE's own estimate now reads the member state.mass: sqrt(12) too large
    assert utils.RayleighWaveTimeStep() == pytest.approx(math.sqrt(12) * dt_before, rel=1e-6)
    assert cm.rayleigh_time_step(1.0) == pytest.approx(sc.rayleigh(p), rel=1e-12)
    O.dt = 1e-5
    O.run(1000, True)
    vz = O.bodies[cid].state.vel[2]
    assert vz == pytest.approx(-9.81 * O.time, rel=1e-9)
    assert utils.kineticEnergy() == pytest.approx(0.5 * mass * vz ** 2, rel=1e-9)


def test_clump_mass_union_versus_sum_for_two_overlapping_spheres():
    r, d = sc.RADIUS, sc.RADIUS
    h = r - d / 2
    lens = 2.0 * math.pi * h * h * (3 * r - h) / 3.0
    v_union = 2 * 4.0 / 3.0 * math.pi * r ** 3 - lens
    O.reset()
    mat = cm.particle_material(sc.params(), sc.DENSITY)
    O.materials.append(mat)
    cid, _ = O.bodies.appendClumped([utils.sphere((0, 0, 0), r, material=mat), utils.sphere((d, 0, 0), r, material=mat)])
    assert O.bodies[cid].state.mass == pytest.approx(sc.DENSITY * (v_union + lens), rel=1e-9)  # sum: overcount
    O.bodies.updateClumpProperties(discretization=40)
    assert O.bodies[cid].state.mass == pytest.approx(sc.DENSITY * v_union, rel=2e-3)


def test_energy_conserved_for_elastic_frictionless_clump_bouncing():
    p = sc.params(restitution=1.0, static_friction=0.0, rolling_friction=0.0, **DRY)
    mat, wall = sc.scene(p, "exact", gravity=(0, 0, -9.81), dt_fraction=0.2)
    sc.floor(wall)
    cid = sc.line_clump(mat, (0, 0, 0.005), 0, n=6)
    st = O.bodies[cid].state
    st.ori = yade.Quaternion((0, 1, 0), 0.3)
    cm.use_clump_masses_for_damping()
    O.step()
    z_min = min(O.bodies[i].state.pos[2] for i in O.bodies[cid].shape.members.keys())
    assert z_min > sc.RADIUS  # starts in the air
    e0 = utils.kineticEnergy() + st.mass * 9.81 * st.pos[2]
    bounces, falling = 0, True
    for _ in range(150):  # 0.34 s
        O.run(100, True)
        if falling and st.vel[2] > 0:
            bounces += 1
        falling = st.vel[2] < 0
    e1 = utils.kineticEnergy() + st.mass * 9.81 * st.pos[2]
    assert bounces >= 5
    assert e1 == pytest.approx(e0, rel=1e-3)


# ---------------------------------------------------------------- 3. cohesion
def test_pull_off_sphere_sphere_is_eq12():
    p = sc.params(restitution=1.0)  # no viscous force: the adhesion alone
    assert sc.pull_off_ratio(p, v=1e-3) == pytest.approx(1.0, abs=1e-3)


def test_pull_off_sphere_wall_is_two_thirds_unless_patched():
    p = sc.params(restitution=1.0)
    assert sc.pull_off_ratio(p, on_wall=True, v=1e-3) == pytest.approx(2.0 / 3.0, abs=1e-3)


def test_patch_wall_contacts_sets_wall_adhesion_and_rolling_lever():
    p = sc.params(restitution=1.0)
    mat, wall = sc.scene(p, "exact")
    f = sc.floor(wall)
    s = O.bodies.append(utils.sphere((0, 0, sc.RADIUS - 2e-6), sc.RADIUS, material=mat, fixed=True))
    O.dt = 1e-6
    O.step()
    gamma_y = cp.yade_gamma_for_paper_energy(p["interface_energy"])
    assert cm.patch_wall_contacts([f], p["rolling_friction"], gamma_y) == 1
    assert cm.patch_wall_contacts([f], p["rolling_friction"], gamma_y) == 0  # idempotent
    inter = O.interactions[f, s]
    assert inter.phys.adhesionForce == pytest.approx(cp.jkr_pull_off(p["interface_energy"], sc.RADIUS), rel=1e-12)
    assert inter.phys.maxBendPl == pytest.approx(p["rolling_friction"] * sc.RADIUS, rel=1e-12)


# ---------------------------------------------------------------- 4. rolling
def test_rolling_moment_saturates_at_eta_r_fn_between_spheres():
    p = sc.params(**DRY)
    out = sc.rolling_torque(p, omega=10.0, steps=600)
    assert out["ratio"][-1] == pytest.approx(1.0, rel=1e-9)
    # elastic part: M = krot * angle (before the cap)
    k = 20
    assert out["ratio"][k] * p["rolling_friction"] * sc.RADIUS * out["fn"] == pytest.approx(out["krot"] * out["angle"][k], rel=2e-2)


def test_rolling_lever_on_wall_is_1_5_r():
    p = sc.params(**DRY)
    out = sc.rolling_torque(p, on_wall=True, omega=10.0, steps=1200)
    assert out["ratio"][-1] == pytest.approx(1.5, rel=1e-9)


def test_krot_stability_limit():
    p = sc.params()
    m_s = sc.DENSITY * 4.0 / 3.0 * math.pi * sc.RADIUS ** 3
    inertia = 0.4 * m_s * sc.RADIUS ** 2
    dt = 0.2 * sc.rayleigh(p)
    k = cm.rolling_stiffness(p, sc.RADIUS, 1.0, inertia=inertia, dt=dt)
    assert 2 * math.pi * math.sqrt(inertia / k) >= 30 * dt * (1 - 1e-12)


# ---------------------------------------------------------------- 5. walls
def test_wall_stiffness_hertzian_false_is_sqrt_two_thirds():
    r = sc.wall_stiffness_ratios(sc.params(**DRY), compensate_wall=False)
    assert r["normal"] == pytest.approx(math.sqrt(2 / 3), rel=1e-6)
    assert r["tangential"] == pytest.approx(math.sqrt(2 / 3), rel=1e-6)
    assert r["rolling_lever"] == pytest.approx(1.5, rel=1e-12)


def test_wall_hertzian_true_is_exact_stiffness_but_no_rolling_cap():
    r = sc.wall_stiffness_ratios(sc.params(**DRY), compensate_wall=False, wall_hertzian=True)
    assert r["normal"] == pytest.approx(1.0, rel=1e-6)
    assert r["tangential"] == pytest.approx(1.0, rel=1e-6)
    assert r["rolling_lever"] > 1e6


def test_compensated_wall_matches_sphere_on_flat():
    for g in (1.178e6, 1.082e7):
        r = sc.wall_stiffness_ratios(sc.params(shear_modulus=g, **DRY))
        assert r["normal"] == pytest.approx(1.0, rel=1e-6)
        assert r["tangential"] == pytest.approx(1.0, rel=1e-6)


def test_wall_friction_matcher_sets_wall_friction_above_particle_friction():
    """YADE takes min(particle, wall) friction; the MatchMaker gives the wall its own (0.8 > 0.2)."""
    p = sc.params(static_friction=0.2, **DRY)
    # scene() appends the particle material first (id 0), then the wall's (id 1)
    mat, wall = sc.scene(p, frict_angle=cm.wall_friction_matcher(0, 1, 0.8))
    assert (mat.id, wall.id) == (0, 1)
    f = sc.floor(wall)
    s = O.bodies.append(utils.sphere((0, 0, sc.RADIUS - 2e-5), sc.RADIUS, material=mat, fixed=True))
    O.dt = 1e-7
    O.step()
    O.bodies[s].state.vel = (1.0, 0, 0)
    O.run(300, True)
    inter = O.interactions[f, s]
    assert inter.phys.shearForce.norm() / inter.phys.normalForce.norm() == pytest.approx(0.8, rel=1e-6)


# ---------------------------------------------------------------- 6. time step
def test_rayleigh_time_step_uses_smallest_sphere_and_ignores_facets():
    p = sc.params()
    mat, wall = sc.scene(p)
    sc.floor(wall)
    sc.line_clump(mat, (0, 0, 0.01), 0)
    O.bodies.append(utils.sphere((0, 0.05, 0.01), sc.RADIUS / 2, material=mat))
    expected = cp.rayleigh_time(sc.RADIUS / 2, sc.DENSITY, p["shear_modulus"], p["poisson_ratio"])
    assert utils.RayleighWaveTimeStep() == pytest.approx(expected, rel=1e-4)
    assert cm.rayleigh_time_step(0.2) == pytest.approx(0.2 * expected, rel=1e-12)
