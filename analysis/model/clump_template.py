"""The multi-sphere clump template of a study: equal spheres in a ribbon fitted to the study's particle.

Layout (all in units of the common sphere radius r): a slightly curved, tapered, flattened two-row zig-zag
ribbon of n/2 pairs (an obovoid, flattened seed), with a small fixed-seed jitter. Its shape (taper, bend,
jitter, width / thickness) is study data, ``[clump]`` in study.toml (:class:`RibbonShape`). Free parameters:
pitch ``s`` along the body and row spacing ``w``; scipy.optimize.least_squares sets them so that (i) the
random-orientation mean 2D form factor 4 pi A / P^2 equals the target sphericity and (ii) width / thickness
equals the shape's. Then r is scaled so that the UNION volume equals the target volume (form factor and
flatness do not depend on scale). Deterministic: same study -> same template.

``python3 -m analysis clump`` writes it with its figure (analysis.report.clump_figure).
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from analysis.errors import InputError
from analysis.model import clump_shape as cs

VERSION = 1
N_VIEWS_FIT = 200  # view directions while fitting
N_VIEWS = 1000     # view directions for the reported values
N_GRID = 400       # columns per side for volume and inertia
S_BOUNDS = (0.2, 1.9)   # pitch / r; beyond 2 neighbours along a row separate
W_BOUNDS = (0.0, 1.9)   # row spacing / r
TOL_SPHERICITY = 0.002  # fit tolerance on the form factor
SHAPE_KEYS = ("taper", "bend_per_r", "jitter_over_r", "width_over_thickness")


@dataclass(frozen=True)
class RibbonShape:
    """The ribbon's shape, from the study's ``[clump]`` table (analysis.study.definition validates it)."""
    taper: float        # -: half-width grows by +-taper/2 from the narrow to the broad end (obovoid)
    bend: float         # 1/r: centre line y = bend * (x - x_mid)^2, a slight curvature
    jitter: float       # r: std of the fixed-seed displacement of each centre (irregularity)
    flatness: float     # -: width / thickness of the body


def layout(s: float, w: float, n: int, seed: int, shape: RibbonShape) -> np.ndarray:
    """Sphere centres (units of r) of the curved, tapered two-row zig-zag ribbon, shape (n, 3)."""
    pairs = n // 2
    k = np.arange(pairs, dtype=float)
    x = np.concatenate([k * s, (k + 0.5) * s])
    length = (pairs - 0.5) * s
    half = 0.5 * w * (1.0 + shape.taper * (x / length - 0.5))
    y = np.concatenate([half[:pairs], -half[pairs:]]) + shape.bend * (x - 0.5 * length) ** 2
    centres = np.stack([x, y, np.zeros_like(x)], axis=1)
    jitter = np.random.default_rng(seed).normal(0.0, shape.jitter, size=centres.shape)
    return centres + jitter


def flatness(centres: np.ndarray) -> float:
    """Width / thickness of unit-radius spheres at ``centres`` (axes y and z of the layout)."""
    ext = np.ptp(centres, axis=0) + 2.0
    return float(ext[1] / ext[2])


def fit_layout(target_ff: float, n: int, seed: int, shape: RibbonShape,
               where: str = "target sphericity") -> tuple[float, float, np.ndarray]:
    """(s, w, centres) of the layout with mean form factor ``target_ff`` and the shape's width/thickness."""
    ones = np.ones(n)

    def residual(p: np.ndarray) -> np.ndarray:
        c = layout(p[0], p[1], n, seed, shape)
        return np.array([cs.mean_form_factor(c, ones, N_VIEWS_FIT) - target_ff,
                         0.1 * (flatness(c) - shape.flatness)])

    best = None
    for s0 in (0.6, 1.0, 1.4):
        sol = least_squares(residual, x0=[s0, 0.8], bounds=([S_BOUNDS[0], W_BOUNDS[0]], [S_BOUNDS[1], W_BOUNDS[1]]),
                            diff_step=1e-3, xtol=1e-10, ftol=1e-12)
        if best is None or sol.cost < best.cost:
            best = sol
    s, w = best.x
    if abs(best.fun[0]) > TOL_SPHERICITY or abs(best.fun[1]) > 0.01:
        lo = cs.mean_form_factor(layout(S_BOUNDS[1], w, n, seed, shape), ones, N_VIEWS_FIT)
        hi = cs.mean_form_factor(layout(S_BOUNDS[0], w, n, seed, shape), ones, N_VIEWS_FIT)
        raise InputError(f"{where} = {target_ff!r}: not reachable by the {n}-sphere ribbon at "
                         f"width/thickness {shape.flatness} (reachable about [{lo:.3f}, {hi:.3f}])")
    return float(s), float(w), layout(s, w, n, seed, shape)


