"""Hertz-Mindlin + cohesion in YADE 2023.02a, mapped from the paper's parameters (runs inside YADE).

Paper parameters (SI): shear_modulus [Pa], poisson_ratio, restitution, static_friction,
rolling_friction, interface_energy [J/m^2]. Mapping (measured numbers in docs/contact_model.md):
- damping: ``restitution_convention`` 'paper' (betan = betas = paper_beta(e), Eqs. 4 and 6 literally;
  YADE clips the tensile damping force, so e_measured > e at low e), 'exact' (betan solved so that the
  clipped law rebounds with e; betas = paper_beta(e)), or 'yade' (YADE's en/es, Thornton 2013 fit);
- cohesion: YADE's DMT-like constant adhesion 4 pi R* gamma_yade, gamma_yade = 3/8 gamma so the
  pull-off equals Eq. 12's 3/2 pi gamma R*;
- rolling: YADE's rolling spring, capped at eta * Rmean * |Fn| with eta = mu_r (Eq. 7's constant torque); or
  (rolling_model 'object') ``ObjectRolling``, Eq. 7 on each particle's own rotation, with YADE's spring off: the
  engine's PyRunner from ``install_engine``, its state found again after a resume by ``ensure_engine``;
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

from yade import (FrictMat, Vector3, Ig2_Facet_Sphere_ScGeom, Ig2_Sphere_Sphere_ScGeom, InteractionLoop, MatchMaker,
                  Ip2_FrictMat_FrictMat_MindlinPhys, Law2_ScGeom_MindlinPhys_Mindlin, O, PyRunner, Sphere)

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


def damping_ratios(p: dict, restitution_convention: str) -> tuple[float, float]:
    """(betan, betas) the Ip2 is given under convention 'paper' or 'exact' ('yade' gives YADE en/es instead)."""
    e = p["restitution"]
    if restitution_convention == "paper":
        return paper_beta(e), paper_beta(e)
    if restitution_convention == "exact":
        return cp.beta_for_restitution(e), paper_beta(e)
    raise ValueError(f"restitution_convention {restitution_convention!r}: betan and betas are given under "
                     "'paper' or 'exact' only")


def _ip2(p: dict, restitution_convention: str) -> Ip2_FrictMat_FrictMat_MindlinPhys:
    if restitution_convention == "yade":
        return Ip2_FrictMat_FrictMat_MindlinPhys(en=p["restitution"], es=p["restitution"])
    if restitution_convention not in CONVENTIONS:
        raise ValueError(f"restitution_convention {restitution_convention!r} not in {CONVENTIONS}")
    betan, betas = damping_ratios(p, restitution_convention)
    return Ip2_FrictMat_FrictMat_MindlinPhys(betan=betan, betas=betas)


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


def scene_loop() -> InteractionLoop:
    """The current scene's InteractionLoop (every scene built here has one): where the engines that add contact
    forces find the law and the Ip2 they complement."""
    return next(e for e in O.engines if isinstance(e, InteractionLoop))


def scene_law() -> Law2_ScGeom_MindlinPhys_Mindlin:
    """The current scene's Mindlin law functor (the loop's only law)."""
    return next(f for f in scene_loop().lawDispatcher.functors if isinstance(f, Law2_ScGeom_MindlinPhys_Mindlin))


def scene_ip2() -> Ip2_FrictMat_FrictMat_MindlinPhys:
    """The current scene's Mindlin Ip2 functor (the loop's only Ip2)."""
    return next(f for f in scene_loop().physDispatcher.functors if isinstance(f, Ip2_FrictMat_FrictMat_MindlinPhys))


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


# ---- Eq. 7 on each particle's own rotation: the object-rolling engine (rolling_model = "object") ----

def _sphere_to_particle() -> dict[int, int]:
    """{sphere body id: its particle's id (the clump's, or the sphere's own)} of the current scene."""
    return {b.id: (b.clumpId if b.isClumpMember else b.id) for b in O.bodies
            if b is not None and isinstance(b.shape, Sphere)}


class ObjectRolling:
    """Eq. 7 as the paper writes it (EDEM's constant directional torque), on each particle's *own* rotation
    (not the relative rotation YADE's Mindlin law resists): tau_p = -min(D_p, C_p) omega_p/|omega_p|, with
    the demand D_p = mu_r sum_c(R_c |Fn_c|) over the particle's contacts (R_c: the contact point's distance from
    the particle's centre of mass) and the cap C_p = I_min |omega_p| / (hold dt), so that a torque cannot reverse
    a spin before its next update (which also stops a particle at rest without chatter). Particles are clumps
    or standalone spheres; walls get nothing. SI units. Run by the PyRunner of ``install_engine`` (iterPeriod =
    hold, between the InteractionLoop and NewtonIntegrator), with YADE's rolling spring off (eta = krot = 0).

    Two intervals [steps], the preset's object_rolling_hold and object_rolling_demand:
    - ``hold``: a torque is computed from the particle's current spin every ``hold`` steps and acts for those
      steps (hold = 1: O.forces.addT, one step; > 1: O.forces.setPermT, released when the particle has no demand);
    - ``demand``: D_p is recomputed from the contacts every ``demand`` steps (a multiple of hold; the walk over the
      interactions is the engine's cost); the torques in between use the last D_p.
    hold = demand is the reference engine of preset paper_object_rolling (10) and paper_object_every_step (1);
    hold 1, demand 10 is paper_eq7's. The demand is recomputed at the first call and every demand / hold calls.

    ``cap`` (the preset's object_rolling_cap): "stop" (above: a torque never reverses a spin within its hold,
    and stops a slow one) or "none", EDEM's constant directional torque as it reads: tau_p = -D_p omega/|omega|
    whatever |omega|, so a slow particle's spin is reversed at every update (a chatter of amplitude about
    D_p hold dt / I_min about zero) instead of held at rest. The stats count as "capped" the updates where
    I_min |omega| / (hold dt) < D_p in both cases (for "none": the updates that reverse the spin).

    Bound to one scene: the particle map, states and inertias of the scene O._sceneObj was, with len(O.bodies)
    bodies, when it bound. Any other scene (O.load, O.reset) or another body count (bodies appended: YADE never
    reuses ids) binds it again, and recomputes the demand; a new scene also restarts the demand schedule and
    forgets the held torques (a saved scene does not hold them: see ``ensure_engine``). Erasing bodies without
    appending any is not seen (an erased particle has no contact, hence no demand). The engine keeps the scene it
    is bound to alive (that is what makes the comparison safe): a replaced scene is freed at the next binding."""

    def __init__(self, mu_r: float, hold: int, demand: int, cap: str = "stop"):
        if isinstance(hold, bool) or int(hold) != hold or hold < 1 \
                or isinstance(demand, bool) or int(demand) != demand or demand < 1 or demand % hold:
            raise ValueError(f"hold {hold!r} and demand {demand!r}: integers >= 1, demand a multiple of hold")
        if cap not in CAPS:
            raise ValueError(f"cap {cap!r} not in {CAPS}")
        self.mu_r, self.hold, self.demand, self.cap = float(mu_r), int(hold), int(demand), cap
        self.calls = 0
        self.scene = None              # the scene bound to (O._sceneObj) and its body count then
        self.n_bodies = -1
        self.held: set = set()         # particles holding a permanent torque (hold > 1)
        self.items: list = []          # (particle id, its State, I_min [kg m^2], D_p [N m]) of each particle in demand
        self.stats = dict.fromkeys(STAT_KEYS, 0)

    @property
    def key(self) -> tuple:
        return self.mu_r, self.hold, self.demand, self.cap

    def bound(self) -> bool:
        """Whether the binding is of the current scene as it is now."""
        return self.scene is not None and self.n_bodies == len(O.bodies) and self.scene == O._sceneObj

    def _bind(self) -> None:
        scene = O._sceneObj
        if self.scene is None or not self.scene == scene:     # another scene: its own schedule, nothing held
            self.calls = 0
            self.held = set()
        self.of = _sphere_to_particle()
        self.particles = sorted(set(self.of.values()))
        self.states = {p: O.bodies[p].state for p in self.particles}
        self.imin = {p: min(st.inertia) for p, st in self.states.items()}    # clumps' inertia does not change
        self.scene, self.n_bodies = scene, len(O.bodies)

    def _update_demand(self) -> None:
        """D_p for every particle from the current contacts: the one walk over the interactions."""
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

    def step(self, dt: float, apply: bool = True) -> int:
        """One call (the PyRunner's, every ``hold`` steps): the demand first when due (or when the scene is not
        the one bound), then each particle's torque; returns the particles torqued. ``apply=False``: the demand
        only (the call counted in its schedule, no torque, nothing recorded)."""
        if not self.bound():
            self._bind()
            self._update_demand()
        elif self.calls % (self.demand // self.hold) == 0:
            self._update_demand()
        self.calls += 1
        if not apply:
            return 0
        inv = 1.0 / (self.hold * dt)
        permanent = self.hold > 1
        put = O.forces.setPermT if permanent else O.forces.addT
        demanded = applied = 0.0
        capped = n = 0
        stop = self.cap == "stop"
        for p, st, imin, d in self.items:
            w = st.angVel
            wn = w.norm()
            demanded += d
            if wn > 0.0:
                tau = imin * wn * inv
                if tau < d:
                    capped += 1
                    if not stop:
                        tau = d
                else:
                    tau = d
                put(p, w * (-tau / wn))
                applied += tau
                n += 1
            else:
                capped += 1
                if permanent:                  # at rest: no torque held over the next steps
                    put(p, Vector3.Zero)
        if permanent:
            held = {item[0] for item in self.items}
            for p in self.held - held:         # no demand any more (contacts gone): release its torque
                if p < len(O.bodies) and O.bodies[p] is not None:
                    put(p, Vector3.Zero)
            self.held = held
        st = self.stats
        st["calls"] += 1
        st["particles"] += len(self.items)
        st["capped"] += capped
        st["demanded_Nm"] += demanded
        st["applied_Nm"] += applied
        return n

    def release(self) -> None:
        """Take back the torques this engine holds in the scene it is bound to (when it is replaced)."""
        if self.held and self.bound():
            for p in self.held:
                O.forces.setPermT(p, Vector3.Zero)
        self.held = set()

    def take_stats(self) -> dict:
        """Totals since the last call, and reset them: calls, particle updates (particles in demand), updates held
        at the cap, and the sums of Eq. 7's demanded and of the applied torque magnitude [N m]."""
        out = dict(self.stats)
        self.stats = dict.fromkeys(STAT_KEYS, 0)
        out["demanded_Nm"], out["applied_Nm"] = float(out["demanded_Nm"]), float(out["applied_Nm"])
        return out


STAT_KEYS = ("calls", "particles", "capped", "demanded_Nm", "applied_Nm")
CAPS = ("stop", "none")
# The process's one object-rolling engine, found by the PyRunner's command and by engine_for: one at a time
# (another set of values replaces it, after releasing its held torques).
_ENGINE: list = [None]


def _engine(mu_r: float, hold: int, demand: int, cap: str = "stop") -> ObjectRolling:
    eng = _ENGINE[0]
    if eng is None or eng.key != (float(mu_r), int(hold), int(demand), cap):
        if eng is not None:
            eng.release()
        eng = _ENGINE[0] = ObjectRolling(mu_r, hold, demand, cap)
    return eng


def rolling_intervals(settings: dict) -> tuple[int, int]:
    """(hold, demand) [steps] from a preset's settings (analysis.study.presets)."""
    return int(settings["object_rolling_hold"]), int(settings["object_rolling_demand"])


def rolling_cap(settings: dict) -> str:
    """The engine's cap from a preset's settings ("stop" where the key is absent: runs made before it)."""
    return str(settings.get("object_rolling_cap", "stop"))


def engine_for(settings: dict, mu_r: float) -> ObjectRolling:
    """The process's engine for these settings and mu_r (made if there is none of them yet; not bound here)."""
    return _engine(mu_r, *rolling_intervals(settings), rolling_cap(settings))


def rolling_command(settings: dict, mu_r: float) -> str:
    """The PyRunner command that runs the engine of these settings (YADE runs it in the builtins' scope)."""
    hold, demand = rolling_intervals(settings)
    cap = rolling_cap(settings)
    tail = "" if cap == "stop" else f", {cap!r}"
    return f"import yade_scripts.contact_model as _cm; _cm.object_rolling_step({float(mu_r)!r}, {hold}, {demand}{tail})"


def object_rolling_step(mu_r: float, hold: int, demand: int, cap: str = "stop") -> int:
    """The PyRunner's entry: one call of the engine of these values at the scene's time step."""
    return _engine(mu_r, hold, demand, cap).step(O.dt)


def labelled_runner(label: str) -> PyRunner | None:
    """The scene's PyRunner ``label`` (a checkpoint's), or None."""
    return next((e for e in O.engines if isinstance(e, PyRunner) and e.label == label), None)


def runner_after_interaction_loop(label: str, command: str, period: int) -> PyRunner:
    """The PyRunner ``label`` running ``command`` every ``period`` steps right after the InteractionLoop, where an
    engine adding contact forces or torques must sit (before NewtonIntegrator integrates them); a scene that has one
    already (a checkpoint) keeps it, with this command and period (its schedule, iterLast, is the scene's)."""
    e = labelled_runner(label)
    if e is not None:
        e.command, e.iterPeriod = command, period
        return e
    runner = PyRunner(command=command, iterPeriod=period, label=label)
    engines = O.engines
    at = next(k for k, e in enumerate(engines) if isinstance(e, InteractionLoop)) + 1
    O.engines = engines[:at] + [runner] + engines[at:]
    return runner


def install_engine(settings: dict, mu_r: float) -> PyRunner:
    """The engine's PyRunner (label 'object_rolling', iterPeriod = hold) in O.engines, right after the
    InteractionLoop (runner_after_interaction_loop). Returns it."""
    return runner_after_interaction_loop("object_rolling", rolling_command(settings, mu_r),
                                         rolling_intervals(settings)[0])


def ensure_engine(settings: dict, mu_r: float) -> ObjectRolling:
    """The engine of these settings bound to the current scene. Call it after loading a scene (a resume): an
    engine meeting a scene binds to it and computes the demand, and with hold > 1 applies the held torques at
    once (O.save does not keep YADE's permanent torques); that call counts in the demand schedule as the
    PyRunner's would. Returns the engine."""
    eng = engine_for(settings, mu_r)
    if not eng.bound():
        eng.step(O.dt, apply=eng.hold > 1)
    return eng
