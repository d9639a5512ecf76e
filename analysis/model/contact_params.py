"""Paper contact parameters -> YADE 2023.02a Hertz-Mindlin parameters (plain Python, no YADE).

Conventions: SI units. "paper" = the EDEM/Tsuji form of the paper's Eqs. 4 and 6;
the JKR interface energy of Eq. 12 is mapped onto YADE's DMT-like constant adhesion.
Restitution conventions (see docs/contact_model.md for the measured numbers):
- ``paper``: betan = betas = paper_beta(e), the literal damping coefficient of Eqs. 4 and 6.
  YADE clips the normal force at zero (no tensile damping force), so the rebound e is higher
  than asked at low e (0.018 -> 0.183).
- ``exact``: betan = beta_for_restitution(e), solved so that YADE's clipped Hertz + damping law
  rebounds with exactly e (what Eqs. 1 + 4 without clipping give); betas = paper_beta(e).
- ``yade``: YADE's own ``en``/``es`` (Thornton 2013 fit).
"""
from __future__ import annotations

import math
from functools import lru_cache


# Rayleigh-time factor (EDEM / YADE): T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766)
_RAYLEIGH_A, _RAYLEIGH_B = 0.1631, 0.8766


def young_from_shear(shear_modulus: float, poisson_ratio: float) -> float:
    """Young's modulus E = 2 G (1 + nu) [Pa]."""
    return 2.0 * shear_modulus * (1.0 + poisson_ratio)


def effective_modulus(young_1: float, poisson_1: float, young_2: float, poisson_2: float) -> float:
    """E* of Eq. 2 [Pa]: 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2."""
    return 1.0 / ((1.0 - poisson_1 ** 2) / young_1 + (1.0 - poisson_2 ** 2) / young_2)


def effective_shear_modulus(shear_1: float, poisson_1: float, shear_2: float, poisson_2: float) -> float:
    """G* of Eq. 5 (Mindlin) [Pa]: 1/G* = (2-nu1)/G1 + (2-nu2)/G2."""
    return 1.0 / ((2.0 - poisson_1) / shear_1 + (2.0 - poisson_2) / shear_2)


def paper_beta(restitution: float) -> float:
    """YADE's ``betan``/``betas`` that reproduce Eqs. 4 and 6 of the paper (Tsuji 1992, EDEM).

    YADE's linear-damping branch uses c = 2 sqrt(m* k) beta with k the tangent stiffness;
    Eq. 4 is c = 2 sqrt(5/6) (-ln e)/sqrt(ln^2 e + pi^2) sqrt(k m*), hence
    beta = sqrt(5/6) (-ln e) / sqrt(ln^2 e + pi^2). For e = 1 this is 0.
    """
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution {restitution} outside (0, 1]")
    ln_e = math.log(restitution)
    return math.sqrt(5.0 / 6.0) * (-ln_e) / math.sqrt(ln_e * ln_e + math.pi ** 2)


def hertz_restitution(beta: float, clip: bool = True) -> float:
    """Rebound velocity ratio of a Hertz contact with damping c = 2 beta sqrt(m* k_t), k_t = dF/d(delta).

    Solves m x'' = -(k x^1.5 + c(x) x') in units where m = k = v0 = 1 (e depends on beta only).
    ``clip=True`` is YADE's law (total normal force never tensile: contact ends when it reaches 0);
    ``clip=False`` is Eqs. 1 + 4 as written (contact ends when the overlap returns to 0).
    """
    if beta < 0:
        raise ValueError(f"beta {beta} < 0")
    c0 = 2.0 * beta * math.sqrt(1.5)  # c = c0 x^(1/4) with m = k = 1

    def rhs(_t, y):
        x, v = y
        if x <= 0.0:
            return [v, 0.0]
        f = x ** 1.5 + c0 * x ** 0.25 * v
        if clip and f < 0.0:
            f = 0.0
        return [v, -f]

    def back_out(_t, y):  # overlap back to 0 (unclipped law)
        return y[0]
    back_out.terminal, back_out.direction = True, -1

    def force_zero(_t, y):  # clipped law: once the force reaches 0 while unloading, it stays 0
        x, v = y
        xp = max(x, 0.0)
        return xp ** 1.5 + c0 * xp ** 0.25 * v if v < 0.0 else 1.0
    force_zero.terminal, force_zero.direction = True, -1
    events = [back_out, force_zero] if clip else [back_out]
    from scipy.integrate import solve_ivp      # here: a YADE job whose convention needs no ODE does not load scipy
    sol = solve_ivp(rhs, (0.0, 200.0), [0.0, 1.0], events=events, rtol=1e-10, atol=1e-13, max_step=0.05)
    for ev in sol.y_events:
        if ev.size:
            return float(-ev[0][1])
    return 0.0


@lru_cache(maxsize=256)
def beta_for_restitution(restitution: float) -> float:
    """``betan`` for which YADE's clipped Hertz law rebounds with exactly ``restitution``."""
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution {restitution} outside (0, 1]")
    if restitution == 1.0:
        return 0.0
    from scipy.optimize import brentq
    return brentq(lambda b: hertz_restitution(b, clip=True) - restitution, 0.0, 50.0, xtol=1e-10)


