"""A single Hertz-Mindlin contact in an oblique impact, integrated in plain Python (no YADE), with several
orderings of tangential damping and the Coulomb cap; and the Coulomb-impulse closed forms it is checked against.

The body: mass m, moment of inertia I about the axis t x n (t the tangential direction of the impact, n the
contact normal), its contact point on the line through its centre of mass along -n at a lever L (a sphere: L = r;
a clump standing on a member sphere right below its centre of mass: L = that member's distance + r). Then a
tangential impulse changes no normal velocity and a normal impulse no spin, and the contact is two coupled 1D
problems. The target (a wall, or a fixed body) does not move.

Normal law (YADE 2023.02a's Law2_ScGeom_MindlinPhys_Mindlin): Fn_el = kno d^1.5, kn = 1.5 kno sqrt(d),
ks = kso sqrt(d), cn = 2 betan sqrt(m_d kn), cs = 2 betas sqrt(m_d ks) (m_d: the damping mass); the applied normal
force Fn = max(Fn_el - cn vn, 0) (vn the separation speed; clipped at zero: no adhesion). The elastic tangential
force is incremental: E -= ks u dt (u the contact point's tangential speed). Orderings of the tangential part:

- ``yade``: Coulomb test on E alone against mu Fn; sliding: E scaled to mu Fn and F_t = E (no damping);
  sticking: F_t = E - cs u, not capped (|F_t| may exceed mu Fn). YADE 2023.02a and LIGGGHTS 3.8.0.
- ``lammps``: the trial total E - cs u is capped at mu Fn and the spring rescaled so that E - cs u = F_t
  (E = F_t + cs u): LAMMPS granular styles, MercuryDPM. |F_t| never exceeds mu Fn.
- ``yade_fn_el`` / ``lammps_fn_el``: the same, with the cap on mu Fn_el (the normal damping kept out of the cap).
- ``damping_on_top``: E capped at mu Fn, then - cs u added while sliding too (no real code does this; it shows
  what a damping force outside the cap would do).

Time stepping is YADE's leapfrog: the force at step k from the positions at k and the velocities at k - 1/2,
then v += F/m dt, x += v dt; the contact starts at the first step with d > 0 and ends at the first step with
d <= 0. The contact point is the middle of the overlap (YADE's), at L - d/2 from the centre of mass: the lever of
both the torque and the contact point's velocity.

Sign conventions: n points from the target to the body; vn > 0 separates. t is the impact's tangential
direction, vt > 0 before impact. w = omega . (t x n), so the contact point's tangential velocity is vt + L w
(rolling without slip: vt + L w = 0). Tangential restitution e_t = (vt' + L w') / (vt + L w).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

ORDERINGS = ("yade", "lammps", "yade_fn_el", "lammps_fn_el", "damping_on_top")
SPHERE_INERTIA_FACTOR = 0.4   # I = 2/5 m r^2


@dataclass(frozen=True)
class Body:
    """The impacting body: mass [kg], inertia about t x n [kg m^2], lever L [m] from its centre of mass to the
    contact point, and the damping mass m_d [kg] (YADE: the member's state.mass; a fixed target: the body's)."""
    mass: float
    inertia: float
    lever: float
    damping_mass: float

    @property
    def kappa(self) -> float:
        """1 + m L^2 / I: a tangential impulse J at the contact point changes its speed by kappa J / m
        (a sphere: 3.5)."""
        return 1.0 + self.mass * self.lever ** 2 / self.inertia


@dataclass(frozen=True)
class Law:
    """Hertz-Mindlin constants: kno [N/m^1.5] (Fn = kno d^1.5), kso [N/m^1.5] (ks = kso sqrt(d)), betan, betas,
    mu (Coulomb)."""
    kno: float
    kso: float
    betan: float
    betas: float
    mu: float


def hertz_constants(e_star: float, g_star: float, r_star: float) -> tuple[float, float]:
    """(kno, kso) = (4/3 E* sqrt(R*), 8 G* sqrt(R*)) (Eqs. 1, 5)."""
    return 4.0 / 3.0 * e_star * math.sqrt(r_star), 8.0 * g_star * math.sqrt(r_star)


@dataclass
class Result:
    """One impact: restitutions, rebound, force ratios, sliding share, energies [J]."""
    e_n: float
    e_t: float
    spin: float                 # w' [rad/s], in the sign convention of the module docstring
    rebound_angle: float        # atan(vt'/vn') of the centre of mass [deg], from the normal
    max_ft_over_mu_fn: float    # max |F_t| / (mu Fn) over the steps with Fn > 0 (Fn: the applied normal force)
    sliding_share: float        # steps at the cap / contact steps
    steps: int
    kinetic_lost: float
    normal_damping: float       # sum of the normal viscous force times the normal speed, as YADE's normDampDissip
    shear_damping: float        # sum of cs u^2 dt over the steps whose force holds a damping term
    friction: float             # sum over the sliding steps of |F_t| |u| dt (lammps: the whole capped force)
    spring_left: float          # elastic tangential energy E^2 / (2 ks) left when the contact ends (lost too)
    history: dict = field(default_factory=dict)


def impact(body: Body, law: Law, vn: float, vt: float, dt: float, ordering: str = "yade", gap: float = 1e-6,
           record: bool = False, max_steps: int = 1_000_000) -> Result:
    """Integrate one impact: the body approaches at normal speed ``vn`` > 0 and tangential speed ``vt`` [m/s],
    without spin, from ``gap`` [m]; returns its Result (``record``: per-step histories of Fn, F_t, u, sliding)."""
    if ordering not in ORDERINGS:
        raise ValueError(f"ordering {ordering!r} not in {ORDERINGS}")
    lammps = ordering.startswith("lammps")
    fn_el_cap = ordering.endswith("fn_el")
    m, inertia, lev, md = body.mass, body.inertia, body.lever, body.damping_mass
    d = -gap                        # the overlap
    v_n, v_t, w = -vn, vt, 0.0      # v_n: separation speed (approach: negative)
    elastic = 0.0
    touched = False
    steps = n_slide = 0
    max_ratio = 0.0
    e_nd = e_sd = e_fr = 0.0
    spring_left = 0.0
    hist = {"fn": [], "ft": [], "u": [], "sliding": []} if record else {}
    ke0 = 0.5 * m * (vn ** 2 + vt ** 2)
    for _ in range(max_steps):
        if d > 0.0:
            touched = True
            steps += 1
            sd = math.sqrt(d)
            fn_el = law.kno * d * sd
            kn, ks = 1.5 * law.kno * sd, law.kso * sd
            cn, cs = 2.0 * law.betan * math.sqrt(md * kn), 2.0 * law.betas * math.sqrt(md * ks)
            u = v_t + (lev - 0.5 * d) * w        # the contact point: the middle of the overlap
            elastic -= ks * u * dt
            visc = cn * v_n                       # YADE's normalViscous (approach: negative, i.e. repulsive)
            fn = fn_el - visc
            if fn < 0.0:
                visc, fn = fn_el, 0.0             # clipped: the viscous part cancels the elastic one
            e_nd += visc * v_n * dt
            cap = law.mu * (fn_el if fn_el_cap else fn)
            if lammps:
                trial = elastic - cs * u
                sliding = abs(trial) > cap
                if sliding:
                    ft = math.copysign(cap, trial)
                    elastic = ft + cs * u
                    e_fr += abs(ft * u) * dt
                else:
                    ft = trial
                    e_sd += cs * u * u * dt
            else:
                sliding = abs(elastic) > cap
                if sliding:
                    elastic = math.copysign(cap, elastic)
                    ft = elastic
                    e_fr += abs(ft * u) * dt
                    if ordering == "damping_on_top":
                        ft = elastic - cs * u
                        e_sd += cs * u * u * dt
                else:
                    ft = elastic - cs * u
                    e_sd += cs * u * u * dt
            n_slide += sliding
            if fn > 0.0 and law.mu > 0.0:
                max_ratio = max(max_ratio, abs(ft) / (law.mu * fn))
            if record:
                hist["fn"].append(fn)
                hist["ft"].append(ft)
                hist["u"].append(u)
                hist["sliding"].append(bool(sliding))
            v_n += fn / m * dt
            v_t += ft / m * dt
            w += ft * (lev - 0.5 * d) / inertia * dt
            spring_left = elastic * elastic / (2.0 * ks) if ks > 0 else 0.0
        elif touched:
            break
        d -= v_n * dt
    else:
        raise ValueError("impact: the contact did not end")
    ke1 = 0.5 * m * (v_n ** 2 + v_t ** 2) + 0.5 * inertia * w ** 2
    return Result(e_n=v_n / vn, e_t=(v_t + lev * w) / vt, spin=w, rebound_angle=math.degrees(math.atan2(v_t, v_n)),
                  max_ft_over_mu_fn=max_ratio, sliding_share=n_slide / steps, steps=steps, kinetic_lost=ke0 - ke1,
                  normal_damping=e_nd, shear_damping=e_sd, friction=e_fr, spring_left=spring_left, history=hist)


def sliding_tangential_restitution(kappa: float, mu: float, e_n: float, psi: float) -> float:
    """Coulomb impulse theory, sliding throughout: the tangential impulse is mu (1 + e_n) m vn, so the contact
    point's tangential restitution is 1 - kappa mu (1 + e_n) / psi, psi = vt/vn (a sphere: kappa = 3.5)."""
    return 1.0 - kappa * mu * (1.0 + e_n) / psi


