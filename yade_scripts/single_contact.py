"""Small YADE scenes for closed-form checks of the contact model (runs inside YADE).

Every builder resets the scene (O.reset()), uses no gravity unless told, and returns plain numbers.
Defaults: member radius 2.242 mm, the paper's real density and centre-point run (G = 6 MPa, nu = 0.25,
e = 0.5, mu = 0.5, mu_r = 0.125, gamma = 0.06 J/m^2). SI units.
"""
from __future__ import annotations

import math

from yade import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, ForceResetter, InsertionSortCollider, NewtonIntegrator, O,
                  utils)

from analysis.model import contact_params as cp
from yade_scripts import contact_model as cm

RADIUS = 2.242e-3  # the clump template's member radius (studies/acerola_ccd/clump_template.json)
DENSITY = 1344.85
CENTRE = {"shear_modulus": 6.0e6, "poisson_ratio": 0.25, "restitution": 0.5, "static_friction": 0.5,
          "rolling_friction": 0.125, "interface_energy": 0.06}


def params(**kw) -> dict:
    """The centre-point parameter dict with overrides."""
    p = dict(CENTRE)
    p.update(kw)
    return p


def rayleigh(p: dict, radius: float = RADIUS, density: float = DENSITY) -> float:
    """Rayleigh time of a member sphere [s]."""
    return cp.rayleigh_time(radius, density, p["shear_modulus"], p["poisson_ratio"])


def scene(p: dict, convention: str = "exact", gravity=(0.0, 0.0, 0.0), dt_fraction: float = 0.01,
          radius: float = RADIUS, force_ref: float = 1e-2, compensate_wall: bool = True,
          wall_hertzian: bool = False, loop=None, **loop_kw):
    """Reset and set engines; returns (particle material, wall material). ``loop`` overrides the
    InteractionLoop (e.g. to test raw YADE settings); dt = dt_fraction x Rayleigh time."""
    O.reset()
    mat = cm.particle_material(p, DENSITY)
    wall = cm.wall_material(p, compensate=compensate_wall)
    O.materials.append(mat)
    O.materials.append(wall)
    il = loop if loop is not None else cm.interaction_loop(p, radius, force_ref, convention,
                                                          wall_hertzian=wall_hertzian, **loop_kw)
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]), il,
                 NewtonIntegrator(gravity=gravity, damping=0.0, label="newton")]
    O.dt = dt_fraction * rayleigh(p, radius)
    return mat, wall


def floor(wall, size: float = 0.2) -> int:
    """A fixed facet in the plane z = 0 (big triangle round the origin); returns its id."""
    return O.bodies.append(utils.facet(((-size, -size, 0), (size, -size, 0), (0, 1.5 * size, 0)), material=wall))


def n_real() -> int:
    """Number of real interactions."""
    return sum(1 for i in O.interactions if i.isReal)


def run_collision(max_steps: int = 400000) -> int:
    """Step until a contact was made and all contacts are gone; returns steps (ValueError if never)."""
    touched = False
    for k in range(max_steps):
        O.step()
        n = n_real()
        touched = touched or n > 0
        if touched and n == 0:
            return k + 1
    raise ValueError("run_collision: contact did not end")


def head_on_restitution(p: dict, convention: str = "exact", v: float = 0.5, **kw) -> float:
    """Two equal spheres, relative approach speed v [m/s]: separation/approach speed ratio."""
    mat, _ = scene(p, convention, **kw)
    r = kw.get("radius", RADIUS)
    a = O.bodies.append(utils.sphere((-r - 1e-6, 0, 0), r, material=mat))
    b = O.bodies.append(utils.sphere((r + 1e-6, 0, 0), r, material=mat))
    O.bodies[a].state.vel, O.bodies[b].state.vel = (v / 2, 0, 0), (-v / 2, 0, 0)
    run_collision()
    return (O.bodies[b].state.vel[0] - O.bodies[a].state.vel[0]) / v


def wall_restitution(p: dict, convention: str = "exact", v: float = 0.5, **kw) -> float:
    """A sphere hitting the floor facet normally at v [m/s]: rebound/impact speed ratio."""
    mat, wall = scene(p, convention, **kw)
    r = kw.get("radius", RADIUS)
    floor(wall)
    s = O.bodies.append(utils.sphere((0, 0, r + 1e-6), r, material=mat))
    O.bodies[s].state.vel = (0, 0, -v)
    run_collision()
    return O.bodies[s].state.vel[2] / v


