"""Hertz-Mindlin + cohesion in YADE 2023.02a, mapped from the paper's parameters (runs inside YADE).

Paper parameters (SI): shear_modulus [Pa], poisson_ratio, restitution, static_friction,
rolling_friction, interface_energy [J/m^2]. Mapping (measured numbers in docs/contact_model.md):
- damping: ``restitution_convention`` 'paper' (betan = betas = paper_beta(e), Eqs. 4 and 6 literally;
  YADE clips the tensile damping force, so e_measured > e at low e), 'exact' (betan solved so that the
  clipped law rebounds with e; betas = paper_beta(e)), or 'yade' (YADE's en/es, Thornton 2013 fit);
- cohesion: YADE's DMT-like constant adhesion 4 pi R* gamma_yade, gamma_yade = 3/8 gamma so the
  pull-off equals Eq. 12's 3/2 pi gamma R*;
- rolling: YADE's rolling spring, capped at eta * Rmean * |Fn| with eta = mu_r (Eq. 7's constant torque);
- walls: Ig2_Facet_Sphere_ScGeom(hertzian=False) (facet reference radius 2r, so R* = 2r/3) with a
  compensating wall E_w, nu_w so that normal and tangential stiffness equal sphere-on-flat Hertz-Mindlin;
  ``patch_wall_contacts`` optionally corrects the wall rolling lever (1.5 r -> r) and wall adhesion;
- clumps: the damping uses member ``state.mass``; ``use_clump_masses_for_damping`` sets it to the clump's.
  Compute the time step with ``rayleigh_time_step`` (density-based) or before that call: YADE's
  utils.RayleighWaveTimeStep uses state.mass and is sqrt(n_members) too large afterwards.
"""
from __future__ import annotations

import gc
import math
import os

from yade import (FrictMat, Vector3, Ig2_Facet_Sphere_ScGeom, Ig2_Sphere_Sphere_ScGeom, InteractionLoop, MatchMaker,
                  Ip2_FrictMat_FrictMat_MindlinPhys, Law2_ScGeom_MindlinPhys_Mindlin, O, Sphere)

from analysis.model import contact_params as cp
from analysis.model.contact_params import paper_beta, yade_gamma_for_paper_energy, young_from_shear

CONVENTIONS = ("paper", "exact", "yade")


def particle_material(p: dict, density: float, label: str = "particle") -> FrictMat:
    """FrictMat for the particles from a parameter dict (paper names, SI units)."""
    return FrictMat(young=young_from_shear(p["shear_modulus"], p["poisson_ratio"]),
                    poisson=p["poisson_ratio"], density=density,
                    frictionAngle=math.atan(p["static_friction"]), label=label)


def wall_material(p: dict, wall_friction: float | None = None, label: str = "wall",
                  compensate: bool = True) -> FrictMat:
    """FrictMat for the drum wall (facets, used with hertzian=False).

    ``compensate=True``: E_w, nu_w from ``compensated_wall_elasticity`` so that a particle sphere on the
    facet has the Hertz (Eq. 1) and Mindlin (Eq. 5) stiffness of a sphere on a flat of the particle's
    own material (without it both are sqrt(2/3) = 0.816 of that). Friction ``wall_friction`` (default:
    the run's static friction); note YADE takes min(particle, wall) unless ``wall_friction_matcher``
    is passed to ``interaction_loop``.
    """
    mu = p["static_friction"] if wall_friction is None else wall_friction
    young = young_from_shear(p["shear_modulus"], p["poisson_ratio"])
    poisson = p["poisson_ratio"]
    if compensate:
        young, poisson = cp.compensated_wall_elasticity(young, poisson)
    return FrictMat(young=young, poisson=poisson, density=1000.0, frictionAngle=math.atan(mu), label=label)


def wall_friction_matcher(particle_mat_id: int, wall_mat_id: int, wall_friction: float) -> MatchMaker:
    """MatchMaker for Ip2.frictAngle: atan(wall_friction) on particle-wall pairs, min() elsewhere."""
    return MatchMaker(matches=[(particle_mat_id, wall_mat_id, math.atan(wall_friction))], algo="min")


def rolling_stiffness(p: dict, radius: float, force_ref: float, angle_to_cap: float = 1e-3,
                      inertia: float | None = None, dt: float | None = None) -> float:
    """Rolling spring stiffness krot [N m/rad]: the cap mu_r R F_ref is reached after ``angle_to_cap`` rad,
    lowered (if ``inertia`` [kg m^2] and ``dt`` [s] are given) to keep >= 30 steps per rotational period."""
    return cp.rolling_stiffness(p["rolling_friction"], radius, force_ref, angle_to_cap, inertia, dt)