def yade_gamma_for_paper_energy(interface_energy: float) -> float:
    """YADE ``gamma`` [J/m^2] giving the paper's pull-off force of Eq. 12.

    Eq. 12 (JKR): F_pull = 3/2 pi gamma R*.  YADE 2023.02a: adhesionForce = 4 pi R* gamma_yade.
    Equal pull-off => gamma_yade = 3/8 gamma.
    """
    if interface_energy < 0:
        raise ValueError(f"interface energy {interface_energy} < 0")
    return 0.375 * interface_energy


def jkr_pull_off(interface_energy: float, reduced_radius: float) -> float:
    """Pull-off force of the paper's Eq. 12 [N]: 3/2 pi gamma R* (magnitude)."""
    return 1.5 * math.pi * interface_energy * reduced_radius


def jkr_critical_contact_radius(interface_energy: float, eff_modulus: float, reduced_radius: float) -> float:
    """a_c of Eq. 11 [m]: (9 pi gamma R*^2 / (2 E*) (3/4 - 1/sqrt 2))^(1/3)."""
    return (9.0 * math.pi * interface_energy * reduced_radius ** 2 / (2.0 * eff_modulus)
            * (0.75 - 1.0 / math.sqrt(2.0))) ** (1.0 / 3.0)


def jkr_critical_gap(interface_energy: float, eff_modulus: float, reduced_radius: float) -> float:
    """delta_c of Eq. 10 [m] (negative: a gap): a_c^2/R* - sqrt(4 pi gamma a_c / E*)."""
    a = jkr_critical_contact_radius(interface_energy, eff_modulus, reduced_radius)
    return a * a / reduced_radius - math.sqrt(4.0 * math.pi * interface_energy * a / eff_modulus)


def hertz_overlap(force: float, eff_modulus: float, reduced_radius: float) -> float:
    """Overlap [m] at which Eq. 1 gives ``force``: (3 F / (4 E* sqrt R*))^(2/3)."""
    return (3.0 * force / (4.0 * eff_modulus * math.sqrt(reduced_radius))) ** (2.0 / 3.0)


def rayleigh_time(radius: float, density: float, shear_modulus: float, poisson_ratio: float) -> float:
    """Rayleigh time [s] of a sphere: pi R sqrt(rho/G) / (0.1631 nu + 0.8766)."""
    return math.pi * radius * math.sqrt(density / shear_modulus) / (_RAYLEIGH_A * poisson_ratio + _RAYLEIGH_B)


def rolling_stiffness(rolling_friction: float, radius: float, force_ref: float, angle_to_cap: float = 1e-3,
                      inertia: float | None = None, dt: float | None = None, steps_per_period: float = 30.0) -> float:
    """Rolling spring stiffness krot [N m/rad] for YADE's capped rolling spring.

    The cap mu_r R F_ref is reached after ``angle_to_cap`` rad; if ``inertia`` [kg m^2] and ``dt`` [s]
    are given, krot is lowered so that the undamped rotational period 2 pi sqrt(I/krot) is at least
    ``steps_per_period`` time steps (explicit-integration stability; use the smallest inertia that
    the spring can act on, e.g. one member sphere's 2/5 m r^2: conservative for a clump).
    """
    k = max(rolling_friction, 1e-6) * radius * force_ref / angle_to_cap
    if inertia is not None and dt is not None:
        k = min(k, inertia * (2.0 * math.pi / (steps_per_period * dt)) ** 2)
    return k


def yade_hertz_wall_factor(ref_radius_factor: float = 2.0) -> float:
    """sqrt(R*_yade / r) for Ig2_Facet_Sphere_ScGeom(hertzian=False): the facet's reference radius
    is ``ref_radius_factor`` r, so R* = f r/(f+1) instead of r (sphere on a flat): stiffness x sqrt(2/3)."""
    return math.sqrt(ref_radius_factor / (ref_radius_factor + 1.0))


def compensated_wall_elasticity(young: float, poisson: float, ref_radius_factor: float = 2.0) -> tuple[float, float]:
    """Wall (E_w [Pa], nu_w) making YADE's facet-sphere contact (hertzian=False) equal to Hertz-Mindlin
    sphere-on-flat with the particle's own material, in normal AND tangential stiffness.

    YADE 2023.02a (measured): kno = 4/3 E_y sqrt(R), 1/E_y = (1-nu^2)/E + (1-nu_w^2)/E_w, and
    kso = 8 G_y sqrt(R), 1/G_y = (2-nu)/G + (2-nu_w)/G_w, with R = 2r/3 on a facet. Targets (R = r, the
    particle material on both sides, Eqs. 1, 2, 5): E_y = E*/s, G_y = G*/s, s = yade_hertz_wall_factor().
    Both hold with nu_w = nu and E_w = E/(2 s - 1) (= 1.577 E for the facet's factor s = sqrt(2/3)).
    """
    s = yade_hertz_wall_factor(ref_radius_factor)
    if s <= 0.5:
        raise ValueError(f"ref_radius_factor {ref_radius_factor}: no finite wall modulus compensates it")
    return young / (2.0 * s - 1.0), poisson
