"""Study + design run -> the LIGGGHTS 3.8.0 input of the same drum (pure: text in, text out; no LIGGGHTS).

What is carried over from the study (study.toml, the clump template, the preset) and how:

* **Particle**: the template's member spheres (principal frame, origin at the union's centre of mass) as a
  ``particletemplate/multisphere`` with the template's own mass and principal inertia (``mass``,
  ``inertia_tensor``: LIGGGHTS would otherwise estimate them by Monte Carlo), integrated by ``fix
  multisphere`` (Debian's build has it; it is the LIGGGHTS way to insert and integrate clumps: ``fix rigid``
  cannot take inserted bodies). Count, drum and speed from the preset (``n_particles``, ``drum_diameter``,
  ``drum_length``, ``speed_rpm``; an STL of ``drum_segments`` segments with end caps, as YADE's facetCylinder),
  density from the study's ``[material] real_density``.
* **Contact**: ``hertz tangential history``: Eqs. 1, 2 and 5 with E = 2 G (1 + nu); LIGGGHTS's damping is
  Eq. 4 (Tsuji) on the body mass of a multisphere particle, unclipped, so a contact rebounds with the asked e
  (the study's 'exact' convention). Same static friction particle-particle and particle-wall.
* **Rolling**: ``rolling_friction cdt``: a constant torque rmu k_n delta_n R* along the relative rotation
  w1 - w2 projected into the shear plane, rmu = the run's mu_r as written (no lever factor). Its lever is
  LIGGGHTS's R*: r/2 between two member spheres, r on the wall (YADE's law: r and 1.5 r; EDEM: the distance
  from the particle's centre of mass).
* **Cohesion** (``cohesion``): ``"matched"``: SJKR's energy density k chosen so that SJKR's pull-off equals
  Eq. 12's 3/2 pi gamma R* for the run's own gamma and E* (particle-particle, R* = r/2, which is what YADE's
  adhesion is mapped to), and on the wall for R* = r; ``"off"``: k = 0. SJKR acts only while the spheres
  overlap: F = k A with A the intersection circle's area, about 2 pi R* delta, against Hertz's
  4/3 E* sqrt(R*) delta^1.5, so the largest net pull is (2/3) pi^3 k^3 R*^2 / E*^2 (:func:`sjkr_pull_off`).
* **Time step**: ``dt_fraction`` (0.2) of the Rayleigh time of the member sphere, as the YADE drum.

The run's phases are driven from outside (analysis.crosscheck.runner): LIGGGHTS only steps, dumps every
sample and writes restarts; the fill, settle, steady-state and measuring rules are evaluated by the project's
Python on the dumps. :func:`segment_input` writes one LIGGGHTS process's input: a fresh fill (insertion then
settling with the drum at rest), or a continuation from a restart with the drum at rest or turning.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from analysis.errors import InputError
from analysis.model.contact_params import rayleigh_time, young_from_shear
from analysis.model.flow_field import particle_of_study
from analysis.model.run_record import Drum
from analysis.stats.design import design_from_study
from analysis.study.definition import Study
from analysis.study.presets import load_template
from analysis.study.request import resolve_preset

COHESION_MODES = ("matched", "off")
# rolling lever: 'rstar' = the run's mu_r as written (LIGGGHTS's lever R*: r/2 sphere-sphere, r on the wall);
# 'yade' = mu_r scaled so that the cdt torque equals the cap of YADE's own rolling law (lever r sphere-sphere,
# 1.5 r on the wall): rmu x 2 between spheres, x 1.5 on the wall. It isolates constant torque against capped
# spring from the lever.
LEVER_MODES = ("rstar", "yade")
YADE_LEVER_FACTORS = (2.0, 1.5)   # (sphere-sphere, sphere-wall): YADE's lever over LIGGGHTS's R*
PARAM_NAMES = ("shear_modulus", "restitution", "static_friction", "rolling_friction", "interface_energy")
PARTICLE_TYPE, WALL_TYPE = 1, 2
DUMP_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius")
SKIN_OVER_R = 0.5          # neighbour skin in member radii (not physics; the peer case used 0.49)
INSERT_EVERY_S = 0.025     # s between insertion events
INSERT_TIME_S = 0.4        # s over which the preset's clumps are inserted
INSERT_SPEED = 0.5         # m/s downwards at insertion
INSERT_FLOOR = -0.05       # bottom of the insertion box [drum radii above the axis]; a steep, cohesive heap
                           # (seen at mu_s 0.8, mu_r 0.2, gamma 0.096) can reach it: then 0.25 (--insert-floor)
MAX_INSERT_EVENTS = 200    # insertion events after INSERT_TIME_S before the fill gives up (the driver then fails it)
RESTART_EVERY_SAMPLES = 5  # while turning: a restart every 5 samples (0.2 s with samples every 0.04 s)


def effective_modulus_same(young: float, poisson: float) -> float:
    """E* of Eq. 2 for two bodies of the same material: E / (2 (1 - nu^2)) [Pa]."""
    return young / (2.0 * (1.0 - poisson ** 2))


def sjkr_pull_off(k: float, eff_modulus: float, reduced_radius: float) -> float:
    """Largest net tensile force [N] of SJKR on Hertz at small overlap: max over delta of
    k 2 pi R* delta - 4/3 E* sqrt(R*) delta^1.5 = (2/3) pi^3 k^3 R*^2 / E*^2."""
    return 2.0 / 3.0 * math.pi ** 3 * k ** 3 * reduced_radius ** 2 / eff_modulus ** 2


def sjkr_energy_density(interface_energy: float, eff_modulus: float, reduced_radius: float) -> float:
    """SJKR's k [J/m^3] whose pull-off equals Eq. 12's 3/2 pi gamma R*: (9 gamma E*^2 / (4 pi^2 R*))^(1/3)."""
    if interface_energy < 0:
        raise InputError(f"interface energy {interface_energy} < 0")
    return (9.0 * interface_energy * eff_modulus ** 2 / (4.0 * math.pi ** 2 * reduced_radius)) ** (1.0 / 3.0)


def insertion_seeds(seed: int) -> tuple[int, int, int]:
    """Three distinct primes > 10000 (LIGGGHTS wants prime seeds) derived from ``seed``."""
    out, n = [], 10007 + (int(seed) * 7919) % 10_000_000
    while len(out) < 3:
        if _is_prime(n):
            out.append(n)
            n += 1000
        n += 1
    return tuple(out)


def _is_prime(n: int) -> bool:
    if n < 2 or n % 2 == 0:
        return n == 2
    f = 3
    while f * f <= n:
        if n % f == 0:
            return False
        f += 2
    return True


@dataclass(frozen=True)
class Case:
    """One LIGGGHTS drum run: the numbers written into its input, and where they come from (SI units)."""
    run: int
    seed: int
    cohesion: str
    preset: str
    params: dict
    poisson: float
    density: float
    young: float
    radius: float
    rayleigh: float
    dt: float
    sample_steps: int
    n_particles: int
    spheres: tuple
    mass: float
    principal_inertia: tuple
    drum_radius: float
    drum_length: float
    speed_rpm: float
    segments: int
    k_pp: float
    k_pw: float
    settings: dict = field(repr=False)
    lever: str = "rstar"
    insert_time: float = INSERT_TIME_S   # s over which the clumps are inserted (tests shorten it)
    insert_floor: float = INSERT_FLOOR   # bottom of the insertion box, in drum radii above the axis
    particle_diameter: float = math.nan  # m, the study's d_p (the flow's depths are given in it)
    particle_volume: float = math.nan    # m^3, the particle's volume (the flow's solid fraction)

    @property
    def rolling_coefficients(self) -> tuple[float, float]:
        """rmu written for (sphere-sphere, sphere-wall)."""
        mu_r = self.params["rolling_friction"]
        if self.lever == "yade":
            return mu_r * YADE_LEVER_FACTORS[0], mu_r * YADE_LEVER_FACTORS[1]
        return mu_r, mu_r

    @property
    def period(self) -> float:
        """Drum period [s]."""
        return 60.0 / self.speed_rpm

    @property
    def omega(self) -> float:
        """Drum angular speed [rad/s] about +y."""
        return self.speed_rpm * 2.0 * math.pi / 60.0

    @property
    def drum(self) -> Drum:
        """The drum and its clumps as a sample reads them (analysis.model.run_record)."""
        return Drum(self.drum_radius, self.drum_length, self.radius, self.mass, self.omega)

    @property
    def insert_every(self) -> int:
        return max(1, int(round(INSERT_EVERY_S / self.dt)))

    @property
    def insert_steps(self) -> int:
        """Steps of the insertion segment: a whole number of samples covering insert_time + 2 events."""
        need = self.insert_time + 2 * self.insert_every * self.dt
        return self.sample_steps * int(math.ceil(need / (self.sample_steps * self.dt)))

    @property
    def particle_rate(self) -> float:
        """Clumps per second so that all are inserted within insert_time."""
        return self.n_particles / self.insert_time

    @property
    def label(self) -> str:
        return (f"run{self.run:02d}" + ("" if self.cohesion == "matched" else f"_coh{self.cohesion}")
                + ("" if self.lever == "rstar" else f"_lever{self.lever}"))


def rules(study: Study) -> dict:
    """The study's validated ``[crosscheck]`` table (its points, preset, pairs, YADE columns); InputError (one line)
    when it has none."""
    if not study.crosscheck:
        raise InputError(f"{study.path}: no [crosscheck] table: the study defines no cross-check points")
    return study.crosscheck


def design_row(study: Study, run: int) -> dict:
    """The physical factor values of design run ``run``; InputError if the design has no such run."""
    design = design_from_study(study)
    rows = design[design["run"] == int(run)]
    if rows.empty:
        raise InputError(f"{study.path}: no design run {run} (the design has runs 1-{int(design['run'].max())})")
    row = rows.iloc[0]
    return {name: float(row[name]) for name in PARAM_NAMES}


def make_case(study: Study, run: int, preset: str | None = None, cohesion: str = "matched",
              seed: int | None = None, lever: str = "rstar", insert_floor: float = INSERT_FLOOR) -> Case:
    """The LIGGGHTS case of design run ``run`` with the drum and rules of ``preset`` (default: the study's
    [crosscheck] preset)."""
    preset = preset or rules(study)["preset"]
    if cohesion not in COHESION_MODES:
        raise InputError(f"cohesion {cohesion!r} (allowed: {', '.join(COHESION_MODES)})")
    if not -0.5 <= insert_floor <= 0.5:
        raise InputError(f"insert floor {insert_floor!r} drum radii: allowed -0.5 to 0.5")
    if lever not in LEVER_MODES:
        raise InputError(f"lever {lever!r} (allowed: {', '.join(LEVER_MODES)})")
    resolved = resolve_preset(study, preset)    # one design run, no campaign: resolved here
    s = resolved.settings
    tpl = load_template(os.path.join(study.directory, s["template"]))
    particle = particle_of_study(study, tpl)
    p = design_row(study, run)
    nu = float(study.material["poisson_ratio"])
    rho = float(study.material["real_density"])
    spheres = tuple(tuple(float(v) for v in sp) for sp in tpl["spheres"])
    r = min(sp[3] for sp in spheres)
    young = young_from_shear(p["shear_modulus"], nu)
    t_r = rayleigh_time(r, rho, p["shear_modulus"], nu)
    dt = s["dt_fraction"] * t_r
    e_star = effective_modulus_same(young, nu)
    if cohesion == "matched":
        k_pp = sjkr_energy_density(p["interface_energy"], e_star, 0.5 * r)
        k_pw = sjkr_energy_density(p["interface_energy"], e_star, r)
    else:
        k_pp = k_pw = 0.0
    return Case(run=int(run), seed=int(study.seed + run if seed is None else seed), cohesion=cohesion,
                preset=preset, params=p, poisson=nu, density=rho, young=young, radius=r, rayleigh=t_r, dt=dt,
                sample_steps=max(1, int(round(s["sample_interval"] / dt))), n_particles=int(s["n_particles"]),
                spheres=spheres, mass=float(tpl["mass"]),
                principal_inertia=tuple(float(v) for v in tpl["principal_inertia"]),
                drum_radius=0.5 * float(s["drum_diameter"]), drum_length=float(s["drum_length"]),
                speed_rpm=float(s["speed_rpm"]), segments=int(s["drum_segments"]), k_pp=k_pp, k_pw=k_pw,
                settings=resolved.as_dict(), lever=lever, insert_floor=float(insert_floor),
                particle_diameter=particle.diameter, particle_volume=particle.volume)


# --------------------------------------------------------------------------- files
def clump_file(case: Case) -> str:
    """The template's spheres, one 'x y z r' line each [m], in template order."""
    return "".join(f"{x:.9e} {y:.9e} {z:.9e} {r:.9e}\n" for x, y, z, r in case.spheres)