def _ip2(p: dict, restitution_convention: str) -> Ip2_FrictMat_FrictMat_MindlinPhys:
    e = p["restitution"]
    if restitution_convention == "paper":
        return Ip2_FrictMat_FrictMat_MindlinPhys(betan=paper_beta(e), betas=paper_beta(e))
    if restitution_convention == "exact":
        return Ip2_FrictMat_FrictMat_MindlinPhys(betan=cp.beta_for_restitution(e), betas=paper_beta(e))
    if restitution_convention == "yade":
        return Ip2_FrictMat_FrictMat_MindlinPhys(en=e, es=e)
    raise ValueError(f"restitution_convention {restitution_convention!r} not in {CONVENTIONS}")


def interaction_loop(p: dict, radius: float, force_ref: float,
                     restitution_convention: str = "paper", dt: float | None = None,
                     inertia: float | None = None, angle_to_cap: float = 1e-3,
                     frict_angle: MatchMaker | None = None, wall_hertzian: bool = False) -> InteractionLoop:
    """The InteractionLoop (Ig2 sphere-sphere and facet-sphere, Mindlin Ip2 and Law2).

    ``radius`` [m]: member sphere radius; ``force_ref`` [N]: typical normal force (sets krot);
    ``dt``/``inertia``: optional stability limit of krot; ``frict_angle``: e.g. wall_friction_matcher().
    ``wall_hertzian`` must match the wall material (wall_material(compensate=True) is for False).
    """
    ip2 = _ip2(p, restitution_convention)
    ip2.gamma = yade_gamma_for_paper_energy(p["interface_energy"])
    ip2.eta = p["rolling_friction"]
    # eta = 0 would leave YADE's spring uncapped (cap applies only if eta Rmean |Fn| > 0): no spring then
    ip2.krot = rolling_stiffness(p, radius, force_ref, angle_to_cap, inertia, dt) if p["rolling_friction"] > 0 else 0.0
    ip2.ktwist = 0.0
    if frict_angle is not None:
        ip2.frictAngle = frict_angle
    law = Law2_ScGeom_MindlinPhys_Mindlin(includeAdhesion=p["interface_energy"] > 0, includeMoment=True)
    return InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom(hertzian=wall_hertzian)],
                           [ip2], [law])


def use_clump_masses_for_damping() -> int:
    """Set every clump member's ``state.mass`` to its clump's mass; returns the number changed.

    YADE's Mindlin damping takes m* from the *member* spheres; EDEM (and the paper's m*) use the
    particle's mass. Members are not integrated by NewtonIntegrator (gravity, kinetic energy and
    utils.kineticEnergy use the clump's mass: tested), but utils.RayleighWaveTimeStep/PWaveTimeStep
    read state.mass and become sqrt(n_members) too large: use ``rayleigh_time_step`` instead.
    Call again after any change of clump masses (O.bodies.updateClumpProperties leaves members alone).
    """
    n = 0
    for b in O.bodies:
        if b is not None and b.isClump:
            m = b.state.mass
            for mid in b.shape.members.keys():
                O.bodies[mid].state.mass = m
                n += 1
    return n


def rayleigh_time_step(fraction: float = 0.2) -> float:
    """``fraction`` x the smallest Rayleigh time over sphere bodies [s], from the material density, radius,
    Young's modulus and Poisson ratio only (facets ignored, as in YADE and EDEM)."""
    best = math.inf
    for b in O.bodies:
        if b is None or not isinstance(b.shape, Sphere):
            continue
        m = b.material
        g = m.young / (2.0 * (1.0 + m.poisson))
        best = min(best, cp.rayleigh_time(b.shape.radius, m.density, g, m.poisson))
    if not math.isfinite(best):
        raise ValueError("rayleigh_time_step: no sphere in O.bodies")
    return fraction * best


def patch_wall_contacts(wall_ids, eta: float, wall_gamma_yade: float = 0.0) -> int:
    """Correct facet-sphere contacts made with hertzian=False: rolling cap lever 1.5 r -> r (maxBendPl = eta r)
    and adhesion 4 pi R* gamma_yade with R* = 2r/3 -> 4 pi r ``wall_gamma_yade`` (sphere on a flat; 0 = none).

    Ip2 sets these once per contact, so patched values persist; returns the number of contacts patched.
    Run periodically (e.g. every few steps); unpatched new contacts keep YADE's values until then.
    """
    n = 0
    for wid in wall_ids:
        for inter in O.interactions.withBody(wid):
            if not inter.isReal:
                continue
            r = inter.geom.refR2 if inter.id1 == wid else inter.geom.refR1
            lever = eta * r
            if inter.phys.maxBendPl != lever:
                inter.phys.maxBendPl = lever
                inter.phys.adhesionForce = 4.0 * math.pi * r * wall_gamma_yade
                n += 1
    return n


