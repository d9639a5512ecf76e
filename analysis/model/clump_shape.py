"""Geometry of a union of (overlapping) spheres: volume, surface, mass properties, 2D projections.

Conventions: SI units (m, kg, kg/m^3); ``centres`` is an (n, 3) array, ``radii`` an (n,) array.
Every quantity is computed on the UNION of the spheres (overlaps counted once), never on the sum.

Methods (all deterministic, no random numbers):
- volume, centre of mass, inertia tensor: columns on an (n_grid x n_grid) midpoint grid in x, y;
  along z each column is integrated exactly (union of the spheres' chords).
- surface area: Archimedes slicing of each sphere (dA = r dz dphi); in each slice the azimuth arcs
  covered by the other spheres are removed exactly.
- projected area and perimeter of the union of circles: exact, from the uncovered arcs of each
  circle (perimeter = sum r * arc, area by Green's theorem on those arcs).
- 2D shape factor ("form factor", ISO 9276-6; what image analysers call circularity or
  sphericity) = 4 pi A / P^2; averaged over a Fibonacci set of view directions uniform on the
  half-sphere (random tumbling in free fall).
"""
from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi
_TIE = 1e-12  # m: centres closer than this with equal radii count as the same sphere


# ---------------------------------------------------------------- arcs on a circle
def _halfwidth(rho: np.ndarray, num: np.ndarray, dxy: np.ndarray) -> np.ndarray:
    """Half-width (rad) of the arc cos(phi - phi_j) > num / (2 rho dxy); 0 = none, pi = all."""
    den = 2.0 * rho * dxy
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), np.where(num < 0.0, -2.0, 2.0))
    return np.arccos(np.clip(k, -1.0, 1.0))


