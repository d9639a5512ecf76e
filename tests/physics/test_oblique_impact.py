"""Oblique single-contact impacts in YADE 2023.02a (yade_scripts.oblique_impact) against Coulomb impulse theory and
the pure-Python integrator of the same Hertz-Mindlin law (analysis.model.oblique_contact).

Closed forms: the normal restitution the ``exact`` convention is solved for (e itself), and for a contact that slides
throughout a tangential impulse of mu times the normal one, i.e. a contact-point tangential restitution
1 - kappa mu (1 + e_n) / psi (kappa = 3.5 for a sphere, psi = vt/vn). The quantity that must not depend on e in full
sliding is the impulse ratio J_t / J_n (= mu); e_t itself carries e through the (1 + e_n) of the normal impulse.
"""
import pytest

yade = pytest.importorskip("yade")
from analysis.model import oblique_contact as oc  # noqa: E402
from yade_scripts import oblique_impact as oi  # noqa: E402

E_LEVELS = (0.2, 0.5, 0.8)
FULL_SLIDING_PSI = 12.0      # above kappa mu (1 + e) = 3.5 x 0.5 x 1.8 = 3.15 for every e: slides throughout


def _python(case, e, mu, psi, ordering, dt_fraction=oi.DT_FRACTION):
    values = oi.python_rows(case, e, mu, psi, dt_fraction=dt_fraction)[ordering]
    return dict(zip(oi.PYTHON_FIELDS, values))


def _assert_integrator_matches(row, py):
    """YADE's impact ``row`` and the integrator's ``py`` agree: rebound, sliding share, energies. Tolerance 1e-6
    (relative to the impact's scale): the same arithmetic in another order."""
    assert py["e_n"] == pytest.approx(row["e_n"], abs=1e-6)
    assert py["e_t"] == pytest.approx(row["e_t"], abs=1e-6)
    assert py["sliding_share"] == pytest.approx(row["sliding_share"], abs=1e-9)
    assert py["normal_damping"] == pytest.approx(row["normDampDissip"], rel=1e-6)
    assert py["shear_damping"] == pytest.approx(row["shearDampDissip"], rel=1e-6, abs=1e-12 * row["kinetic_lost"])
    assert py["kinetic_lost"] == pytest.approx(row["kinetic_lost"], rel=1e-6)


@pytest.mark.parametrize("e", E_LEVELS)
def test_normal_restitution_of_oblique_impact_is_asked_e(e):
    """The tangential law does not change the rebound: e_n = e at every psi on the wall. Tolerance 3e-3: the
    discrete impact at 0.02 T_R (~200 steps) is measured 1.6e-3 off at e = 0.2 (the head-on tests allow 2e-3 at
    0.01 T_R)."""
    for psi in (0.5, 3.0, FULL_SLIDING_PSI):
        row = oi.run("sphere_wall", e, 0.5, psi)
        assert row["e_n"] == pytest.approx(e, abs=3e-3)


@pytest.mark.parametrize("ordering", ("lammps",))
def test_cap_on_total_full_sliding_matches_coulomb_for_every_e(ordering):
    """The sanity check: a cap on the applied total tangential force gives J_t/J_n = mu whatever e, and the closed
    form's e_t. Tolerance 1 %: the contact sticks for its first few steps (the spring starts at zero), which the
    integrator measures as a 0.4-0.8 % shortfall of J_t."""
    mu = 0.5
    for e in E_LEVELS:
        r = _python("sphere_wall", e, mu, FULL_SLIDING_PSI, ordering)
        assert r["effective_friction"] / mu == pytest.approx(1.0, abs=0.01)
        closed = oc.sliding_tangential_restitution(3.5, mu, r["e_n"], FULL_SLIDING_PSI)
        assert r["e_t"] == pytest.approx(closed, abs=0.01 * 3.5 * mu * (1 + r["e_n"]) / FULL_SLIDING_PSI + 1e-3)


