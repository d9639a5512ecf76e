"""Reading LIGGGHTS custom dumps (analysis.crosscheck.liggghts_dump) and running the study's angle code on them.

Fixtures: ``data/liggghts_dump_3clumps.txt``, the first 36 spheres (3 clumps) of a real dump of LIGGGHTS
3.8.0 (run 27, the step the drum starts turning; header count cut to 36); synthetic dumps written here of
clumps at known poses and velocities, and of a bed of known free-surface angle (tests.synthetic.synthetic_bed).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from analysis.crosscheck import liggghts_dump as ld
from analysis.errors import InputError
from analysis.model.angle import free_surface_angle
from analysis.paths import ROOT
from analysis.study.frames import quat_to_matrix, sphere_centres
from tests.synthetic.synthetic_bed import make_bed

DATA = Path(__file__).parent / "data"
TEMPLATE = json.loads((ROOT / "studies" / "acerola_ccd" / "clump_template.json").read_text())
OFFSETS = np.asarray(TEMPLATE["spheres"])[:, :3]
R = TEMPLATE["radius"]
NAMES = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius")


def test_real_dump_excerpt_reads_as_three_rigid_template_clumps():
    d = ld.read_dump(str(DATA / "liggghts_dump_3clumps.txt"))
    assert d.step == 26100 and d.n_atoms == 36
    assert d.box == pytest.approx(np.array([[-0.052, 0.052]] * 3))
    assert np.array_equal(d.columns["id"], np.arange(1, 37))
    assert np.allclose(d.columns["radius"], R, rtol=1e-9)
    c = ld.dump_clumps(d, OFFSETS)
    # LIGGGHTS keeps each body rigid: the template fits its 12 spheres to the dump's 10 digits
    assert c.max_misfit_m < 1e-8
    # every sphere of a multisphere body carries the body's angular velocity
    om = np.column_stack([d.columns[k] for k in ("omegax", "omegay", "omegaz")]).reshape(3, 12, 3)
    assert np.allclose(om, om[:, :1, :])
    assert c.angvel == pytest.approx(om[:, 0, :], abs=1e-4)
    # and the spheres rebuilt from the pose (analysis.study.frames) are the dump's
    back = sphere_centres(c.pos, c.quat, np.repeat(OFFSETS[None], 3, axis=0))
    assert back == pytest.approx(d.xyz(), abs=1e-8)
    assert np.all(np.hypot(c.pos[:, 0], c.pos[:, 2]) < 0.05)


def _random_clumps(n, seed=3):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    pos = rng.uniform(-0.03, 0.03, size=(n, 3))
    v = rng.normal(scale=0.2, size=(n, 3))
    w = rng.normal(scale=20.0, size=(n, 3))
    rot = quat_to_matrix(q)
    arm = np.einsum("nij,mj->nmi", rot, OFFSETS)                       # (n, 12, 3) from the centre of mass
    xyz = (pos[:, None, :] + arm).reshape(-1, 3)
    vel = (v[:, None, :] + np.cross(w[:, None, :], arm)).reshape(-1, 3)
    return q, pos, v, w, xyz, vel


def test_known_poses_and_velocities_come_back_through_a_dump():
    q, pos, v, w, xyz, vel = _random_clumps(5)
    n = len(xyz)
    cols = {"id": np.arange(1, n + 1), "type": np.ones(n), "radius": np.full(n, R),
            **{k: xyz[:, i] for i, k in enumerate("xyz")}, **{f"v{k}": vel[:, i] for i, k in enumerate("xyz")},
            **{f"omega{k}": np.repeat(w[:, i], 12) for i, k in enumerate("xyz")}}
    text = ld.format_dump(1740, [[-0.052, 0.052]] * 3, cols, NAMES)
    # shuffle the atom lines: the reader sorts by id
    head, atoms = text.splitlines()[:9], text.splitlines()[9:]
    atoms = [atoms[i] for i in np.random.default_rng(0).permutation(len(atoms))]
    c = ld.dump_clumps(ld.parse_dump("\n".join(head + atoms) + "\n"), OFFSETS)
    assert c.pos == pytest.approx(pos, abs=1e-9)
    assert c.quat == pytest.approx(q, abs=1e-7)
    assert c.vel == pytest.approx(v, abs=1e-7)
    assert c.angvel == pytest.approx(w, abs=1e-5)


def test_free_surface_angle_on_a_dump_of_a_known_bed():
    bed = make_bed(40.0, fill_fraction=0.35, drum_radius=0.05, axis="y", length=0.1, seed=1)
    n = len(bed.points)
    cols = {"id": np.arange(1, n + 1), "type": np.ones(n), "radius": bed.radii,
            **{k: bed.points[:, i] for i, k in enumerate("xyz")},
            **{k: np.zeros(n) for k in ("vx", "vy", "vz", "omegax", "omegay", "omegaz")}}
    d = ld.parse_dump(ld.format_dump(0, [[-0.052, 0.052]] * 3, cols, NAMES))
    fs = free_surface_angle(d.xyz(), d.columns["radius"], 0.05, axis="y")
    assert fs["angle_deg"] == pytest.approx(40.0, abs=1.0)


def test_bad_dumps_are_input_errors(tmp_path):
    text = (DATA / "liggghts_dump_3clumps.txt").read_text()
    with pytest.raises(InputError, match="cut short"):
        ld.parse_dump("\n".join(text.splitlines()[:-3]) + "\n")
    with pytest.raises(InputError, match="lacks column"):
        ld.parse_dump(text.replace(" vx vy vz", " ax ay az"))
    with pytest.raises(InputError, match="not a LIGGGHTS custom dump"):
        ld.parse_dump("hello\n")
    gap = ld.parse_dump(text.replace("\n36 1 ", "\n37 1 "))
    with pytest.raises(InputError, match="ids are not"):
        ld.dump_clumps(gap, OFFSETS)
    with pytest.raises(InputError, match="whole number"):
        ld.clumps_from_spheres(np.zeros((13, 3)), np.zeros((13, 3)), OFFSETS)
    assert not ld.dump_is_complete(str(tmp_path / "missing.txt"))
    cut = tmp_path / "cut.txt"
    cut.write_text(text[: len(text) // 2])
    assert not ld.dump_is_complete(str(cut))
