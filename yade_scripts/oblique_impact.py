"""Oblique impacts of one contact in YADE 2023.02a (runs inside YADE): a sphere or the study's 12-sphere acerola
clump on the facet wall or on a fixed clump, Law2_ScGeom_MindlinPhys_Mindlin with the project's Ip2 (the CCD's
``exact`` restitution convention, rolling friction and adhesion off), against the pure-Python integrator of the
same law (analysis.model.oblique_contact) and its other orderings of damping and the Coulomb cap.

Geometry: the contact normal is +z, the impact's tangential direction +x; the body comes in at (vt, 0, -vn)
without spin. A clump is turned so that its member farthest from its centre of mass points straight at the
target (the contact point then lies on the line through its centre of mass along the normal, as
oblique_contact assumes); the fixed target clump is turned the other way, its farthest member towards the body.
Clumps take the template's union mass and principal inertia, and their members the clump's mass for the damping
(the drum's set-up: scene.add_clumps, contact_model.use_clump_masses_for_damping).

``python3 -m yade_scripts.oblique_impact [--out FILE]`` writes the table (all cases, e, mu, psi = vt/vn and
orderings): studies/acerola_ccd/measurements/oblique_impact.json.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
import yade.config
from yade import O, Quaternion, Vector3, utils

from analysis.model import contact_params as cp
from analysis.model import oblique_contact as oc
from yade_scripts import contact_model as cm
from yade_scripts import scene as drum_scene
from yade_scripts import single_contact as sc
from yade_scripts import capped_damping, normal_damping, sliding_damping

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "studies/acerola_ccd/clump_template.json"
OUT = ROOT / "studies/acerola_ccd/measurements/oblique_impact.json"
CASES = ("sphere_wall", "sphere_clump", "clump_wall", "clump_clump")
E_LEVELS = (0.2, 0.5, 0.8)
MU_LEVELS = (0.5, 0.8)
PSI = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 12.0)
VN = 0.5            # normal impact speed [m/s] (the drum's typical cascade speeds are 0.1-1 m/s)
DT_FRACTION = 0.02  # of the member sphere's Rayleigh time: ~200 steps a contact (the drum runs at 0.2)
GAP = 1e-6          # initial gap [m]
PYTHON_FIELDS = ("e_n", "e_t", "effective_friction", "rebound_angle_deg", "max_ft_over_mu_fn", "sliding_share",
                 "kinetic_lost", "normal_damping", "shear_damping", "friction")
PRODUCTION_DT_FRACTION = 0.2   # the drum runs' step (docs/contact_model.md 6)


def template() -> dict:
    return json.loads(TEMPLATE.read_text())


def _rotation_to(a: np.ndarray, b: np.ndarray) -> Quaternion:
    """The quaternion turning unit vector a onto unit vector b."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        return Quaternion((1, 0, 0), 0.0) if c > 0 else Quaternion((0, 1, 0), math.pi)
    return Quaternion(Vector3(*(axis / s)), math.atan2(s, c))


def _clump(mat, tpl: dict, tip: np.ndarray, direction: np.ndarray, fixed: bool) -> tuple[int, float]:
    """The template clump turned so that its farthest member's centre lies at ``tip`` with the member's offset
    from the centre of mass along ``direction``; returns (clump id, that offset's length)."""
    spheres = np.asarray(tpl["spheres"])
    centres, radii = spheres[:, :3], spheres[:, 3]
    far = int(np.argmax(np.linalg.norm(centres, axis=1)))
    offset = float(np.linalg.norm(centres[far]))
    q = _rotation_to(centres[far] / offset, direction / np.linalg.norm(direction))
    com = np.asarray(tip) - offset * direction
    placed = []
    for c, r in zip(centres, radii):
        p = q * Vector3(*c)
        placed.append([com[0] + p[0], com[1] + p[1], com[2] + p[2], r])
    cid = drum_scene.add_clumps(np.asarray(placed), len(placed), mat, float(tpl["mass"]),
                                np.asarray(tpl["principal_inertia"]))[0]
    if fixed:
        O.bodies[cid].dynamic = False
        for mid in O.bodies[cid].shape.members.keys():
            O.bodies[mid].dynamic = False
    return cid, offset