def _gaps(centre: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Uncovered arcs of a circle covered by arcs (centre, half-width), row-wise.

    ``centre``, ``half``: (m, k) arrays (rad). Returns (start, end) arrays of shape (m, 2k+1);
    empty gaps have start == end. The gaps are disjoint and lie in [0, 2 pi].
    """
    start = np.mod(centre - half, TWO_PI)
    end = start + 2.0 * half
    zero = np.zeros_like(start)
    lo = np.concatenate([start, zero], axis=1)
    hi = np.concatenate([np.minimum(end, TWO_PI), np.maximum(end - TWO_PI, 0.0)], axis=1)
    order = np.argsort(lo, axis=1)
    lo = np.take_along_axis(lo, order, axis=1)
    hi = np.take_along_axis(hi, order, axis=1)
    reach = np.maximum.accumulate(hi, axis=1)
    prev = np.concatenate([np.zeros((lo.shape[0], 1)), reach[:, :-1]], axis=1)
    g0 = np.concatenate([prev, reach[:, -1:]], axis=1)
    g1 = np.concatenate([lo, np.full((lo.shape[0], 1), TWO_PI)], axis=1)
    g1 = np.maximum(g1, g0)
    return g0, g1


def _cover_arcs(centres2: np.ndarray, radii: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Arcs of circle i covered by the other circles; centres2 is (m, n, 2) for m views."""
    others = [j for j in range(len(radii)) if j != i]
    d = centres2[:, others, :] - centres2[:, i:i + 1, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    rj = radii[others][None, :]
    num = radii[i] ** 2 + dist ** 2 - rj ** 2
    half = _halfwidth(np.full_like(dist, radii[i]), num, dist)
    same = (dist < _TIE) & (np.abs(rj - radii[i]) < _TIE) & (np.array(others)[None, :] < i)
    half = np.where(same, np.pi, half)
    return np.arctan2(d[..., 1], d[..., 0]), half


def circles_union_area_perimeter(centres2: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact area (m^2) and boundary length (m) of a union of circles, for m views at once.

    ``centres2``: (n, 2) or (m, n, 2). The boundary length includes any interior holes.
    """
    c = np.asarray(centres2, dtype=float)
    single = c.ndim == 2
    c = c[None] if single else c
    r = np.asarray(radii, dtype=float)
    area = np.zeros(c.shape[0])
    perim = np.zeros(c.shape[0])
    for i in range(len(r)):
        if len(r) > 1:
            g0, g1 = _gaps(*_cover_arcs(c, r, i))
        else:
            g0, g1 = np.zeros((c.shape[0], 1)), np.full((c.shape[0], 1), TWO_PI)
        cx, cy = c[:, i, 0:1], c[:, i, 1:2]
        perim += r[i] * np.sum(g1 - g0, axis=1)
        green = r[i] ** 2 * (g1 - g0) + r[i] * (cx * (np.sin(g1) - np.sin(g0)) - cy * (np.cos(g1) - np.cos(g0)))
        area += 0.5 * np.sum(green, axis=1)
    return (area[0], perim[0]) if single else (area, perim)


# ---------------------------------------------------------------- view directions
def view_directions(n: int) -> np.ndarray:
    """n unit vectors uniform on the upper half-sphere (Fibonacci lattice), shape (n, 3)."""
    k = np.arange(n) + 0.5
    z = k / n
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    s = np.sqrt(1.0 - z ** 2)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def project(centres: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Centres projected on the planes normal to each direction: (m, n, 2) in metres."""
    d = np.atleast_2d(directions) / np.linalg.norm(np.atleast_2d(directions), axis=1)[:, None]
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(d, e1)
    c = np.asarray(centres, dtype=float)
    return np.stack([c @ e1.T, c @ e2.T], axis=2).transpose(1, 0, 2)


def projected_area_perimeter(centres: np.ndarray, radii: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Area (m^2) and perimeter (m) of the silhouette of the sphere union along each direction."""
    return circles_union_area_perimeter(project(centres, directions), radii)


def form_factor(area: np.ndarray, perimeter: np.ndarray) -> np.ndarray:
    """ISO 9276-6 form factor 4 pi A / P^2 (1 for a circle)."""
    return 4.0 * np.pi * np.asarray(area) / np.asarray(perimeter) ** 2


def mean_form_factor(centres: np.ndarray, radii: np.ndarray, n_views: int = 400) -> float:
    """Form factor 4 pi A / P^2 averaged over n_views directions uniform on the sphere."""
    a, p = projected_area_perimeter(centres, radii, view_directions(n_views))
    return float(np.mean(form_factor(a, p)))


# ---------------------------------------------------------------- 3D union
def surface_area(centres: np.ndarray, radii: np.ndarray, n_slices: int = 2000) -> float:
    """Surface area (m^2) of the union: the parts of each sphere inside no other sphere."""
    c = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)
    total = 0.0
    u = (np.arange(n_slices) + 0.5) / n_slices * 2.0 - 1.0  # z / r_i, midpoints
    for i in range(len(r)):
        z = u * r[i]
        if len(r) == 1:
            total += 4.0 * np.pi * r[i] ** 2
            continue
        others = [j for j in range(len(r)) if j != i]
        d = c[others] - c[i]
        dxy = np.hypot(d[:, 0], d[:, 1])[None, :]
        rho = np.sqrt(np.maximum(r[i] ** 2 - z ** 2, 0.0))[:, None]
        num = r[i] ** 2 + np.sum(d ** 2, axis=1)[None, :] - 2.0 * z[:, None] * d[None, :, 2] - r[others][None, :] ** 2
        half = _halfwidth(np.broadcast_to(rho, num.shape), num, np.broadcast_to(dxy, num.shape))
        same = (np.linalg.norm(d, axis=1) < _TIE) & (np.abs(r[others] - r[i]) < _TIE) & (np.array(others) < i)
        half = np.where(same[None, :], np.pi, half)
        g0, g1 = _gaps(np.broadcast_to(np.arctan2(d[:, 1], d[:, 0])[None, :], half.shape), half)
        total += r[i] * np.sum(g1 - g0) * (2.0 * r[i] / n_slices)
    return float(total)


def _column_moments(centres: np.ndarray, radii: np.ndarray, n_grid: int):
    """Per-column z-moments of the union on a midpoint (x, y) grid: (x, y, m0, m1, m2, cell area)."""
    c = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)
    lo_xy = np.min(c[:, :2] - r[:, None], axis=0)
    hi_xy = np.max(c[:, :2] + r[:, None], axis=0)
    hx, hy = (hi_xy - lo_xy) / n_grid
    x = lo_xy[0] + (np.arange(n_grid) + 0.5) * hx
    y = lo_xy[1] + (np.arange(n_grid) + 0.5) * hy
    X, Y = (a.ravel() for a in np.meshgrid(x, y, indexing="ij"))
    h2 = r[None, :] ** 2 - (X[:, None] - c[None, :, 0]) ** 2 - (Y[:, None] - c[None, :, 1]) ** 2
    inside = h2 > 0.0
    h = np.sqrt(np.where(inside, h2, 0.0))
    lo = np.where(inside, c[None, :, 2] - h, 0.0)
    hi = np.where(inside, c[None, :, 2] + h, 0.0)
    order = np.argsort(lo, axis=1)
    lo = np.take_along_axis(lo, order, axis=1)
    hi = np.take_along_axis(hi, order, axis=1)
    reach = np.maximum.accumulate(hi, axis=1)
    prev = np.concatenate([np.full((lo.shape[0], 1), -np.inf), reach[:, :-1]], axis=1)
    a = np.maximum(lo, prev)
    b = np.maximum(hi, a)
    m0 = np.sum(b - a, axis=1)
    m1 = np.sum(b ** 2 - a ** 2, axis=1) / 2.0
    m2 = np.sum(b ** 3 - a ** 3, axis=1) / 3.0
    return X, Y, m0, m1, m2, hx * hy


def mass_properties(centres: np.ndarray, radii: np.ndarray, density: float, n_grid: int = 400) -> dict:
    """Volume (m^3), mass (kg), centre of mass (m) and inertia tensor about it (kg m^2) of the union."""
    X, Y, m0, m1, m2, da = _column_moments(centres, radii, n_grid)
    vol = float(np.sum(m0) * da)
    com = np.array([np.sum(X * m0), np.sum(Y * m0), np.sum(m1)]) * da / vol
    sxx = np.sum(X * X * m0) * da
    syy = np.sum(Y * Y * m0) * da
    szz = np.sum(m2) * da
    sxy = np.sum(X * Y * m0) * da
    sxz = np.sum(X * m1) * da
    syz = np.sum(Y * m1) * da
    second = np.array([[sxx, sxy, sxz], [sxy, syy, syz], [sxz, syz, szz]]) - vol * np.outer(com, com)
    inertia = density * (np.trace(second) * np.eye(3) - second)
    return {"volume": vol, "mass": density * vol, "centre_of_mass": com, "inertia": inertia}


def union_volume(centres: np.ndarray, radii: np.ndarray, n_grid: int = 400) -> float:
    """Volume (m^3) of the union of spheres."""
    X, Y, m0, m1, m2, da = _column_moments(centres, radii, n_grid)
    return float(np.sum(m0) * da)


def principal_frame(centres: np.ndarray, radii: np.ndarray, density: float, n_grid: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres moved to the union's centre of mass and rotated onto its principal axes.

    Returns (new centres (n, 3), principal moments ascending (kg m^2), rotation R with
    new = (old - com) @ R; columns of R are the principal axes in the old frame).
    """
    mp = mass_properties(centres, radii, density, n_grid)
    moments, axes = np.linalg.eigh(mp["inertia"])
    if np.linalg.det(axes) < 0.0:
        axes[:, 2] *= -1.0
    new = (np.asarray(centres, dtype=float) - mp["centre_of_mass"]) @ axes
    return new, moments, axes


def wadell_sphericity(volume: float, area: float) -> float:
    """Wadell's 3D sphericity: surface of the volume-equivalent sphere / actual surface."""
    return float(np.pi ** (1.0 / 3.0) * (6.0 * volume) ** (2.0 / 3.0) / area)


def sphere_volumes_sum(radii: np.ndarray) -> float:
    """Sum of the individual sphere volumes (m^3): what a naive clump mass would use."""
    return float(np.sum(4.0 / 3.0 * np.pi * np.asarray(radii, dtype=float) ** 3))


def silhouette_mask(centres2: np.ndarray, radii: np.ndarray, n_pixels: int = 400) -> tuple[np.ndarray, float]:
    """Rasterised silhouette of a union of circles (bool image) and the pixel area (m^2)."""
    c = np.asarray(centres2, dtype=float)
    r = np.asarray(radii, dtype=float)
    lo = np.min(c - r[:, None], axis=0)
    hi = np.max(c + r[:, None], axis=0)
    h = float(np.max(hi - lo)) / n_pixels
    x = lo[0] + (np.arange(n_pixels) + 0.5) * h
    y = lo[1] + (np.arange(n_pixels) + 0.5) * h
    X, Y = np.meshgrid(x, y, indexing="ij")
    mask = np.zeros_like(X, dtype=bool)
    for (cx, cy), ri in zip(c, r):
        mask |= (X - cx) ** 2 + (Y - cy) ** 2 < ri ** 2
    return mask, h * h


def mean_surface_lever(centres: np.ndarray, radii: np.ndarray, origin=(0.0, 0.0, 0.0),
                       n_per_sphere: int = 20000, seed: int = 0) -> float:
    """Mean distance [m] from ``origin`` (the particle's centre of mass) to a point drawn uniformly on
    the union's outer surface: the mean lever of Eq. 7's rolling torque when R_i is measured from the
    particle's centre of mass (EDEM) and contacts are spread uniformly over the surface.
    Points on each sphere's surface that lie inside another sphere are discarded (area-weighted)."""
    c = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)
    rng = np.random.default_rng(seed)
    keep = []
    for i in range(len(c)):
        u = rng.normal(size=(n_per_sphere, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        p = c[i] + r[i] * u
        d = np.linalg.norm(p[:, None, :] - c[None, :, :], axis=2)
        d[:, i] = np.inf
        w = ~(d < r[None, :]).any(axis=1)
        keep.append(np.column_stack([p[w], np.full(w.sum(), r[i] ** 2)]))   # weight ~ sphere area
    pts = np.vstack(keep)
    dist = np.linalg.norm(pts[:, :3] - np.asarray(origin, dtype=float), axis=1)
    return float(np.average(dist, weights=pts[:, 3]))
