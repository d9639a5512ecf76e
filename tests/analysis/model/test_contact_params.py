"""analysis.model.contact_params against closed forms (no YADE)."""
import math

import pytest

from analysis.model import contact_params as cp


def test_young_from_shear():
    assert cp.young_from_shear(6e6, 0.25) == pytest.approx(15e6)


def test_paper_beta_closed_form_and_limits():
    e = 0.5
    assert cp.paper_beta(e) == pytest.approx(math.sqrt(5 / 6) * math.log(2) / math.sqrt(math.log(2) ** 2 + math.pi ** 2))
    assert cp.paper_beta(1.0) == 0.0
    with pytest.raises(ValueError):
        cp.paper_beta(0.0)


def test_hertz_restitution_undamped_and_unclipped_eq4():
    assert cp.hertz_restitution(0.0) == pytest.approx(1.0, abs=1e-7)
    for e in (0.018, 0.2, 0.8):
        assert cp.hertz_restitution(cp.paper_beta(e), clip=False) == pytest.approx(e, abs=1e-6)
        assert cp.hertz_restitution(cp.paper_beta(e), clip=True) > e  # the clip removes dissipation


def test_beta_for_restitution_inverts_the_clipped_law():
    for e in (0.018, 0.5, 0.982):
        b = cp.beta_for_restitution(e)
        assert b > cp.paper_beta(e)
        assert cp.hertz_restitution(b, clip=True) == pytest.approx(e, abs=1e-8)
    assert cp.beta_for_restitution(1.0) == 0.0


def test_yade_gamma_gives_eq12_pull_off():
    g, r = 0.06, 1e-3
    assert 4 * math.pi * r * cp.yade_gamma_for_paper_energy(g) == pytest.approx(cp.jkr_pull_off(g, r))
    assert cp.jkr_pull_off(g, r) == pytest.approx(1.5 * math.pi * g * r)


def test_jkr_critical_gap_is_a_gap_and_scales():
    """delta_c < 0 (a gap) and delta_c ~ (gamma^2 R / E*^2)^(1/3)."""
    d1 = cp.jkr_critical_gap(0.01, 1e7, 1e-3)
    assert d1 < 0
    assert cp.jkr_critical_gap(0.08, 1e7, 1e-3) == pytest.approx(4 * d1, rel=1e-12)
    assert cp.jkr_critical_gap(0.01, 8e7, 1e-3) == pytest.approx(d1 / 4, rel=1e-12)
    a = cp.jkr_critical_contact_radius(0.01, 1e7, 1e-3)
    assert d1 == pytest.approx(a * a / 1e-3 - math.sqrt(4 * math.pi * 0.01 * a / 1e7), rel=1e-12)


def test_hertz_overlap_inverts_eq1():
    es, r = 8e6, 1e-3
    d = cp.hertz_overlap(0.01, es, r)
    assert 4 / 3 * es * math.sqrt(r) * d ** 1.5 == pytest.approx(0.01)


def test_compensated_wall_reproduces_sphere_on_flat_in_yade_formulas():
    """YADE facet contact: R = 2r/3, E_y and Mindlin G_y of the particle/wall pair."""
    e, nu, r = 15e6, 0.25, 2e-3
    ew, nuw = cp.compensated_wall_elasticity(e, nu)
    g, gw = e / (2 * (1 + nu)), ew / (2 * (1 + nuw))
    kno = 4 / 3 / ((1 - nu ** 2) / e + (1 - nuw ** 2) / ew) * math.sqrt(2 * r / 3)
    kso = 8 / ((2 - nu) / g + (2 - nuw) / gw) * math.sqrt(2 * r / 3)
    assert kno == pytest.approx(4 / 3 * e / (2 * (1 - nu ** 2)) * math.sqrt(r), rel=1e-12)
    assert kso == pytest.approx(8 * g / (2 * (2 - nu)) * math.sqrt(r), rel=1e-12)
    assert cp.yade_hertz_wall_factor() == pytest.approx(math.sqrt(2 / 3))


def test_rolling_stiffness_cap_angle_and_stability_limit():
    k = cp.rolling_stiffness(0.1, 2e-3, 0.01, angle_to_cap=1e-3)
    assert k * 1e-3 == pytest.approx(0.1 * 2e-3 * 0.01)
    inertia, dt = 1e-10, 1e-4
    k2 = cp.rolling_stiffness(0.1, 2e-3, 0.01, inertia=inertia, dt=dt)
    assert k2 <= k
    assert 2 * math.pi * math.sqrt(inertia / k2) == pytest.approx(30 * dt)


def test_rayleigh_time_value():
    t = cp.rayleigh_time(2e-3, 1000.0, 1e6, 0.25)
    assert t == pytest.approx(math.pi * 2e-3 * math.sqrt(1e-3) / (0.1631 * 0.25 + 0.8766))