def _kinetic(b) -> float:
    st = b.state
    w_local = st.ori.conjugate() * st.angVel
    rot = 0.5 * sum(st.inertia[k] * w_local[k] ** 2 for k in range(3))
    return 0.5 * st.mass * st.vel.squaredNorm() + rot


def _kappa(b, r_contact: np.ndarray, t: np.ndarray) -> float:
    """1 + m t.[(I^-1 (r x t)) x r] of body ``b`` (world inertia from its orientation), r from its centre of mass
    to the contact point: a tangential impulse J changes the contact point's speed along t by kappa J / m."""
    st = b.state
    q = st.ori
    rot = np.array([[(q * Vector3(*e))[k] for e in np.eye(3)] for k in range(3)])
    inv = rot @ np.diag([1.0 / st.inertia[k] for k in range(3)]) @ rot.T
    return 1.0 + st.mass * float(t @ np.cross(inv @ np.cross(r_contact, t), r_contact))


def setup(case: str, p: dict, dt_fraction: float = DT_FRACTION, tangential_damping: str = "stick",
          cap_normal_force: str = "total") -> dict:
    """Reset and build one case (bodies at rest); returns the ids, geometry and the pure-Python Body/Law.
    ``tangential_damping`` 'always': with the drum's sliding-damping engine (the ordering damping_on_top), 'capped':
    with its capped-damping engine (the ordering lammps); ``cap_normal_force`` 'elastic': with the drum's normal-damping engine (the ordering yade_fn_el)."""
    if case not in CASES:
        raise ValueError(f"case {case!r} not in {CASES}")
    r = sc.RADIUS
    tpl = template()
    mat, wall = sc.scene(p, "exact", dt_fraction=dt_fraction, radius=r)
    up, down = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    if case.endswith("wall"):
        sc.floor(wall)
        target_top = 0.0
    else:
        _clump(mat, tpl, np.zeros(3), up, fixed=True)
        target_top = r
    tip = np.array([0.0, 0.0, target_top + r + GAP])
    if case.startswith("sphere"):
        bid = O.bodies.append(utils.sphere(tuple(tip), r, material=mat))
        offset = 0.0
    else:
        bid, offset = _clump(mat, tpl, tip, down, fixed=False)
        cm.use_clump_masses_for_damping()
    law_functor = cm.scene_law()
    if tangential_damping == "always":
        sliding_damping.install()
        sliding_damping.engine().take_stats()
    if tangential_damping == "capped":
        betas = cm.damping_ratios(p, "exact")[1]
        capped_damping.install(betas)
        capped_damping.engine(betas).take_stats()
    if cap_normal_force == "elastic":
        betan = cm.damping_ratios(p, "exact")[0]
        normal_damping.install(betan)
        normal_damping.engine(betan).take_stats()
    O.trackEnergy = True
    law_functor.calcEnergy = True          # the law's dissipation trackers (off by default, even with trackEnergy)
    b = O.bodies[bid]
    lever = offset + r
    kappa = _kappa(b, np.array([0.0, 0.0, -lever]), np.array([1.0, 0.0, 0.0]))
    mass = b.state.mass
    e = cp.young_from_shear(p["shear_modulus"], p["poisson_ratio"])
    nu = p["poisson_ratio"]
    e_star = cp.effective_modulus(e, nu, e, nu)
    g_star = cp.effective_shear_modulus(p["shear_modulus"], nu, p["shear_modulus"], nu)
    r_star = r if case.endswith("wall") else r / 2.0    # the compensated wall is sphere-on-flat (docs/contact_model.md 5)
    kno, kso = oc.hertz_constants(e_star, g_star, r_star)
    law = oc.Law(kno, kso, cp.beta_for_restitution(p["restitution"]), cp.paper_beta(p["restitution"]),
                 p["static_friction"])
    body = oc.Body(mass, mass * lever ** 2 / (kappa - 1.0), lever, mass)
    return {"id": bid, "lever": lever, "kappa": kappa, "law_functor": law_functor, "body": body, "law": law}