def sliding_threshold(kappa: float, mu: float, e_n: float) -> float:
    """The smallest psi = vt/vn at which a rigid-body Coulomb contact slides throughout: kappa mu (1 + e_n)."""
    return kappa * mu * (1.0 + e_n)


def effective_friction(e_t: float, kappa: float, e_n: float, psi: float) -> float:
    """The tangential-over-normal impulse ratio J_t/J_n = (1 - e_t) psi / (kappa (1 + e_n)) of a measured impact:
    mu in full sliding with a cap on the applied normal force, whatever e."""
    return (1.0 - e_t) * psi / (kappa * (1.0 + e_n))


def markdown(data: dict, case: str = "sphere_wall", dt_over_rayleigh: float = 0.02, psis=(1.0, 3.0, 12.0)) -> str:
    """The write-up's table from the committed JSON (yade_scripts.oblique_impact): per mu, psi and e, YADE's measured
    e_n, e_t, J_t/(mu J_n), max |F_t|/(mu Fn), sliding share and energy split, then J_t/(mu J_n) of every ordering."""
    fields = data["python_fields"]
    rows = [r for r in data["rows"] if r["case"] == case and abs(r["dt_over_rayleigh"] - dt_over_rayleigh) < 1e-12]
    head = ("| mu | psi | e | e_n | e_t (closed form, sliding) | J_t/(mu J_n) | max Ft/(mu Fn) | sliding steps | "
            "normal damp. / shear damp. / friction, % of KE lost | " + " | ".join(ORDERINGS) + " |")
    out = [head, "|" + "---|" * (10 + len(ORDERINGS) - 1)]
    for r in sorted(rows, key=lambda r: (r["mu"], r["psi"], r["e"])):
        if r["psi"] not in psis:
            continue
        ke = r["kinetic_lost"]
        split = " / ".join(f"{100 * r[k] / ke:.0f}" for k in ("normDampDissip", "shearDampDissip", "frictionDissipation"))
        orders = " | ".join(f"{r['python'][o][fields.index('effective_friction')] / r['mu']:.3f}" for o in ORDERINGS)
        out.append(f"| {r['mu']} | {r['psi']:g} | {r['e']} | {r['e_n']:.3f} | {r['e_t']:.3f} "
                   f"({r['closed_form_sliding_e_t']:.3f}) | {r['effective_friction'] / r['mu']:.3f} | "
                   f"{r['max_ft_over_mu_fn']:.2f} | {r['sliding_share']:.2f} | {split} | {orders} |")
    return "\n".join(out)
