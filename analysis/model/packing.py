"""Initial placement of rigid multisphere particles in a closed drum, without overlap (no YADE).

Random sequential addition: random centre in the drum, uniformly random orientation (scipy's
``Rotation.random``), accepted when every member sphere lies inside the drum with a clearance and
touches no member of an already placed particle. Drum axis along y through the origin; SI units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.errors import InputError


@dataclass
class Placement:
    centres: np.ndarray      # (n, 3) particle reference points [m]
    rotations: np.ndarray    # (n, 3, 3) rotation matrices applied to the template
    spheres: np.ndarray      # (n * m, 4) member x, y, z, r [m]
    tries: int


def place_particles(template: np.ndarray, n: int, drum_radius: float, drum_length: float,
                    seed: int | list[int], clearance: float = 1e-4, max_tries: int = 2_000_000,
                    z_min: float | None = None, obstacles: np.ndarray | None = None,
                    max_failures: int | None = None) -> Placement:
    """Place up to ``n`` copies of ``template`` ((m, 4) array of x, y, z, r about its centre) in the drum.

    ``z_min`` limits centres to z >= z_min (fill the free space above a bed); ``obstacles`` are
    spheres (k, 4) already in the drum that new particles must not touch. With ``max_failures``,
    placement stops early after that many consecutive rejected tries and returns what it has
    (a batch fill); otherwise InputError is raised when ``n`` do not fit in ``max_tries``.
    """
    template = np.asarray(template, dtype=float)
    if n <= 0:
        raise InputError(f"number of particles {n} must be > 0")
    xyz, rad = template[:, :3], template[:, 3]
    bound = float(np.max(np.linalg.norm(xyz, axis=1) + rad))
    r_max = float(rad.max())
    if drum_radius <= bound + clearance or drum_length <= 2 * (bound + clearance):
        raise InputError(f"drum (D={2 * drum_radius} m, L={drum_length} m) is too small for a particle of "
                         f"bounding radius {bound:.4g} m")
    rng = np.random.default_rng(seed)
    m = len(rad)
    cell = 2 * bound + clearance          # grid of particle centres: neighbours lie in 27 cells
    grid: dict[tuple[int, int, int], list[int]] = {}
    centres = np.empty((n, 3))
    rots = np.empty((n, 3, 3))
    all_xyz = np.empty((n, m, 3))
    count, tries = 0, 0
    z_lo = -drum_radius if z_min is None else max(z_min, -drum_radius)
    tree = None
    if obstacles is not None and len(obstacles):
        from scipy.spatial import cKDTree
        obstacles = np.asarray(obstacles, dtype=float)
        tree = cKDTree(obstacles[:, :3])
        reach = r_max + float(obstacles[:, 3].max()) + clearance
    failures = 0
    batch = 4096
    while count < n:
        rot_batch = Rotation.random(batch, random_state=rng).as_matrix()
        c_batch = np.column_stack([rng.uniform(-drum_radius, drum_radius, batch),
                                   rng.uniform(-drum_length / 2, drum_length / 2, batch),
                                   rng.uniform(z_lo, drum_radius - bound, batch)])
        for c, rot in zip(c_batch, rot_batch):
            tries += 1
            if max_failures is not None and failures >= max_failures:
                break
            failures += 1
            if tries > max_tries:
                raise InputError(f"could place only {count} of {n} particles in the drum "
                                 f"(D={2 * drum_radius} m, L={drum_length} m) after {max_tries} tries")
            pts = xyz @ rot.T + c
            if (np.any(np.hypot(pts[:, 0], pts[:, 2]) + rad > drum_radius - clearance)
                    or np.any(np.abs(pts[:, 1]) + rad > drum_length / 2 - clearance)):
                continue
            key = tuple(np.floor(c / cell).astype(int))
            near = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                    for j in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ())]
            if near:
                other = all_xyz[near].reshape(-1, 3)
                d = np.linalg.norm(pts[:, None, :] - other[None, :, :], axis=2)
                if np.any(d < rad[:, None] + np.tile(rad, len(near))[None, :] + clearance):
                    continue
            if tree is not None:
                hits = tree.query_ball_point(pts, reach)
                if any(np.any(np.linalg.norm(obstacles[h, :3] - q, axis=1) < obstacles[h, 3] + rq + clearance)
                       for q, rq, h in zip(pts, rad, hits) if h):
                    continue
            failures = 0
            centres[count], rots[count], all_xyz[count] = c, rot, pts
            grid.setdefault(key, []).append(count)
            count += 1
            if count == n:
                break
        if max_failures is not None and failures >= max_failures:
            break
    centres, rots, all_xyz = centres[:count], rots[:count], all_xyz[:count]
    spheres = np.column_stack([all_xyz.reshape(-1, 3), np.tile(rad, count)])
    return Placement(centres, rots, spheres, tries)