def line_clump(mat, origin, axis: int, n: int = 12, spacing: float | None = None, radius: float = RADIUS) -> int:
    """A straight clump of ``n`` overlapping spheres along ``axis`` starting at ``origin``; returns its id."""
    s = radius if spacing is None else spacing
    spheres = []
    for k in range(n):
        c = list(origin)
        c[axis] += k * s
        spheres.append(utils.sphere(tuple(c), radius, material=mat))
    cid, _ = O.bodies.appendClumped(spheres)
    return cid


def flat_clump(mat, z: float, nx: int = 4, ny: int = 3, radius: float = RADIUS) -> int:
    """A flat nx x ny grid clump (spacing 1.5 r) with its lowest points at height z - r; returns its id."""
    sp = [utils.sphere((i * 1.5 * radius, j * 1.5 * radius, z), radius, material=mat)
          for i in range(nx) for j in range(ny)]
    cid, _ = O.bodies.appendClumped(sp)
    return cid


def clump_wall_restitution(p: dict, convention: str = "exact", fix: bool = True, flat: bool = False,
                           v: float = 0.5, **kw) -> float:
    """A 12-sphere clump hits the floor at v [m/s]: end-on (one sphere first, right below the centre of
    mass, so the contact's effective mass is the clump's) or ``flat`` (12 contacts at once)."""
    mat, wall = scene(p, convention, **kw)
    floor(wall)
    if flat:
        cid = flat_clump(mat, RADIUS + 1e-6)
    else:
        cid = line_clump(mat, (0, 0, RADIUS + 1e-6), 2)
    O.bodies[cid].state.vel = (0, 0, -v)
    if fix:
        cm.use_clump_masses_for_damping()
    run_collision()
    return O.bodies[cid].state.vel[2] / v


def clump_clump_restitution(p: dict, convention: str = "exact", fix: bool = True, v: float = 0.5, **kw) -> float:
    """Two 12-sphere line clumps collide end-on along x at relative speed v: speed ratio."""
    mat, _ = scene(p, convention, **kw)
    a = line_clump(mat, (-12 * RADIUS - 1e-6, 0, 0), 0)
    b = line_clump(mat, (RADIUS + 1e-6, 0, 0), 0)
    O.bodies[a].state.vel, O.bodies[b].state.vel = (v / 2, 0, 0), (-v / 2, 0, 0)
    if fix:
        cm.use_clump_masses_for_damping()
    run_collision()
    return (O.bodies[b].state.vel[0] - O.bodies[a].state.vel[0]) / v


def wall_stiffness_ratios(p: dict, overlap: float = 2e-5, shear: float = 1e-7, **kw) -> dict:
    """Sphere pressed on the floor facet at ``overlap``, then sheared by ``shear`` [m] (no slip):
    normal force / (4/3 E* sqrt(r) d^1.5) and shear force / (8 G* sqrt(r d) u) for a sphere on a flat
    of the particle's own material (Eqs. 1, 2, 5); also the rolling lever maxBendPl / (eta r)."""
    mat, wall = scene(p, "exact", **kw)
    r = kw.get("radius", RADIUS)
    f = floor(wall)
    s = O.bodies.append(utils.sphere((0, 0, r - overlap), r, material=mat, fixed=True))
    O.dt = 1e-7
    O.step()
    inter = O.interactions[f, s]
    fn = inter.phys.normalForce.norm()
    nst = 10
    O.bodies[s].state.vel = (shear / (nst * O.dt), 0, 0)
    O.run(nst, True)
    fs = inter.phys.shearForce.norm()
    e = cp.young_from_shear(p["shear_modulus"], p["poisson_ratio"])
    nu = p["poisson_ratio"]
    e_star = cp.effective_modulus(e, nu, e, nu)
    g_star = cp.effective_shear_modulus(p["shear_modulus"], nu, p["shear_modulus"], nu)
    return {"normal": fn / (4.0 / 3.0 * e_star * math.sqrt(r) * overlap ** 1.5),
            "tangential": fs / (8.0 * g_star * math.sqrt(r * overlap) * shear),
            "rolling_lever": inter.phys.maxBendPl / (p["rolling_friction"] * r)}


