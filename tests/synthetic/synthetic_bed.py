"""Synthetic rotating-drum beds of KNOWN free-surface angle, for testing analysis.model.angle.

A bed is the circular segment of a drum of radius R (axis through the origin along 'x' or
'y', gravity -z) holding ``fill_fraction`` of the cross-section area, below a flat free
surface at signed angle ``angle_deg`` (sign convention of :mod:`analysis.model.angle`: positive
when the surface rises towards d = e_z x e_axis), over an axial length ``length`` centred on
the origin.  It is filled by random sequential addition (RSA) of non-overlapping spheres (or
of multisphere clumps) lying wholly inside the drum and below the surface.  Options: an
S-shaped surface (linear over the central part, curled at toe and shoulder) and a few
spheres in flight above the surface.  Units: metres, degrees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from analysis.model.angle import axis_vector, check_axis, rise_direction, segment_half_angle_rad
from analysis.errors import InputError


@dataclass
class SyntheticBed:
    """Spheres (points (N, 3), radii (N,), m) and the truth they were built from."""

    points: np.ndarray
    radii: np.ndarray
    angle_signed_deg: float
    fill_fraction: float
    drum_radius: float
    axis: str
    surface_offset_m: float           # signed distance of the flat surface from the axis (along its upward normal)
    flying: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))   # True for spheres in flight
    clump_id: np.ndarray | None = None  # clump index per sphere (multisphere beds)

    @property
    def angle_deg(self) -> float:
        return abs(self.angle_signed_deg)


def s_shape_offset(u: np.ndarray, half_chord: float, amplitude: float, linear_fraction: float) -> np.ndarray:
    """Deviation (m, along the surface normal) of an S-shaped surface from the flat line.

    Zero for |u| <= linear_fraction * half_chord; beyond, -amplitude * sign(u) * q**2 with q
    rising from 0 to 1 at the chord end: amplitude > 0 flattens toe and shoulder.
    """
    uc = linear_fraction * half_chord
    q = np.clip((np.abs(u) - uc) / max(half_chord - uc, 1e-12), 0.0, 1.0)
    return -amplitude * np.sign(u) * q ** 2


def _rsa(region_ok, sample, n_target_attempts: int, batch: int = 300, pts: np.ndarray | None = None,
         rad: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Random sequential addition: candidates ``c, r = sample(m)`` (m at a time) kept when
    ``region_ok(c, r)`` and not overlapping the spheres placed so far (``pts``, ``rad``).

    Of two candidates in a batch that overlap, the later one is rejected (vectorised; never
    produces an overlap, slightly lower acceptance than strict one-by-one RSA).
    """
    from scipy.spatial import cKDTree

    pts = np.zeros((0, 3)) if pts is None else pts
    rad = np.zeros(0) if rad is None else rad
    attempts = 0
    while attempts < n_target_attempts:
        m = min(batch, n_target_attempts - attempts)
        attempts += m
        c, r = sample(m)
        ok = region_ok(c, r)
        c, r = c[ok], r[ok]
        if len(c) == 0:
            continue
        rmax = max(float(r.max()), float(rad.max()) if rad.size else 0.0)
        bad = np.zeros(len(c), dtype=bool)
        if len(pts):
            sdm = cKDTree(c).sparse_distance_matrix(cKDTree(pts), 2 * rmax, output_type="ndarray")
            hit = sdm["v"] < r[sdm["i"]] + rad[sdm["j"]]
            bad[sdm["i"][hit]] = True
        pairs = cKDTree(c).query_pairs(2 * rmax, output_type="ndarray")
        if len(pairs):
            d = np.linalg.norm(c[pairs[:, 0]] - c[pairs[:, 1]], axis=1)
            hit = d < r[pairs[:, 0]] + r[pairs[:, 1]]
            bad[pairs[hit, 1]] = True      # the later of two clashing candidates goes
        pts = np.vstack([pts, c[~bad]])
        rad = np.concatenate([rad, r[~bad]])
    return pts, rad