def apply_object_rolling_torques(mu_r: float, dt: float, every: int = 1) -> int:
    """Eq. 7 as the paper writes it (EDEM's constant directional torque): each particle gets
    tau = -mu_r sum_c(R_c |Fn_c|) omega/|omega|, with R_c the contact point's distance from the particle's
    centre of mass and omega the particle's *own* angular velocity (not the relative rotation YADE's Mindlin
    law resists). Call between the InteractionLoop and NewtonIntegrator (a PyRunner with iterPeriod=every),
    with YADE's rolling spring off (eta = krot = 0). every = 1: a one-step torque (O.forces.addT);
    every = N > 1: a permanent torque (O.forces.setPermT) held for the next N steps, then recomputed (the Python
    loop over the contacts is the cost). The torque is capped so that it cannot reverse the spin before the
    next update (|tau| <= I_min |omega| / (every dt)), which also stops the chatter of a constant torque at
    rest. Particles are clumps (or standalone spheres); walls get nothing. Returns the number of particles
    torqued. SI units."""
    acc: dict[int, float] = {}
    if _PARTICLE_OF.get("n_bodies") != len(O.bodies):     # bodies added or another scene: bind it first
        bind_particles()
    of, pos = _PARTICLE_OF["of"], {}
    for i in O.interactions.all(True):
        cp, fn = i.geom.contactPoint, i.phys.normalForce.norm()
        for bid in (i.id1, i.id2):
            pid = of.get(bid)
            if pid is None:        # a wall
                continue
            p = pos.get(pid)
            if p is None:
                p = pos[pid] = O.bodies[pid].state.pos
            acc[pid] = acc.get(pid, 0.0) + (cp - p).norm() * fn
    n = 0
    held = _PERMANENT_TORQUES
    for pid in [k for k in held if k not in acc]:      # contacts gone (or another scene): release the torque
        held.discard(pid)
        if pid < len(O.bodies) and O.bodies[pid] is not None:
            O.forces.setPermT(pid, Vector3.Zero)
    demanded = applied = 0.0
    capped = 0
    for pid, lever_force in acc.items():
        st = O.bodies[pid].state
        w = st.angVel.norm()
        demand = mu_r * lever_force
        tau = min(demand, min(st.inertia) * w / (every * dt)) if w > 0.0 else 0.0
        torque = -tau * st.angVel / w if w > 0.0 else Vector3.Zero
        if every == 1:
            O.forces.addT(pid, torque)
        else:
            O.forces.setPermT(pid, torque)
            held.add(pid)
        n += int(w > 0.0)
        demanded += demand
        applied += tau
        capped += int(tau < demand)
    _record_update(len(acc), capped, demanded, applied)
    return n


# Running totals of apply_object_rolling_torques since the last take_object_rolling_stats(): calls, particle
# updates, updates held at the cap, and the sums of Eq. 7's demanded and of the applied torque magnitude [N m].
OBJECT_ROLLING_STATS: dict = {"calls": 0, "particles": 0, "capped": 0, "demanded_Nm": 0.0, "applied_Nm": 0.0}


def take_object_rolling_stats() -> dict:
    """The engine's running totals (OBJECT_ROLLING_STATS) since the last call, and reset them."""
    out = dict(OBJECT_ROLLING_STATS)
    for k in OBJECT_ROLLING_STATS:
        OBJECT_ROLLING_STATS[k] = 0 if isinstance(OBJECT_ROLLING_STATS[k], int) else 0.0
    return out


_PERMANENT_TORQUES: set = set()     # bodies holding a permanent torque from apply_object_rolling_torques
_PARTICLE_OF: dict = {}             # bind_particles(): {"n_bodies": len(O.bodies), "of": {sphere id: particle id}}


def _sphere_to_particle() -> dict[int, int]:
    """{sphere body id: its particle's id (the clump's, or the sphere's own)} of the current scene."""
    return {b.id: (b.clumpId if b.isClumpMember else b.id) for b in O.bodies
            if b is not None and isinstance(b.shape, Sphere)}


def _record_update(particles: int, capped: int, demanded: float, applied: float) -> None:
    """Add one engine call to OBJECT_ROLLING_STATS (particles updated, held at the cap, torque sums [N m])."""
    st = OBJECT_ROLLING_STATS
    st["calls"] += 1
    st["particles"] += particles
    st["capped"] += capped
    st["demanded_Nm"] += demanded
    st["applied_Nm"] += applied


def bind_particles() -> int:
    """Record which particle (clump, or the sphere itself) each sphere body belongs to, for
    apply_object_rolling_torques (3x faster in a 627-clump drum than body lookups per contact). That function
    binds again whenever len(O.bodies) differs from the bound count; call this yourself only after replacing
    the scene by one with the same number of bodies (O.load of another scene). Returns the spheres bound."""
    of = _sphere_to_particle()
    _PARTICLE_OF.clear()
    _PARTICLE_OF.update(n_bodies=len(O.bodies), of=of)
    _OBJECT_ROLLING.clear()             # ObjectRolling engines bind themselves again on their next call
    return len(of)


