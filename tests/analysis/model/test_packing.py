"""Random sequential placement of multisphere particles in a drum (analysis.model.packing)."""
import numpy as np
import pytest
from scipy.spatial.distance import cdist

from analysis.errors import InputError
from analysis.model.packing import place_particles

ROD = np.array([[x, 0.0, 0.0, 2e-3] for x in np.linspace(-4e-3, 4e-3, 5)])  # 5-sphere rod, r = 2 mm


def _no_overlap(spheres, m, clearance):
    n = len(spheres) // m
    for i in range(n):
        a = spheres[i * m:(i + 1) * m]
        b = np.delete(spheres, np.s_[i * m:(i + 1) * m], axis=0)
        d = cdist(a[:, :3], b[:, :3])
        assert np.all(d >= a[:, 3:4] + b[:, 3][None, :] + clearance - 1e-12)


def test_particles_inside_drum_without_overlap_and_reproducible():
    p = place_particles(ROD, 60, 0.03, 0.03, seed=3, clearance=1e-4)
    s = p.spheres
    assert s.shape == (300, 4)
    assert np.all(np.hypot(s[:, 0], s[:, 2]) + s[:, 3] <= 0.03 - 1e-4 + 1e-12)
    assert np.all(np.abs(s[:, 1]) + s[:, 3] <= 0.015 - 1e-4 + 1e-12)
    _no_overlap(s, 5, 1e-4)
    q = place_particles(ROD, 60, 0.03, 0.03, seed=3, clearance=1e-4)
    np.testing.assert_array_equal(s, q.spheres)
    r = place_particles(ROD, 60, 0.03, 0.03, seed=4, clearance=1e-4)
    assert not np.allclose(s, r.spheres)


def test_rotations_are_rigid_copies_of_the_template():
    p = place_particles(ROD, 10, 0.03, 0.03, seed=1)
    for c, rot, i in zip(p.centres, p.rotations, range(10)):
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(p.spheres[i * 5:(i + 1) * 5, :3], ROD[:, :3] @ rot.T + c, atol=1e-15)


def test_obstacles_and_z_min_are_respected_and_batches_stop_early():
    floor = np.array([[x, y, -0.02, 3e-3] for x in np.linspace(-0.02, 0.02, 9) for y in np.linspace(-0.01, 0.01, 5)])
    p = place_particles(ROD, 1000, 0.03, 0.03, seed=2, obstacles=floor, z_min=0.0, max_failures=500)
    assert 0 < len(p.centres) < 1000          # a batch: stopped after 500 consecutive rejections
    assert np.all(p.centres[:, 2] >= 0.0)
    d = cdist(p.spheres[:, :3], floor[:, :3])
    assert np.all(d >= p.spheres[:, 3:4] + floor[:, 3][None, :])


def test_drum_too_small_or_too_full_is_refused():
    with pytest.raises(InputError, match="too small"):
        place_particles(ROD, 5, 0.005, 0.1, seed=1)
    with pytest.raises(InputError, match="could place only"):
        place_particles(ROD, 500, 0.02, 0.02, seed=1, max_tries=20000)
    with pytest.raises(InputError, match="must be > 0"):
        place_particles(ROD, 0, 0.05, 0.1, seed=1)