def _jittered_fcc(lo: np.ndarray, hi: np.ndarray, spacing: float, jitter: float,
                  rng: np.random.Generator) -> np.ndarray:
    """FCC sites (nearest-neighbour distance ``spacing``), randomly rotated and shifted, each
    moved by a random vector of length <= jitter, covering the box [lo, hi] (m)."""
    from scipy.spatial.transform import Rotation

    a = spacing * math.sqrt(2.0)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo)) + a
    n = int(math.ceil(half / a))
    g = np.arange(-n, n + 1) * a
    cells = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    basis = np.array([[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]]) * a
    sites = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) + rng.random(3) * a
    sites = Rotation.random(random_state=rng).apply(sites) + centre
    sites = sites[np.all((sites >= lo) & (sites <= hi), axis=1)]
    d = rng.normal(size=sites.shape)
    d *= (jitter * rng.random(len(sites)) ** (1.0 / 3.0) / np.linalg.norm(d, axis=1))[:, None]
    return sites + d


def _relaxed_random(region_ok, lo: np.ndarray, hi: np.ndarray, radius_of, rng: np.random.Generator,
                    volume_fraction: float, big_r: float, surface, r_cap: float,
                    max_iter: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Random dense packing cut by the surface: random centres at ``volume_fraction`` in the
    bed region extended 3 r_cap above the surface, overlaps relaxed away (pairwise push-apart
    over-relaxed 1.5x,
    drum wall and end walls as constraints), then only spheres wholly below the surface kept.
    Remaining overlaps (if any) are removed by dropping the later sphere of each pair."""
    from scipy.spatial import cKDTree

    ext = 3.0 * r_cap
    hi = hi.copy()
    hi[1] += ext

    def ok_ext(c, r):
        return (np.hypot(c[:, 0], c[:, 1]) <= big_r - r) & (c[:, 1] <= surface(c[:, 0]) + ext - r)

    probe = lo + rng.random((20000, 3)) * (hi - lo)
    share = ok_ext(probe, np.full(len(probe), r_cap)).mean()
    r_mean_vol = float(np.mean(radius_of(2000) ** 3))
    n = int(volume_fraction * share * np.prod(hi - lo) / (4.0 / 3.0 * math.pi * r_mean_vol))
    pts, rad = np.zeros((0, 3)), np.zeros(0)
    while len(rad) < n:
        c = lo + rng.random((2 * n, 3)) * (hi - lo)
        r = radius_of(2 * n)
        keep = ok_ext(c, r)
        pts, rad = np.vstack([pts, c[keep]])[:n], np.concatenate([rad, r[keep]])[:n]
    zlo, zhi = lo[2], hi[2]
    for _ in range(max_iter):
        pairs = cKDTree(pts).query_pairs(2.0 * float(rad.max()), output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = pts[j] - pts[i]
        dist = np.linalg.norm(d, axis=1)
        ov = rad[i] + rad[j] - dist
        hit = ov > 0
        if not hit.any():
            break
        i, j, d, dist, ov = i[hit], j[hit], d[hit], dist[hit], ov[hit]
        push = (0.75 * (ov + 1e-6 * r_cap) / np.maximum(dist, 1e-12))[:, None] * d
        delta = np.zeros_like(pts)
        np.add.at(delta, i, -push)
        np.add.at(delta, j, push)
        pts += delta
        # constraints: drum wall, end walls, extended top
        rho = np.hypot(pts[:, 0], pts[:, 1])
        lim = big_r - rad
        out = rho > lim
        pts[out, :2] *= (lim[out] / rho[out])[:, None]
        pts[:, 2] = np.clip(pts[:, 2], zlo, zhi)
        top = surface(pts[:, 0]) + ext - rad
        pts[:, 1] = np.minimum(pts[:, 1], top)
    pairs = cKDTree(pts).query_pairs(2.0 * float(rad.max()), output_type="ndarray")
    if len(pairs):
        dist = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
        clash = pairs[dist < rad[pairs[:, 0]] + rad[pairs[:, 1]], 1]
    else:
        clash = np.zeros(0, dtype=int)
    keep = region_ok(pts, rad)
    keep[clash] = False
    return pts[keep], rad[keep]


def _validate(angle_deg: float, fill_fraction: float, drum_radius: float, length: float) -> None:
    if not (math.isfinite(angle_deg) and abs(angle_deg) < 90.0):
        raise InputError(f"angle_deg {angle_deg!r} out of range (allowed -90 < angle < 90)")
    if not (0.02 <= fill_fraction <= 0.5):
        raise InputError(f"fill_fraction {fill_fraction!r} out of range (allowed 0.02 .. 0.5)")
    if not (drum_radius > 0 and length > 0):
        raise InputError(f"drum_radius {drum_radius!r} and length {length!r} must be > 0 m")


def make_bed(angle_deg: float, fill_fraction: float = 1 / 3, drum_radius: float = 0.05, axis: str = "y",
             length: float = 0.1, r_min: float = 2.5e-3, r_max: float = 3.0e-3, seed: int = 0,
             s_amplitude: float = 0.0, s_linear_fraction: float = 0.7, n_flying: int = 0,
             flying_gap: tuple[float, float] = (2.0e-3, 12.0e-3), packing: str = "random",
             volume_fraction: float = 0.45, surface_fill: float = 30.0,
             jitter: float = 0.3e-3, attempts_per_volume: float = 30.0,
             clump: tuple[int, float] | None = None) -> SyntheticBed:
    """Random bed of spheres (or clumps) below a surface at ``angle_deg`` (signed), m and deg.

    ``clump = (k, bounding_radius)`` places clumps of k overlapping spheres (radii r_min..r_max,
    centres uniform within bounding_radius - r of the clump centre) instead of single
    spheres; clumps never overlap each other.  ``n_flying`` spheres are put above the
    central half of the surface with a gap in ``flying_gap`` (m) between their bottom and
    the surface.  ``packing``: 'lattice' (FCC, nearest-neighbour distance 2 r_max + 2 jitter,
    sites moved by <= jitter) or 'rsa' (``attempts_per_volume`` attempts per sphere volume of
    the sampling box).  ``surface_fill``: RSA attempts per sphere volume of a slab r_max thick
    under the surface, filling the holes that cutting the packing left in the top layer
    (0: none; single spheres only).
    """
    check_axis(axis)
    _validate(angle_deg, fill_fraction, drum_radius, length)
    rng = np.random.default_rng(seed)
    big_r = float(drum_radius)
    half_angle = segment_half_angle_rad(fill_fraction)
    level = -big_r * math.cos(half_angle)          # surface offset along the upward normal
    half_chord = big_r * math.sin(half_angle)
    amp = float(s_amplitude)

    def surface(u):
        return level + (s_shape_offset(u, half_chord, amp, s_linear_fraction) if amp else 0.0)

    if clump is None:
        def radius_of(m):
            return rng.uniform(r_min, r_max, m)
    else:
        k, bound = int(clump[0]), float(clump[1])
        if not (k >= 1 and bound >= r_max):
            raise InputError(f"clump {clump!r}: need k >= 1 and bounding radius >= r_max {r_max} m")

        def radius_of(m):
            return np.full(m, bound)

    def region_ok(c, r):            # c in the (u, w, axial) frame of the surface
        inside = np.hypot(c[:, 0], c[:, 1]) <= big_r - r
        below = c[:, 1] <= surface(c[:, 0]) - r
        return inside & below

    rb = r_max if clump is None else float(clump[1])
    box_lo = np.array([-big_r, -big_r, -0.5 * length + rb])
    box_hi = np.array([big_r, level + abs(amp), 0.5 * length - rb])
    if packing == "random":
        centres, rad = _relaxed_random(region_ok, box_lo, box_hi, radius_of, rng, volume_fraction,
                                       big_r, surface, rb)
    elif packing == "lattice":
        centres = _jittered_fcc(box_lo, box_hi, 2.0 * rb + 2.0 * jitter, jitter, rng)
        rad = radius_of(len(centres))
        ok = region_ok(centres, rad)
        centres, rad = centres[ok], rad[ok]
    elif packing == "rsa":
        n_att = int(attempts_per_volume * length * (box_hi - box_lo)[:2].prod()
                    / (4.0 / 3.0 * math.pi * rb ** 3)) + 1
        centres, rad = _rsa(region_ok, lambda m: (box_lo + rng.random((m, 3)) * (box_hi - box_lo), radius_of(m)),
                            n_att)
    else:
        raise InputError(f"packing {packing!r}: unknown (allowed 'random', 'lattice', 'rsa')")

    if surface_fill and clump is None:   # fill the holes the cut left in the top layer
        def sample_top(m):
            r = radius_of(m)
            uu = rng.uniform(-big_r, big_r, m)
            ww = surface(uu) - r - rng.random(m) * r_max
            return np.column_stack([uu, ww, rng.uniform(box_lo[2], box_hi[2], m)]), r

        n_top = int(surface_fill * 2.0 * big_r * r_max * length / (4.0 / 3.0 * math.pi * r_max ** 3)) + 1
        centres, rad = _rsa(region_ok, sample_top, n_top, batch=100, pts=centres, rad=rad)

    clump_id = None
    if clump is not None:
        k, bound = int(clump[0]), float(clump[1])
        nc = len(centres)
        rm = rng.uniform(r_min, r_max, (nc, k))
        dirs = rng.normal(size=(nc, k, 3))
        dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
        dist = (bound - rm) * rng.random((nc, k)) ** (1.0 / 3.0)
        centres = (centres[:, None, :] + dirs * dist[..., None]).reshape(-1, 3)
        rad = rm.ravel()
        clump_id = np.repeat(np.arange(nc), k)

    flying = np.zeros(len(rad), dtype=bool)
    if n_flying:
        fu = rng.uniform(-0.5 * half_chord, 0.5 * half_chord, n_flying)
        fr = rng.uniform(r_min, r_max, n_flying)
        fw = surface(fu) + fr + rng.uniform(flying_gap[0], flying_gap[1], n_flying)
        fa = rng.uniform(-0.5 * length + r_max, 0.5 * length - r_max, n_flying)
        fly = np.column_stack([fu, fw, fa])
        inside = np.hypot(fu, fw) <= big_r - fr
        centres = np.vstack([centres, fly[inside]])
        rad = np.concatenate([rad, fr[inside]])
        flying = np.concatenate([flying, np.ones(int(inside.sum()), dtype=bool)])
        if clump_id is not None:
            clump_id = np.concatenate([clump_id, -1 - np.arange(int(inside.sum()))])

    theta = math.radians(angle_deg)
    t = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    s = centres[:, 0] * t[0] + centres[:, 1] * n[0]
    z = centres[:, 0] * t[1] + centres[:, 1] * n[1]
    pts = (s[:, None] * rise_direction(axis) + z[:, None] * np.array([0.0, 0.0, 1.0])
           + centres[:, 2:3] * axis_vector(axis))
    return SyntheticBed(points=pts, radii=rad, angle_signed_deg=float(angle_deg), fill_fraction=float(fill_fraction),
                        drum_radius=big_r, axis=axis, surface_offset_m=level, flying=flying, clump_id=clump_id)


def paper_like_bed(angle_deg: float = 52.6, seed: int = 0, n_clumps: int = 627, axis: str = "y",
                   fill_fraction: float = 0.35, length: float = 0.32) -> SyntheticBed:
    """Multisphere bed at the paper's scale: D = 0.1 m, clumps of 12 spheres (r 2.5-3 mm,
    bounding radius 4.5 mm), ``n_clumps`` clumps (~7500 spheres; the clumps with the lowest
    axial coordinate are kept, so the bed is shorter than ``length`` along the axis)."""
    bed = make_bed(angle_deg, fill_fraction=fill_fraction, drum_radius=0.05, axis=axis, length=length,
                   seed=seed, clump=(12, 4.5e-3))
    if bed.clump_id is None or bed.clump_id.max() + 1 < n_clumps:
        raise InputError(f"paper_like_bed: only {0 if bed.clump_id is None else bed.clump_id.max() + 1} clumps "
                         f"fit in length {length} m (need {n_clumps}); use a longer drum")
    axial = bed.points @ axis_vector(axis)
    ncl = int(bed.clump_id.max()) + 1
    first = np.full(ncl, np.inf)
    np.minimum.at(first, bed.clump_id, axial)
    chosen = np.argsort(first)[:n_clumps]
    mask = np.isin(bed.clump_id, chosen)
    bed.points, bed.radii, bed.clump_id, bed.flying = (bed.points[mask], bed.radii[mask], bed.clump_id[mask],
                                                       bed.flying[mask])
    return bed
