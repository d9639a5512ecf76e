"""YADE 2023.02a checks of the drum scene's collision masks (yade_scripts.scene).

The drum's facets rotate, so without masks the collider pairs every facet with its neighbours: thousands
of potential facet-facet interactions that no functor handles. The masks must remove those and nothing else.
"""
import math

import numpy as np
import pytest

yade = pytest.importorskip("yade")
from yade import O  # noqa: E402

from yade_scripts import contact_model as cm  # noqa: E402
from yade_scripts import scene  # noqa: E402
from yade_scripts import single_contact as sc  # noqa: E402

R = sc.RADIUS


def _drum_with_two_clumps(avoid_self: bool) -> dict:
    """Small drum (D 0.05 m), two 2-sphere clumps dropped side by side, touching, onto its floor; returns the
    count of potential and real interactions by shape pair after 6000 steps (0.14 s: they fall onto the floor and come to rest)."""
    p = sc.params()
    O.reset()
    pmat = O.materials.append(cm.particle_material(p, sc.DENSITY))
    wmat = O.materials.append(cm.wall_material(p))
    scene.build_drum(0.025, 0.025, wmat, segments=24)
    z = -0.025 + 2.5 * R
    spheres = np.array([[-3 * R, 0, z, R], [-R, 0, z, R], [R, 0, z, R], [3 * R, 0, z, R]])
    scene.add_clumps(spheres, 2, pmat, clump_mass=2 * 4 / 3 * math.pi * R ** 3 * sc.DENSITY, clump_inertia=None)
    O.dt = 0.2 * sc.rayleigh(p)
    inertia = min(min(b.state.inertia) for b in O.bodies if b.isClump)   # keeps the rolling spring stable
    O.engines = scene.engines(p, R, 1e-3, verlet=0.1 * R, dt=O.dt, inertia=inertia)
    if not avoid_self:
        O.engines[1].avoidSelfInteractionMask = 0
    O.run(6000, True)
    counts: dict = {}
    for i in O.interactions.all(onlyReal=False):
        key = "-".join(sorted((type(O.bodies[i.id1].shape).__name__, type(O.bodies[i.id2].shape).__name__)))
        c = counts.setdefault(key, [0, 0])
        c[0] += 1
        c[1] += int(i.isReal)
    return counts


def test_masks_remove_facet_pairs_and_keep_particle_contacts():
    counts = _drum_with_two_clumps(avoid_self=True)
    assert "Facet-Facet" not in counts
    assert counts["Facet-Sphere"][1] >= 2      # the clumps rest on the floor
    assert counts["Sphere-Sphere"][1] >= 1     # the two clumps touch


def test_without_the_self_mask_facet_pairs_appear():
    counts = _drum_with_two_clumps(avoid_self=False)
    assert counts.get("Facet-Facet", [0, 0])[0] > 50
    assert counts["Facet-Facet"][1] == 0
