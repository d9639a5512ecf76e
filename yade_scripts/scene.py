"""Build the rotating-drum scene in YADE 2023.02a: facets, clumps, engines (runs inside YADE).

Frame: drum axis along +y through the origin, gravity along -z, SI units. The drum turns at
+omega about +y (RotationEngine with rotateAroundZero, so facets carry the wall velocity).
"""
from __future__ import annotations

import math

import numpy as np
from yade import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Facet_Aabb, NewtonIntegrator,
                  O, RotationEngine, Quaternion, Vector3, geom, utils)

from yade_scripts import contact_model

# Collision masks: particles 0b011, drum facets 0b110, and the collider's avoidSelfInteractionMask 0b100, so
# particle-particle and particle-facet pairs collide but facet-facet pairs are never created. Without this
# the rotating facets hold ~3,000 potential facet-facet interactions that no functor handles (no force:
# removing them changes no physics; measured ~5 % of the step, bench/speed/README.md).
PARTICLE_MASK = 0b011
WALL_MASK = 0b110
AVOID_SELF_MASK = 0b100


def build_drum(radius: float, length: float, mat, segments: int = 48) -> list[int]:
    """Closed cylinder of facets along y (end caps included); returns facet ids."""
    # geom.facetCylinder is along z in its own frame; rotate z -> y.
    ori = Quaternion(Vector3(1, 0, 0), -math.pi / 2)
    facets = geom.facetCylinder(center=(0, 0, 0), radius=radius, height=length, orientation=ori,
                                segmentsNumber=segments, wallMask=7, material=mat, fixed=True)
    for f in facets:
        f.groupMask = WALL_MASK
    return O.bodies.append(facets)


def add_clumps(spheres: np.ndarray, per_clump: int, mat, clump_mass: float,
               clump_inertia: np.ndarray | None) -> list[int]:
    """Add clumps from placed member spheres ((n*per_clump, 4) x, y, z, r); returns clump ids.

    Mass and principal inertia are set from the template's union (YADE's default sums member
    volumes, overcounting overlaps).
    """
    ids = []
    for i in range(len(spheres) // per_clump):
        sph = spheres[i * per_clump:(i + 1) * per_clump]
        members = [utils.sphere(tuple(s[:3]), float(s[3]), material=mat, mask=PARTICLE_MASK) for s in sph]
        cid, _ = O.bodies.appendClumped(members)
        st = O.bodies[cid].state
        st.mass = clump_mass
        if clump_inertia is not None:
            st.inertia = Vector3(*clump_inertia)
        ids.append(cid)
    return ids


def engines(p: dict, sphere_radius: float, force_ref: float, verlet: float,
            restitution_convention: str = "exact", dt: float | None = None, inertia: float | None = None,
            frict_angle=None) -> list:
    """Engine list; the RotationEngine is labelled ``drum_rotation`` and starts at rest.

    ``verlet`` [m]: the collider's Verlet distance; ``dt``/``inertia`` bound the rolling stiffness;
    ``frict_angle``: a MatchMaker for particle-wall friction (contact_model.wall_friction_matcher).
    """
    return [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()], verletDist=verlet,
                              avoidSelfInteractionMask=AVOID_SELF_MASK, label="collider"),
        contact_model.interaction_loop(p, sphere_radius, force_ref, restitution_convention, dt=dt, inertia=inertia,
                                       frict_angle=frict_angle),
        RotationEngine(rotationAxis=(0, 1, 0), angularVelocity=0.0, rotateAroundZero=True,
                       zeroPoint=(0, 0, 0), ids=[], label="drum_rotation"),
        NewtonIntegrator(damping=0.0, gravity=(0, 0, -9.81), label="newton"),
    ]


# --------------------------------------------------------------------------- the clumps read back
def clump_frame(cids: list[int]) -> dict:
    """The clumps' poses and velocities as analysis.study.frames stores them: quaternions (w, x, y, z)."""
    states = [O.bodies[i].state for i in cids]
    return {"pos": np.array([s.pos for s in states]), "vel": np.array([s.vel for s in states]),
            "quat": np.array([(q[3], q[0], q[1], q[2]) for q in (s.ori for s in states)]),
            "angvel": np.array([s.angVel for s in states])}


def member_offsets(cids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Member centres in each clump's body frame (n, m, 3) [m] and radii (n, m), in ``shape.members`` order."""
    offsets, radii = [], []
    for c in cids:
        members = O.bodies[c].shape.members
        offsets.append([tuple(members[k][0]) for k in members.keys()])
        radii.append([O.bodies[k].shape.radius for k in members.keys()])
    return np.array(offsets, dtype=float), np.array(radii, dtype=float)


def sphere_positions(member_ids: np.ndarray) -> np.ndarray:
    """Centres [m] of the clumps' member spheres, (n, 3)."""
    return np.array([O.bodies[int(i)].state.pos for i in member_ids])