class ObjectRolling:
    """Eq. 7 on each particle's own rotation (as apply_object_rolling_torques), split by cost: the demand
    D_p = mu_r sum_c(R_c |Fn_c|) of each particle (the walk over the contacts, the expensive part) is
    recomputed every ``demand_every`` calls; the torque -min(D_p, I_min |omega| / dt) omega/|omega| is applied
    at every call (O.forces.addT: call it every step). The cap then only stops a spin within one step, and the
    demand is at most ``demand_every`` steps old. SI units. Bound to the scene it first sees; binds again
    when the number of bodies changes, the scene carries no tag of this binding (a scene made or saved
    elsewhere), or the iteration went back (O.load of an earlier state in this process). After loading a
    scene at the iteration last seen, call bind_particles() (which drops every engine's binding)."""

    def __init__(self, mu_r: float, demand_every: int):
        if demand_every < 1:
            raise ValueError(f"demand_every {demand_every!r} must be >= 1")
        self.mu_r, self.demand_every = float(mu_r), int(demand_every)
        self.calls = 0
        self.n_bodies = -1
        self.last_iter = -1
        self.items: list = []          # (particle id, its State, I_min [kg m^2], demand [N m]) per particle

    def _bind(self) -> None:
        self.of = _sphere_to_particle()
        self.particles = sorted(set(self.of.values()))
        self.states = {p: O.bodies[p].state for p in self.particles}
        self.imin = {p: min(st.inertia) for p, st in self.states.items()}    # clumps' inertia does not change
        self.n_bodies = len(O.bodies)
        _BIND_COUNT[0] += 1
        self.token = f"{os.getpid()}-{_BIND_COUNT[0]}"
        O.tags["object_rolling_bound"] = self.token     # a scene loaded or made since carries another tag

    def _bound_to_this_scene(self) -> bool:
        tags = O.tags
        return (self.n_bodies == len(O.bodies) and O.iter >= self.last_iter
                and "object_rolling_bound" in tags.keys() and tags["object_rolling_bound"] == self.token)

    def update_demand(self) -> None:
        """D_p for every particle from the current contacts (walls get nothing)."""
        if not self._bound_to_this_scene():
            self._bind()
        self.last_iter = O.iter
        states, get = self.states, self.of.get
        acc = dict.fromkeys(self.particles, 0.0)
        pos = {p: st.pos for p, st in states.items()}
        # the list of ~2k interaction wrappers would trigger Python's cyclic collector, whose full passes over
        # the interpreter's heap doubled this walk's cost on average (measured): nothing here makes cycles
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            for i in O.interactions.all(True):
                cpt = i.geom.contactPoint
                fn = i.phys.normalForce.norm()
                p = get(i.id1)
                if p is not None:
                    acc[p] += (cpt - pos[p]).norm() * fn
                p = get(i.id2)
                if p is not None:
                    acc[p] += (cpt - pos[p]).norm() * fn
        finally:
            if was_enabled:
                gc.enable()
        mu_r, imin = self.mu_r, self.imin
        self.items = [(p, states[p], imin[p], mu_r * d) for p, d in acc.items() if d > 0.0]

    def step(self, dt: float) -> int:
        """Apply this step's torques (recomputing the demand first when due); returns the particles torqued."""
        if self.calls % self.demand_every == 0 or not self._bound_to_this_scene():
            self.update_demand()
        self.calls += 1
        self.last_iter = O.iter
        add, inv_dt = O.forces.addT, 1.0 / dt
        demanded = applied = 0.0
        capped = n = 0
        for p, st, imin, d in self.items:
            w = st.angVel
            wn = w.norm()
            demanded += d
            if wn > 0.0:
                tau = imin * wn * inv_dt
                if tau < d:
                    capped += 1
                else:
                    tau = d
                add(p, w * (-tau / wn))
                applied += tau
                n += 1
            else:
                capped += 1
        _record_update(len(self.items), capped, demanded, applied)
        return n


_OBJECT_ROLLING: dict = {}          # (mu_r, demand_every) -> ObjectRolling of this process
_BIND_COUNT = [0]


def object_rolling_step(mu_r: float, dt: float, demand_every: int) -> int:
    """PyRunner entry of ObjectRolling (iterPeriod = 1, between the InteractionLoop and NewtonIntegrator)."""
    key = (float(mu_r), int(demand_every))
    eng = _OBJECT_ROLLING.get(key)
    if eng is None:
        eng = _OBJECT_ROLLING[key] = ObjectRolling(mu_r, demand_every)
    return eng.step(dt)