def test_yade_full_sliding_fails_the_check_at_low_e():
    """YADE's ordering, measured in YADE: at e = 0.2 the tangential impulse of a contact that slides after its first
    steps is about twice mu J_n, at e = 0.8 it is mu J_n (within 1 %). The excess comes from the first ~5 % of the
    contact, where the cap's Fn carries the normal damping (cn ~ d^1/4 rises faster than the elastic spring ks u t):
    the Coulomb test on the elastic force passes, and the damping -cs u, with u the full impact speed, is added
    uncapped. Bounds: 1.5 (measured 1.97) and 1 +- 0.01 (measured 1.000)."""
    mu = 0.5
    low = oi.run("sphere_wall", 0.2, mu, FULL_SLIDING_PSI, record=True)
    high = oi.run("sphere_wall", 0.8, mu, FULL_SLIDING_PSI)
    assert low["effective_friction"] / mu > 1.5
    assert high["effective_friction"] / mu == pytest.approx(1.0, abs=0.01)
    sliding = low["history"]["sliding"]
    first_slide = sliding.index(True)
    assert 0 < first_slide < 0.1 * len(sliding) and all(sliding[first_slide:len(sliding) // 2])
    assert low["max_ft_over_mu_fn"] > 5.0          # the uncapped damping while "sticking"


def test_yade_at_drum_time_step_passes_the_check():
    """At the drum's dt = 0.2 T_R (~20 steps a contact) the first step already slides: J_t/(mu J_n) within 1 % of
    1 at every e in full sliding (measured 0.992-0.996)."""
    mu = 0.5
    for e in E_LEVELS:
        row = oi.run("sphere_wall", e, mu, FULL_SLIDING_PSI, dt_fraction=oi.PRODUCTION_DT_FRACTION)
        assert row["effective_friction"] / mu == pytest.approx(1.0, abs=0.01)


def test_normal_damping_out_of_the_cap_lowers_sliding_friction_at_low_e():
    """Cap on mu Fn_el (elastic only): J_t/J_n falls below mu the more the lower e (measured 0.806, 0.945, 0.985
    at e = 0.2, 0.5, 0.8): such an ordering also fails the check, the other way round from YADE's."""
    mu = 0.5
    ratios = [_python("sphere_wall", e, mu, FULL_SLIDING_PSI, "yade_fn_el")["effective_friction"] / mu
              for e in E_LEVELS]
    assert ratios[0] < 0.85 < ratios[1] < ratios[2] < 1.0


def test_yade_sliding_steps_sit_on_the_cap_without_shear_damping():
    """The shared note's lines, measured: while sliding |Ft| = mu Fn (max ratio 1 within 1e-9: YADE's own
    rescaling) and shearDampDissip does not grow; while sticking |Ft| exceeds mu Fn."""
    for e in E_LEVELS:
        row = oi.run("sphere_wall", e, 0.5, 3.0)
        assert row["max_ft_over_mu_fn_sliding"] == pytest.approx(1.0, abs=1e-9)
        assert abs(row["shearDampDissip_while_sliding"]) <= 1e-12 * row["kinetic_lost"]
        assert row["max_ft_over_mu_fn"] > 1.5


@pytest.mark.parametrize("e,mu,psi", [(0.2, 0.5, 1.0), (0.5, 0.8, 3.0), (0.8, 0.5, 12.0), (0.2, 0.8, 6.0)])
def test_yade_matches_python_integrator_of_its_ordering(e, mu, psi):
    """The pure-Python ``yade`` ordering reproduces YADE's sphere-on-wall impact. Tolerance 1e-6 (relative to the
    impact's scale): same arithmetic in another order; measured agreement ~1e-12."""
    row = oi.run("sphere_wall", e, mu, psi)
    _assert_integrator_matches(row, _python("sphere_wall", e, mu, psi, "yade"))
    assert _python("sphere_wall", e, mu, psi, "yade")["max_ft_over_mu_fn"] == pytest.approx(row["max_ft_over_mu_fn"],
                                                                                          rel=1e-6)


def test_clump_on_wall_follows_its_kappa_while_sticking_dominates():
    """The clump stands on its farthest member (lever 9.0 mm, kappa 4.90 from its inertia): at psi = 1 it rebounds
    with e_n within 0.025 of e (measured 0.019, 0.021: it turns over the contact, which tilts the lever off the
    normal), and the Python integrator on the same kappa, whose lever stays on the normal, gives its e_t within 0.06
    (measured 0.004 at e = 0.5, 0.045 at e = 0.8)."""
    for e in (0.5, 0.8):
        row = oi.run("clump_wall", e, 0.5, 1.0)
        assert row["kappa"] == pytest.approx(4.90, abs=0.01)
        assert row["e_n"] == pytest.approx(e, abs=0.025)
        assert _python("clump_wall", e, 0.5, 1.0, "yade")["e_t"] == pytest.approx(row["e_t"], abs=0.06)


@pytest.mark.parametrize("e,mu,psi", [(0.2, 0.5, 12.0), (0.8, 0.8, 12.0), (0.5, 0.5, 3.0), (0.2, 0.8, 1.0)])
def test_sliding_damping_engine_is_the_damping_on_top_ordering(e, mu, psi):
    """YADE with the drum's sliding-damping engine (preset tangential_damping = 'always') reproduces the pure-Python
    ``damping_on_top`` ordering on the sphere-wall impact, from full sliding to mostly sticking: the engine's
    -cs v_s, cs = 2 betas sqrt(m* ks), lands on the same steps with the same sign. Tolerance 1e-6 as for YADE's
    own ordering (measured agreement to the 6th printed digit)."""
    row = oi.run("sphere_wall", e, mu, psi, tangential_damping="always")
    py = _python("sphere_wall", e, mu, psi, "damping_on_top")
    assert py["e_n"] == pytest.approx(row["e_n"], abs=1e-6)
    assert py["e_t"] == pytest.approx(row["e_t"], abs=1e-6)
    assert py["kinetic_lost"] == pytest.approx(row["kinetic_lost"], rel=1e-6)
    assert py["shear_damping"] == pytest.approx(row["shearDampDissip"], rel=1e-6)


def test_sliding_damping_makes_full_sliding_friction_depend_on_e():
    """In full sliding (psi 12, mu 0.8) the engine adds a friction-like impulse that falls with e (betas falls with
    e): J_t/(mu J_n) exceeds YADE's own by more at e 0.2 than at e 0.8 (the integrator: 3.6 and 2.3 against YADE's
    1.97, whose first sticking steps carry the excess at this fine step, and 1.00)."""
    ratio = {}
    for e in (0.2, 0.8):
        ratio[e] = oi.run("sphere_wall", e, 0.8, FULL_SLIDING_PSI, tangential_damping="always")["effective_friction"] / 0.8
    assert oi.run("sphere_wall", 0.8, 0.8, FULL_SLIDING_PSI)["effective_friction"] / 0.8 == pytest.approx(1.0, abs=0.01)
    assert ratio[0.8] > 1.5
    assert ratio[0.2] > ratio[0.8] + 0.5


@pytest.mark.parametrize("e,mu,psi", [(0.2, 0.5, 12.0), (0.8, 0.8, 12.0), (0.5, 0.5, 3.0), (0.2, 0.8, 1.0),
                                      (0.8, 0.5, 0.5)])
def test_normal_damping_engine_is_the_cap_on_the_elastic_force(e, mu, psi):
    """YADE with the drum's normal-damping engine (preset cap_normal_force = 'elastic': the law at betan = 0, the
    engine adding c_n v_n with the law's clip) reproduces the pure-Python ``yade_fn_el`` ordering on the sphere-wall
    impact, from full sliding to mostly sticking, and rebounds with the asked e. Tolerance 1e-6 as for YADE's own
    ordering."""
    row = oi.run("sphere_wall", e, mu, psi, cap_normal_force="elastic")
    assert row["e_n"] == pytest.approx(e, abs=3e-3)
    _assert_integrator_matches(row, _python("sphere_wall", e, mu, psi, "yade_fn_el"))


def test_normal_damping_engine_lowers_full_sliding_friction_at_low_e_in_yade():
    """In full sliding (psi 12, mu 0.5, the fine step) the cap on the elastic force gives J_t/(mu J_n) below 1 the
    more the lower e (the integrator: 0.806 at e 0.2, 0.985 at e 0.8), the sign opposite to YADE's own law (1.97
    and 1.00) and to EDEM's fall of the angle with e."""
    low = oi.run("sphere_wall", 0.2, 0.5, FULL_SLIDING_PSI, cap_normal_force="elastic")["effective_friction"] / 0.5
    high = oi.run("sphere_wall", 0.8, 0.5, FULL_SLIDING_PSI, cap_normal_force="elastic")["effective_friction"] / 0.5
    assert low < 0.85 < 0.97 < high < 1.0


@pytest.mark.parametrize("e,mu,psi", [(0.2, 0.5, 12.0), (0.8, 0.8, 12.0), (0.5, 0.5, 3.0), (0.2, 0.5, 1.5),
                                      (0.8, 0.5, 2.0), (0.8, 0.5, 0.5)])
def test_capped_damping_engine_is_the_lammps_ordering(e, mu, psi):
    """YADE with the drum's capped-damping engine (preset tangential_damping = 'capped': the law at betas = 0 and
    never capping, the engine capping elastic plus damping and rescaling the spring) reproduces the pure-Python
    ``lammps`` ordering on the sphere-wall impact, from full sliding to mostly sticking: rebound, sliding share and
    every energy, the engine's damping and friction included. Tolerance 1e-6 as for YADE's own ordering. At psi
    1.5 and 2 the contact slides, then sticks again on the rescaled spring (without the rescale e_t is -0.197
    instead of -0.050 at e 0.2, measured)."""
    row = oi.run("sphere_wall", e, mu, psi, tangential_damping="capped")
    py = _python("sphere_wall", e, mu, psi, "lammps")
    _assert_integrator_matches(row, py)
    assert py["friction"] == pytest.approx(row["frictionDissipation"], rel=1e-6, abs=1e-12 * row["kinetic_lost"])
    assert row["max_ft_over_mu_fn"] <= 1.0 + 1e-9       # the total never exceeds the cap


def test_capped_damping_passes_the_sanity_check_in_yade():
    """The issue's sanity check, in YADE: in full sliding (psi 12, mu 0.5) the cap on the total gives J_t/(mu J_n)
    within 1 % of 1 at every e (YADE's own law: about 2 at e 0.2 at this fine step)."""
    for e in E_LEVELS:
        row = oi.run("sphere_wall", e, 0.5, FULL_SLIDING_PSI, tangential_damping="capped")
        assert row["effective_friction"] / 0.5 == pytest.approx(1.0, abs=0.01), e
    assert oi.run("sphere_wall", 0.2, 0.5, FULL_SLIDING_PSI)["effective_friction"] / 0.5 > 1.5