def pull_off_ratio(p: dict, on_wall: bool = False, v: float = 1e-4, overlap: float = 2e-6, **kw) -> float:
    """Max tensile force while two spheres (or a sphere and the floor) are pulled apart at v [m/s],
    divided by Eq. 12's 3/2 pi gamma R* (R* = r/2 sphere-sphere, r sphere-flat). The viscous force
    vanishes with the overlap (c ~ d^1/4), so the maximum, reached as d -> 0+, is the adhesion alone."""
    mat, wall = scene(p, "exact", **kw)
    r = kw.get("radius", RADIUS)
    if on_wall:
        floor(wall)
        b = O.bodies.append(utils.sphere((0, 0, r - overlap), r, material=mat, fixed=True))
        axis, r_star = 2, r
    else:
        O.bodies.append(utils.sphere((0, 0, 0), r, material=mat, fixed=True))
        b = O.bodies.append(utils.sphere((2 * r - overlap, 0, 0), r, material=mat, fixed=True))
        axis, r_star = 0, r / 2
    vel = [0.0, 0.0, 0.0]
    vel[axis] = v
    O.bodies[b].state.vel = vel
    O.dt = 1e-6
    f_min = 0.0
    for _ in range(int(3 * overlap / (v * O.dt)) + 10):
        O.step()
        f_min = min(f_min, O.forces.f(b)[axis])
    return -f_min / cp.jkr_pull_off(p["interface_energy"], r_star)


def rolling_torque(p: dict, on_wall: bool = False, omega: float = 1.0, overlap: float = 2e-5,
                   steps: int = 400, **kw) -> dict:
    """A sphere pressed on a fixed sphere (or the floor) at ``overlap`` and spun about y at ``omega``
    [rad/s]: history of |rolling moment| / (eta r |Fn|) (r = member radius) and the rolled angle."""
    mat, wall = scene(p, "exact", **kw)
    r = kw.get("radius", RADIUS)
    if on_wall:
        a = floor(wall)
        b = O.bodies.append(utils.sphere((0, 0, r - overlap), r, material=mat, fixed=True))
    else:
        a = O.bodies.append(utils.sphere((0, 0, 0), r, material=mat, fixed=True))
        b = O.bodies.append(utils.sphere((0, 0, 2 * r - overlap), r, material=mat, fixed=True))
    O.dt = 1e-6
    O.step()
    O.bodies[b].state.angVel = (0, omega, 0)
    inter = O.interactions[a, b]
    ratios, angles = [], []
    for k in range(steps):
        O.step()
        ratios.append(inter.phys.momentBend.norm() / (p["rolling_friction"] * r * inter.phys.normalForce.norm()))
        angles.append(omega * O.dt * (k + 1))
    return {"ratio": ratios, "angle": angles, "krot": inter.phys.kr, "fn": inter.phys.normalForce.norm()}


# ---------------------------------------------------------------- JKR (yade_scripts.jkr_cohesion)
_JKR_TICK: list = [None]        # the recorder jkr_scene's PyRunner calls after the engine (tests only)


def _jkr_tick() -> None:
    if _JKR_TICK[0] is not None:
        _JKR_TICK[0]()


def _jkr_moduli(p: dict) -> float:
    e = cp.young_from_shear(p["shear_modulus"], p["poisson_ratio"])
    return cp.effective_modulus(e, p["poisson_ratio"], e, p["poisson_ratio"])


def jkr_scene(p: dict, w: float, hysteresis: bool = True, friction: str = "repulsive", record=None, **kw):
    """``scene`` with the JKR engine (work of adhesion ``w`` [J/m^2]) in a PyRunner right after the
    InteractionLoop (every step), then ``record()`` if given (it sees this step's forces and the positions they
    were computed from); returns (material, wall material, the JkrCohesion engine)."""

    from yade_scripts import jkr_cohesion as jc

    mat, wall = scene(p, **kw)
    r = kw.get("radius", RADIUS)
    jc.configure_scene(w, _jkr_moduli(p), r / 2, 2 * r, hysteresis)
    jc.reset_engines()
    eng = jc.engine(w, hysteresis, friction)
    _JKR_TICK[0] = record
    cmd = f"import yade_scripts.jkr_cohesion as _jc; _jc.jkr_step({w!r}, {hysteresis!r}, {friction!r})"
    if record is not None:
        cmd += "; import yade_scripts.single_contact as _sc; _sc._jkr_tick()"
    cm.runner_after_interaction_loop("jkr", cmd, 1)
    return mat, wall, eng