def run(case: str, e: float, mu: float, psi: float, vn: float = VN, dt_fraction: float = DT_FRACTION,
        record: bool = False, tangential_damping: str = "stick", cap_normal_force: str = "total") -> dict:
    """One YADE impact; returns the measured row (see the module docstring of oblique_contact for the signs).
    With ``tangential_damping`` 'always' or 'capped' the row's shearDampDissip includes the engine's ('capped': and
    its frictionDissipation the engine's sliding friction), with
    ``cap_normal_force`` 'elastic' its normDampDissip is the normal-damping engine's."""
    p = sc.params(restitution=e, static_friction=mu, rolling_friction=0.0, interface_energy=0.0)
    s = setup(case, p, dt_fraction, tangential_damping, cap_normal_force)
    b = O.bodies[s["id"]]
    vt = psi * vn
    b.state.vel = Vector3(vt, 0.0, -vn)
    ke0 = _kinetic(b)
    lf = s["law_functor"]
    steps = n_slide = 0
    max_ratio = 0.0
    max_ratio_sliding = 0.0
    damp_while_sliding = 0.0
    hist = {"fn": [], "ft": [], "sliding": []}
    touched = False
    for _ in range(200000):
        before = lf.shearDampDissip
        O.step()
        real = [i for i in O.interactions if i.isReal]
        if not real:
            if touched:
                break
            continue
        if len(real) > 1:
            raise RuntimeError(f"{case}: {len(real)} contacts at once")
        touched = True
        ph = real[0].phys
        steps += 1
        fn, ft = ph.normalForce.norm(), ph.shearForce.norm()
        n_slide += bool(ph.isSliding)
        if fn > 0:
            ratio = ft / (mu * fn)
            max_ratio = max(max_ratio, ratio)
            if ph.isSliding:
                max_ratio_sliding = max(max_ratio_sliding, ratio)
        if ph.isSliding:
            damp_while_sliding += lf.shearDampDissip - before
        if record:
            hist["fn"].append(fn)
            hist["ft"].append(ft)
            hist["sliding"].append(bool(ph.isSliding))
    else:
        raise RuntimeError(f"{case}: the contact did not end")
    engine_damping = engine_friction = 0.0
    if tangential_damping == "always":
        engine_damping = sliding_damping.engine().take_stats()["dissipated_J"]
    elif tangential_damping == "capped":
        stats = capped_damping.engine().take_stats()
        engine_damping, engine_friction = stats["dissipated_J"], stats["friction_J"]
    normal_engine = (normal_damping.engine().take_stats()["dissipated_J"] if cap_normal_force == "elastic"
                     else 0.0)
    st = b.state
    lever = s["lever"]
    u = st.vel + st.angVel.cross(Vector3(0.0, 0.0, -lever))      # the contact point's velocity
    ke1 = _kinetic(b)
    row = {"case": case, "e": e, "mu": mu, "psi": psi, "vn": vn, "dt_over_rayleigh": dt_fraction, "steps": steps,
           "e_n": st.vel[2] / vn, "e_t": u[0] / vt, "spin": -st.angVel[1],
           "spin_lever_over_vt": -st.angVel[1] * lever / vt,
           "rebound_angle_deg": math.degrees(math.atan2(st.vel[0], st.vel[2])),
           "off_plane_over_vt": math.hypot(st.vel[1], u[1]) / vt,
           "max_ft_over_mu_fn": max_ratio, "max_ft_over_mu_fn_sliding": max_ratio_sliding,
           "sliding_share": n_slide / steps,
           "kinetic_lost": ke0 - ke1, "normDampDissip": lf.normDampDissip + normal_engine,
           "shearDampDissip": lf.shearDampDissip + engine_damping,
           "frictionDissipation": lf.frictionDissipation + engine_friction, "shearEnergy": lf.shearEnergy,
           "shearDampDissip_while_sliding": damp_while_sliding,
           "kappa": s["kappa"], "lever": lever,
           "closed_form_sliding_e_t": oc.sliding_tangential_restitution(s["kappa"], mu, st.vel[2] / vn, psi),
           "effective_friction": oc.effective_friction(u[0] / vt, s["kappa"], st.vel[2] / vn, psi)}
    if record:
        row["history"] = hist
    return row