def _facet(a, b, c) -> str:
    u = [b[k] - a[k] for k in range(3)]
    v = [c[k] - a[k] for k in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    ln = math.sqrt(sum(x * x for x in n))
    rows = [f" facet normal {n[0] / ln:.9e} {n[1] / ln:.9e} {n[2] / ln:.9e}", "  outer loop"]
    rows += [f"   vertex {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}" for p in (a, b, c)]
    return "\n".join(rows + ["  endloop", " endfacet", ""])


def drum_stl(radius: float, length: float, segments: int) -> str:
    """ASCII STL of the closed drum, axis y through the origin: ``segments`` wall quads (2 triangles each)
    and two end caps as fans; normals point into the drum."""
    def pt(i, y):
        a = 2.0 * math.pi * i / segments
        return (radius * math.cos(a), y, radius * math.sin(a))
    h = 0.5 * length
    out = ["solid drum"]
    for i in range(segments):
        a0, a1, b0, b1 = pt(i, -h), pt(i + 1, -h), pt(i, h), pt(i + 1, h)
        out += [_facet(a0, b1, b0), _facet(a0, a1, b1), _facet((0.0, -h, 0.0), a1, a0), _facet((0.0, h, 0.0), b0, b1)]
    out.append("endsolid drum\n")
    return "\n".join(out)


def _pair(v11: float, v12: float, v22: float) -> str:
    return f"2 {v11:.9g} {v12:.9g} {v12:.9g} {v22:.9g}"


def segment_input(case: Case, *, restart_in: str | None, rotate: bool, max_steps: int,
                  restart_every: int, dump_dir: str = "dumps", restart_dir: str = "restart") -> str:
    """One LIGGGHTS process: a fresh fill (``restart_in`` None: insertion, then settling) or a continuation
    from ``restart_in``; the drum turning at the preset's speed if ``rotate``. It dumps every sample to
    ``<dump_dir>/d.<step>.txt`` and writes ``<restart_dir>/r.<step>.bin`` every ``restart_every`` steps, for
    up to ``max_steps`` steps after the fill (the driver ends it when its rule is met)."""
    p, c = case.params, case
    if restart_in is not None and not str(restart_in).strip():
        raise InputError("segment_input: empty restart file name")
    big = c.drum_radius * 1.04
    half = 0.5 * c.drum_length * 1.04 if 0.5 * c.drum_length > c.drum_radius else big
    lines = [
        f"# LIGGGHTS 3.8.0 input written by analysis.crosscheck.liggghts_input: design run {c.run}, preset "
        f"{c.preset}, cohesion {c.cohesion}, rolling lever {c.lever}, seed {c.seed}",
        f"# G = {p['shear_modulus']:.6g} Pa, nu = {c.poisson}, E = 2G(1+nu) = {c.young:.6g} Pa; e = "
        f"{p['restitution']}; mu_s = {p['static_friction']}; mu_r = {p['rolling_friction']}; gamma = "
        f"{p['interface_energy']} J/m^2",
        f"# dt = {c.settings['dt_fraction']} x Rayleigh time {c.rayleigh:.6g} s of the member sphere (r = "
        f"{c.radius:.6g} m) = {c.dt:.6g} s; a sample every {c.sample_steps} steps",
        "atom_style   granular",
        "atom_modify  map array",
        "boundary     f f f",
        "newton       off",
        "communicate  single vel yes",
        "units        si",
        "processors   1 1 1",
    ]
    if restart_in is None:
        lines += [f"region       domain block {-big:.6g} {big:.6g} {-half:.6g} {half:.6g} {-big:.6g} {big:.6g} units box",
                  "create_box   2 domain"]
    else:
        lines += [f"read_restart {restart_in}"]
    e, mu = p["restitution"], p["static_friction"]
    mur_pp, mur_pw = c.rolling_coefficients
    lines += [
        f"neighbor     {SKIN_OVER_R * c.radius:.6g} bin",
        "neigh_modify delay 0",
        f"fix m1 all property/global youngsModulus peratomtype {c.young:.9g} {c.young:.9g}",
        f"fix m2 all property/global poissonsRatio peratomtype {c.poisson:.9g} {c.poisson:.9g}",
        f"fix m3 all property/global coefficientRestitution peratomtypepair {_pair(e, e, e)}",
        f"fix m4 all property/global coefficientFriction peratomtypepair {_pair(mu, mu, mu)}",
        f"fix m5 all property/global coefficientRollingFriction peratomtypepair {_pair(mur_pp, mur_pw, mur_pw)}",
        f"fix m6 all property/global cohesionEnergyDensity peratomtypepair {_pair(c.k_pp, c.k_pw, 0.0)}",
        "pair_style   gran model hertz tangential history cohesion sjkr rolling_friction cdt",
        "pair_coeff   * *",
        f"timestep     {c.dt:.9g}",
        "fix gravi all gravity 9.81 vector 0.0 0.0 -1.0",
        f"fix cad all mesh/surface file drum.stl type {WALL_TYPE} scale 1.0",
        "fix walls all wall/gran model hertz tangential history cohesion sjkr rolling_friction cdt "
        "mesh n_meshes 1 meshes cad",
    ]
    if restart_in is None:
        s1, s2, s3 = insertion_seeds(c.seed)
        ixx, iyy, izz = c.principal_inertia
        rb = max(math.sqrt(x * x + y * y + z * z) + r for x, y, z, r in c.spheres)
        xz = 0.62 * c.drum_radius
        hy = 0.5 * c.drum_length - 0.15 * rb
        lines += [
            f"fix pts1 all particletemplate/multisphere {s1} atom_type {PARTICLE_TYPE} density constant "
            f"{c.density:.9g} nspheres {len(c.spheres)} ntry 1000000 spheres file clump.txt scale 1.0 type 1 "
            f"mass {c.mass:.9g} inertia_tensor {ixx:.9g} 0 0 {iyy:.9g} 0 {izz:.9g} use_density",
            f"fix pdd1 all particledistribution/discrete {s2} 1 pts1 1.0",
            f"region ins block {-xz:.6g} {xz:.6g} {-hy:.6g} {hy:.6g} {c.insert_floor * c.drum_radius:.6g} "
            f"{0.72 * c.drum_radius:.6g} units box",
            f"fix ins all insert/rate/region seed {s3} distributiontemplate pdd1 nparticles {c.n_particles} "
            f"particlerate {c.particle_rate:.9g} insert_every {c.insert_every} overlapcheck yes all_in yes "
            f"vel constant 0. 0. {-INSERT_SPEED} region ins ntry_mc 10000",
        ]
    lines += [
        "fix ms all multisphere",
        "compute kems all ke/multisphere",
        "thermo_style custom step atoms c_kems cpu",
        f"thermo       {c.sample_steps}",
        "thermo_modify lost ignore norm no",
        "compute_modify thermo_temp dynamic yes",
    ]
    if restart_in is None:
        # insertion: events every insert_every steps until every clump is in (at most MAX_INSERT_EVENTS),
        # then on to the next whole sample so that every dump falls on a multiple of sample_steps
        n_atoms = c.n_particles * len(c.spheres)
        lines += ["fix ts all check/timestep/gran 1000 0.25 0.25",
                  f"run {c.insert_steps}",
                  "variable nfill loop " + str(MAX_INSERT_EVENTS),
                  "label fill_more",
                  "variable na equal atoms",
                  f'if "${{na}} >= {n_atoms}" then "jump SELF fill_done"',
                  f"run {c.insert_every}",
                  "next nfill",
                  "jump SELF fill_more",
                  "label fill_done",
                  f"variable nextsample equal ceil(step/{c.sample_steps})*{c.sample_steps}",
                  "run ${nextsample} upto",
                  "unfix ins", "unfix ts"]
    if rotate:
        lines += [f"fix rot all move/mesh mesh cad rotate origin 0. 0. 0. axis 0. 1. 0. period {c.period:.9g}"]
    lines += [
        f"dump dmp all custom {c.sample_steps} {dump_dir}/d.*.txt {' '.join(DUMP_COLUMNS)}",
        "dump_modify dmp sort id format \"%d %d" + " %.10g" * (len(DUMP_COLUMNS) - 2) + "\"",
        f"restart {int(restart_every)} {restart_dir}/r.*.bin",
        f"run {int(max_steps)}",
        "",
    ]
    return "\n".join(lines)


def case_files(case: Case) -> dict[str, str]:
    """The static files of a run folder: the clump and the drum mesh."""
    return {"clump.txt": clump_file(case), "drum.stl": drum_stl(case.drum_radius, case.drum_length, case.segments)}


def case_record(case: Case) -> dict:
    """The numbers a run's summary records about its input (JSON-ready)."""
    e_star = effective_modulus_same(case.young, case.poisson)
    return {"young_modulus": case.young, "poisson_ratio": case.poisson, "density": case.density,
            "member_radius": case.radius, "rayleigh_time": case.rayleigh, "dt": case.dt,
            "sample_steps": case.sample_steps, "n_particles": case.n_particles, "spheres_per_particle": len(case.spheres),
            "mass": case.mass, "principal_inertia": list(case.principal_inertia),
            "rolling_friction_written": case.params["rolling_friction"], "rolling_lever": "R* (r/2 sphere-sphere, r wall)",
            "cohesion": case.cohesion, "sjkr_energy_density_pp": case.k_pp, "sjkr_energy_density_pw": case.k_pw,
            "sjkr_pull_off_pp": sjkr_pull_off(case.k_pp, e_star, 0.5 * case.radius),
            "eq12_pull_off_pp": 1.5 * math.pi * case.params["interface_energy"] * 0.5 * case.radius,
            "drum_radius": case.drum_radius, "drum_length": case.drum_length, "speed_rpm": case.speed_rpm,
            "drum_segments": case.segments, "insert_steps": case.insert_steps, "seed": case.seed,
            "insertion_seeds": list(insertion_seeds(case.seed)),
            **({} if case.insert_floor == INSERT_FLOOR else {"insert_floor_over_drum_radius": case.insert_floor}),
            **({} if case.lever == "rstar" else {"rolling_lever": f"{case.lever}: YADE's lever (r, 1.5 r on the wall)",
                                                 "rolling_friction_written": list(case.rolling_coefficients)})}