def jkr_cycle(p: dict, w: float, hysteresis: bool = True, d_max_factor: float = 3.0, steps_per_dc: int = 200,
              start_gap_factor: float | None = None, **kw) -> dict:
    """Two spheres (radius r, one fixed, one moved at constant speed along x: displacement control, so the
    force is the law's at each overlap, without inertia) brought from a gap (0.5 |delta_c|, 2 |delta_c|
    without hysteresis) into contact, loaded to ``d_max_factor`` x delta_0, and pulled apart to 1.5 |delta_c|
    of gap. Overlap step |delta_c| / ``steps_per_dc``. Returns the closed forms' inputs and the measured path:
    overlap [m] and normal force on the moved sphere [N] (repulsive > 0) at each step, per leg, with the real
    interactions left at the end."""
    from analysis.model import jkr

    r = kw.get("radius", RADIUS)
    e_star, r_star = _jkr_moduli(p), r / 2
    d_c = jkr.critical_overlap(w, e_star, r_star)
    d_0 = jkr.zero_load_overlap(w, e_star, r_star)
    path: dict = {"load": ([], []), "unload": ([], [])}
    leg = ["load"]

    def record():
        bo = O.bodies
        ds, fs = path[leg[0]]
        ds.append(2 * r - (bo[b].state.pos[0] - bo[a].state.pos[0]))
        fs.append(O.forces.f(b)[0])

    mat, _, eng = jkr_scene(p, w, hysteresis, record=record, **kw)
    gap = (0.5 if hysteresis else 2.0) * abs(d_c) if start_gap_factor is None else start_gap_factor * abs(d_c)
    a = O.bodies.append(utils.sphere((0, 0, 0), r, material=mat, fixed=True))
    b = O.bodies.append(utils.sphere((2 * r + gap, 0, 0), r, material=mat, fixed=True))
    dd = abs(d_c) / steps_per_dc
    O.dt = 1e-6
    d_max = d_max_factor * d_0
    O.bodies[b].state.vel = (-dd / O.dt, 0, 0)
    O.run(int(math.ceil((gap + d_max) / dd)), True)
    leg[0] = "unload"
    O.bodies[b].state.vel = (dd / O.dt, 0, 0)
    O.run(int(math.ceil((d_max + 1.5 * abs(d_c)) / dd)), True)
    _JKR_TICK[0] = None
    return {"w": w, "e_star": e_star, "r_star": r_star, "d_c": d_c, "d_0": d_0, "step": dd, "path": path,
            "n_real_after": n_real()}


def jkr_sliding_limit(p: dict, w: float, overlap: float, friction: str = "repulsive", shear_steps: int = 2000,
                      shear_total: float = 2e-5, **kw) -> dict:
    """Two spheres pressed to ``overlap`` [m] (held), then one moved tangentially by ``shear_total`` [m]: the
    largest |tangential force| (the sliding limit) and the last normal force on the moved sphere, with the
    closed forms (JKR force, its repulsive part, Hertz) at that overlap."""
    from analysis.model import jkr

    r = kw.get("radius", RADIUS)
    e_star, r_star = _jkr_moduli(p), r / 2
    seen = {"ft_max": 0.0, "fn": 0.0}

    def record():
        f = O.forces.f(b)
        seen["ft_max"] = max(seen["ft_max"], abs(f[1]))
        seen["fn"] = f[0]

    mat, _, _ = jkr_scene(p, w, True, friction, record=record, **kw)
    a = O.bodies.append(utils.sphere((0, 0, 0), r, material=mat, fixed=True))
    b = O.bodies.append(utils.sphere((2 * r - overlap, 0, 0), r, material=mat, fixed=True))
    O.dt = 1e-6
    O.run(3, True)
    O.bodies[b].state.vel = (0, shear_total / (shear_steps * O.dt), 0)
    O.run(shear_steps, True)
    _JKR_TICK[0] = None
    rad = jkr.radius_of_overlap(overlap, w, e_star, r_star)
    del a
    return dict(seen, tan_phi=p["static_friction"], repulsive=jkr.repulsive_force(rad, e_star, r_star),
                hertz=jkr.hertz_force(overlap, e_star, r_star), jkr=jkr.force_of_radius(rad, w, e_star, r_star))