def python_rows(case: str, e: float, mu: float, psi: float, vn: float = VN, dt_fraction: float = DT_FRACTION,
                setup_info: dict | None = None) -> dict:
    """The pure-Python integrator on the same body and law, every ordering: {ordering: [PYTHON_FIELDS values]}."""
    if setup_info is None:
        p = sc.params(restitution=e, static_friction=mu, rolling_friction=0.0, interface_energy=0.0)
        setup_info = setup(case, p, dt_fraction)
    dt = O.dt
    out = {}
    for ordering in oc.ORDERINGS:
        r = oc.impact(setup_info["body"], setup_info["law"], vn, psi * vn, dt, ordering, gap=GAP)
        values = {"e_n": r.e_n, "e_t": r.e_t, "effective_friction": oc.effective_friction(r.e_t, setup_info["kappa"],
                                                                                            r.e_n, psi),
                  "rebound_angle_deg": r.rebound_angle, "max_ft_over_mu_fn": r.max_ft_over_mu_fn,
                  "sliding_share": r.sliding_share, "kinetic_lost": r.kinetic_lost, "normal_damping": r.normal_damping,
                  "shear_damping": r.shear_damping, "friction": r.friction}
        out[ordering] = [values[k] for k in PYTHON_FIELDS]
    return out


def machine() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def table(cases=CASES, e_levels=E_LEVELS, mu_levels=MU_LEVELS, psis=PSI) -> dict:
    """All runs: YADE's measurement and the Python orderings on the same body and law; the wall cases again at
    the drum's time step (0.2 T_R, ~20 steps a contact)."""
    rows = []
    t0 = time.time()
    sweeps = [(c, DT_FRACTION) for c in cases] + [(c, PRODUCTION_DT_FRACTION) for c in cases if c.endswith("wall")]
    for case, frac in sweeps:
        for e in e_levels:
            for mu in mu_levels:
                for psi in psis:
                    row = run(case, e, mu, psi, dt_fraction=frac)
                    row["python"] = python_rows(case, e, mu, psi, dt_fraction=frac)
                    rows.append(row)
    return {"about": "oblique impacts of one contact, YADE's Law2_ScGeom_MindlinPhys_Mindlin (measured) and the "
                     "pure-Python orderings of analysis.model.oblique_contact on the same body and law; made by "
                     "python3 -m yade_scripts.oblique_impact (docs/contact_model.md section 8); rows[i].python[ordering] "
                     "lists python_fields",
            "yade_version": str(yade.config.version), "python": sys.version.split()[0],
            "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
            "machine": machine(), "wall_time_s": round(time.time() - t0, 1),
            "python_fields": list(PYTHON_FIELDS),
            "settings": {"vn": VN, "dt_over_rayleigh": [DT_FRACTION, PRODUCTION_DT_FRACTION], "gap": GAP,
                         "restitution_convention": "exact",
                         "shear_modulus": sc.CENTRE["shear_modulus"], "poisson_ratio": sc.CENTRE["poisson_ratio"],
                         "member_radius": sc.RADIUS, "density": sc.DENSITY, "rolling_friction": 0.0,
                         "interface_energy": 0.0},
            "rows": rows}


def _round(x):
    if isinstance(x, float):
        return float(f"{x:.4g}")
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_round(v) for v in x]
    return x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--markdown", action="store_true", help="print the write-up's tables from --out, run nothing")
    args = ap.parse_args(argv)
    if args.markdown:
        data = json.loads(args.out.read_text())
        for case, frac in (("sphere_wall", DT_FRACTION), ("sphere_wall", PRODUCTION_DT_FRACTION),
                           ("clump_wall", DT_FRACTION), ("clump_clump", DT_FRACTION)):
            print(f"\n{case}, dt = {frac} T_R\n")
            print(oc.markdown(data, case, frac))
        return 0
    data = _round(table())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    head = {k: v for k, v in data.items() if k != "rows"}
    text = json.dumps(head, indent=1)[:-2] + ',\n "rows": [\n' + ",\n".join(json.dumps(r) for r in data["rows"]) + "\n ]\n}\n"
    args.out.write_text(text)
    print(f"oblique_impact: {len(data['rows'])} runs in {data['wall_time_s']} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
