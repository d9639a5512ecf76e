"""The pure-Python single-contact integrator (analysis.model.oblique_contact) against closed forms, without YADE:
the Hertz + damping ODE of contact_params for the normal rebound, Coulomb's impulse ratio, and the orderings' caps."""
import math

import pytest

from analysis.model import contact_params as cp
from analysis.model import oblique_contact as oc

G, NU, RHO, R = 6.0e6, 0.25, 1344.85, 2.242e-3


def _setup(e, mu):
    young = cp.young_from_shear(G, NU)
    kno, kso = oc.hertz_constants(cp.effective_modulus(young, NU, young, NU), cp.effective_shear_modulus(G, NU, G, NU), R)
    m = RHO * 4.0 / 3.0 * math.pi * R ** 3
    body = oc.Body(m, oc.SPHERE_INERTIA_FACTOR * m * R * R, R, m)
    law = oc.Law(kno, kso, cp.beta_for_restitution(e), cp.paper_beta(e), mu)
    return body, law, 0.02 * cp.rayleigh_time(R, RHO, G, NU)


@pytest.mark.parametrize("e", (0.2, 0.5, 0.8))
def test_normal_rebound_is_the_clipped_ode(e):
    """beta_for_restitution(e) is solved on the clipped Hertz ODE: the leapfrog gives e within 3e-3 (its time-step
    error at 0.02 T_R, ~200 steps)."""
    body, law, dt = _setup(e, 0.5)
    assert oc.impact(body, law, 0.5, 0.5, dt).e_n == pytest.approx(e, abs=3e-3)


def test_frictionless_contact_keeps_tangential_motion():
    body, law, dt = _setup(0.5, 0.0)
    r = oc.impact(body, law, 0.5, 1.0, dt, "lammps")
    assert r.e_t == pytest.approx(1.0, abs=1e-12) and r.spin == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("ordering", oc.ORDERINGS)
def test_caps(ordering):
    """LAMMPS-type caps never exceed mu Fn; YADE's exceeds it while sticking; all give e_n alike (same normal law)."""
    body, law, dt = _setup(0.2, 0.5)
    r = oc.impact(body, law, 0.5, 2.0, dt, ordering)
    if ordering == "lammps":
        assert r.max_ft_over_mu_fn <= 1.0 + 1e-12
    if ordering == "yade":
        assert r.max_ft_over_mu_fn > 1.5
    assert r.e_n == pytest.approx(oc.impact(body, law, 0.5, 2.0, dt, "yade").e_n, abs=1e-12)


def test_effective_friction_inverts_the_closed_form():
    et = oc.sliding_tangential_restitution(3.5, 0.5, 0.4, 6.0)
    assert oc.effective_friction(et, 3.5, 0.4, 6.0) == pytest.approx(0.5, rel=1e-12)
    assert oc.sliding_threshold(3.5, 0.5, 0.4) == pytest.approx(2.45, rel=1e-12)