def jkr_cycle_measures(out: dict) -> dict:
    """From a jkr_cycle path: the pull-off (largest tension) [N], the overlap where the unloading force
    crosses zero [m] (linear between steps) and the number of crossings, the break (last overlap with a force
    and the next one) [m], the first overlap with a force on loading and that force, and the loop's work
    (trapezoids of F d delta over the whole path) [J]."""
    import numpy as np

    dl, fl = (np.asarray(x) for x in out["path"]["load"])
    du, fu = (np.asarray(x) for x in out["path"]["unload"])
    d, f = np.concatenate([dl, du]), np.concatenate([fl, fu])
    cross = np.nonzero((fu[:-1] > 0) & (fu[1:] <= 0))[0]
    k = cross[0]
    last = np.nonzero(fu)[0][-1]
    first = int(np.argmax(fl != 0.0))
    return {"pull_off": float(-f.min()), "d_zero": float(du[k] - fu[k] * (du[k + 1] - du[k]) / (fu[k + 1] - fu[k])),
            "n_cross": len(cross), "break_hi": float(du[last]), "break_lo": float(du[last + 1]),
            "first_d": float(dl[first]), "first_f": float(fl[first]),
            "work": float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d)))}


def jkr_report() -> dict:
    """The JKR numbers quoted in docs/contact_model.md (a few seconds): per gamma (w = gamma) and contact
    mode, the measured/closed-form ratios of the pull-off, zero-load overlap, loop energy, and the break."""
    from analysis.model import jkr

    out: dict = {}
    for gamma in (0.06, 0.5):
        for hysteresis in (True, False):
            c = jkr_cycle(params(restitution=1.0), gamma, hysteresis)
            m = jkr_cycle_measures(c)
            w, es, rs = c["w"], c["e_star"], c["r_star"]
            out[(gamma, "hysteresis" if hysteresis else "same_curve")] = {
                "pull_off": m["pull_off"] / jkr.pull_off_force(w, rs), "zero_load_overlap": m["d_zero"] / c["d_0"],
                "break_over_delta_c": (m["break_hi"] / c["d_c"], m["break_lo"] / c["d_c"]),
                "first_force_at_delta_over_delta_c": m["first_d"] / c["d_c"],
                "loop_energy": m["work"] / jkr.loop_energy(w, es, rs)}
    for friction in ("repulsive", "hertz"):
        s = jkr_sliding_limit(params(restitution=1.0), 0.5, 2e-6, friction, shear_total=1e-5)
        out[("sliding_limit_over_tan_phi_repulsive", friction)] = s["ft_max"] / (s["tan_phi"] * s["repulsive"])
    return out


def report() -> dict:
    """Every number quoted in docs/contact_model.md (about a minute); printed by ``python3 -m``."""
    out: dict = {"restitution": {}, "adhesive": {}, "clump": {}}
    for e in (0.018, 0.2, 0.5, 0.8, 0.982):
        q = params(restitution=e, interface_energy=0.0)
        row = {}
        for conv in ("paper", "exact", "yade"):
            row[conv] = {"head_on": head_on_restitution(q, conv), "wall": wall_restitution(q, conv),
                         "head_on_dt0.2": head_on_restitution(q, conv, dt_fraction=0.2)}
        out["restitution"][e] = row
    for gamma in (0.06, 0.118):
        for v in (0.05, 0.5):
            q = params(interface_energy=gamma)
            out["adhesive"][(gamma, v)] = {c: head_on_restitution(q, c, v=v) for c in ("paper", "exact")}
    q = params(interface_energy=0.0)
    for fix in (False, True):
        out["clump"][fix] = {"end_on_wall": clump_wall_restitution(q, "exact", fix),
                             "flat_wall": clump_wall_restitution(q, "exact", fix, flat=True),
                             "clump_clump": clump_clump_restitution(q, "exact", fix)}
    out["pull_off"] = {"sphere_sphere": pull_off_ratio(params(restitution=1.0), v=1e-3),
                       "sphere_wall": pull_off_ratio(params(restitution=1.0), on_wall=True, v=1e-3)}
    out["wall_stiffness"] = {"hertzian_false": wall_stiffness_ratios(q, compensate_wall=False),
                             "hertzian_true": wall_stiffness_ratios(q, compensate_wall=False, wall_hertzian=True),
                             "compensated": wall_stiffness_ratios(q)}
    out["rolling_cap"] = {"sphere_sphere": rolling_torque(q, omega=10.0, steps=600)["ratio"][-1],
                          "sphere_wall": rolling_torque(q, on_wall=True, omega=10.0, steps=1200)["ratio"][-1]}
    out["jkr"] = jkr_report()
    return out


if __name__ == "__main__":
    import pprint
    pprint.pprint(report(), width=120)