def _signs(centres: np.ndarray) -> np.ndarray:
    """Deterministic axis signs: third moment of the centres positive along x and y; right-handed."""
    sg = np.where(np.sum(centres[:, :2] ** 3, axis=0) < 0.0, -1.0, 1.0)
    out = centres.copy()
    out[:, :2] *= sg
    if sg[0] * sg[1] < 0.0:
        out[:, 2] *= -1.0
    return out


def _hole_fraction(centres: np.ndarray, radii: np.ndarray, n_views: int = 40) -> float:
    """Largest fraction of the silhouette area that is an enclosed hole, over n_views views."""
    from scipy.ndimage import binary_fill_holes
    worst = 0.0
    for c2 in cs.project(centres, cs.view_directions(n_views)):
        mask, _ = cs.silhouette_mask(c2, radii, 300)
        filled = binary_fill_holes(mask)
        worst = max(worst, float((filled.sum() - mask.sum()) / filled.sum()))
    return worst


def build_template(volume: float, sphericity: float, density: float, n: int, seed: int, shape: RibbonShape,
                   where: tuple[str, str, str] = ("target volume", "target sphericity", "spheres_per_particle"),
                   about: str = "clump template", measured_diameter: tuple[str, float] | None = None,
                   note: str | None = None) -> dict:
    """The template dictionary (SI units) for the given targets; raises InputError if impossible.

    ``where`` names the source of (volume, sphericity, n) in error messages. ``about``: the template's first
    line; ``measured_diameter``: (key, the particle's measured diameter [m]), recorded beside the template's
    equivalent diameters; ``note``: a remark on the source, recorded last as ``paper_note`` (both from the
    study; None: not recorded).
    """
    if n < 4 or n % 2:
        raise InputError(f"{where[2]} = {n!r}: the ribbon layout needs an even number >= 4")
    if not 0.0 < sphericity < 1.0:
        raise InputError(f"{where[1]} = {sphericity!r}: outside the allowed range (0, 1)")
    if not volume > 0.0:
        raise InputError(f"{where[0]} = {volume!r} m^3: must be > 0")
    s, w, unit = fit_layout(sphericity, n, seed, shape, where[1])
    ones = np.ones(n)
    r = (volume / cs.union_volume(unit, ones, N_GRID)) ** (1.0 / 3.0)
    radii = np.full(n, r)
    centres, _, _ = cs.principal_frame(unit * r, radii, density, N_GRID)
    centres = _signs(centres)
    mp = cs.mass_properties(centres, radii, density, N_GRID)
    coarse = cs.union_volume(centres, radii, N_GRID // 2)
    area = cs.surface_area(centres, radii)
    a, p = cs.projected_area_perimeter(centres, radii, cs.view_directions(N_VIEWS))
    ff = cs.form_factor(a, p)
    a_ax, p_ax = cs.projected_area_perimeter(centres, radii, np.eye(3))
    holes = _hole_fraction(centres, radii)
    vsum = cs.sphere_volumes_sum(radii)
    diameters = {
        "volume": float((6.0 * mp["volume"] / np.pi) ** (1.0 / 3.0)),
        "projected_area_mean_over_views": float(np.sqrt(4.0 * np.mean(a) / np.pi)),
        "projected_area_resting_view_z": float(np.sqrt(4.0 * a_ax[2] / np.pi)),
    }
    if measured_diameter is not None:
        diameters[measured_diameter[0]] = measured_diameter[1]
    tpl = {
        "about": about,
        "units": "SI: m, m^2, m^3, kg, kg/m^3, kg m^2. Frame: principal axes of the union, origin at its "
                 "centre of mass; x = longest (smallest moment), z = thickness (largest moment)",
        "generator": {"module": __name__, "version": VERSION, "seed": seed,
                      "layout": "curved, tapered, flattened two-row zig-zag ribbon of equal spheres",
                      "pitch_over_r": s, "row_spacing_over_r": w, "taper": shape.taper, "bend_per_r": shape.bend,
                      "jitter_over_r": shape.jitter, "width_over_thickness_target": shape.flatness,
                      "fit": "scipy.optimize.least_squares on (pitch, row spacing); r from the union volume"},
        "targets": {"union_volume": volume, "sphericity_2d": sphericity, "density": density, "n_spheres": n},
        "density": density,
        "n_spheres": n,
        "spheres": [[float(x), float(y), float(z), float(r)] for x, y, z in centres],
        "radius": float(r),
        "union_volume": mp["volume"],
        "union_volume_grid_change_half_resolution": float(coarse / mp["volume"] - 1.0),
        "sphere_volume_sum": vsum,
        "overcount_sum_over_union": float(vsum / mp["volume"]),
        "mass": mp["mass"],
        "centre_of_mass": [float(v) for v in mp["centre_of_mass"]],
        "principal_inertia": [float(mp["inertia"][i, i]) for i in range(3)],
        "inertia_offdiag_max": float(np.max(np.abs(mp["inertia"] - np.diag(np.diag(mp["inertia"]))))),
        "surface_area": area,
        "sphericity_2d": {
            "value": float(np.mean(ff)),
            "definition": "4 pi A / P^2 of the projected silhouette (ISO 9276-6 form factor; the "
                          "'sphericity' of photo-optical analysers), P the exact boundary length",
            "orientation_sampling": f"{N_VIEWS} view directions, Fibonacci lattice uniform on the half-sphere "
                                    "(particles tumbling in free fall past a line-scan camera)",
            "std_over_views": float(np.std(ff)),
            "p10_p50_p90": [float(v) for v in np.percentile(ff, [10, 50, 90])],
            "mean_sqrt_variant": float(np.mean(np.sqrt(ff))),
            "views_along_x_y_z": [float(v) for v in cs.form_factor(a_ax, p_ax)],
            "max_hole_area_fraction": holes,
        },
        "sphericity_3d_wadell": cs.wadell_sphericity(mp["volume"], area),
        "equivalent_diameters": diameters,
        "extents": [float(v) for v in np.ptp(centres, axis=0) + 2.0 * r],
    }
    if note is not None:
        tpl["paper_note"] = note
    return tpl


def study_template(study, volume: float | None = None, sphericity: float | None = None,
                   documented: bool = False) -> dict:
    """The template of ``study`` (an analysis.study.definition.Study): its [material] targets (``volume`` and
    ``sphericity`` override them, as the command line's --volume and --sphericity), its [clump] shape, its seed.
    ``documented``: the study folder has a ``clump_template.md`` (the first line points to it)."""
    mat, clump, src = study.material, study.clump, str(study.path)
    needed = ["spheres_per_particle"] + [k for k, o in (("particle_volume", volume), ("sphericity", sphericity))
                                         if o is None]
    for key in needed:
        if key not in mat:
            raise InputError(f"{src}: [material] {key} missing (needed for the clump template)")
    for key in SHAPE_KEYS:
        if key not in clump:
            raise InputError(f"{src}: [clump] {key} missing (needed for the clump template)")
    where = ("--volume" if volume is not None else f"{src}: [material] particle_volume",
             "--sphericity" if sphericity is not None else f"{src}: [material] sphericity",
             f"{src}: [material] spheres_per_particle")
    shape = RibbonShape(clump["taper"], clump["bend_per_r"], clump["jitter_over_r"], clump["width_over_thickness"])
    about = (f"{clump.get('about', f'{study.name} clump template')}; made by "
             f"'python3 -m analysis clump --study STUDY'" + ("; see clump_template.md" if documented else ""))
    return build_template(volume if volume is not None else float(mat["particle_volume"]),
                          sphericity if sphericity is not None else float(mat["sphericity"]),
                          float(mat["real_density"]), int(mat["spheres_per_particle"]), study.seed, shape, where,
                          about=about, note=clump.get("note"),
                          measured_diameter=(clump["measured_diameter_key"], float(mat["particle_diameter"]))
                          if "measured_diameter_key" in clump else None)


def to_json(tpl: dict) -> str:
    """JSON text with every list of numbers on one line."""
    text = json.dumps(tpl, indent=1)
    return re.sub(r"\[\s*([-+0-9.eE,\s]+?)\s*\]",
                  lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text) + "\n"
