"""The driver's per-sample measurement (analysis.crosscheck.runner on analysis.model.run_record, the YADE drum's
own), checked on constructed samples; the phase rules are tested in tests/analysis/model/test_run_stats.py."""
import json
import os
import math

import numpy as np
import pytest

from analysis.crosscheck import liggghts_input as li
from analysis.crosscheck import runner
from analysis.crosscheck.liggghts_dump import Clumps
from analysis.model import run_record
from analysis.paths import ROOT
from analysis.study.definition import load_study

TEMPLATE = json.loads((ROOT / "studies" / "acerola_ccd" / "clump_template.json").read_text())
MASS, R = TEMPLATE["mass"], TEMPLATE["radius"]


@pytest.fixture(scope="module")
def case():
    return li.make_case(load_study(ROOT / "studies" / "acerola_ccd"), 27)


def test_overlap_between_clumps_and_with_the_wall():
    xyz = np.array([[0.0, 0.0, 0.0], [1.9 * R, 0.0, 0.0], [0.0, 0.0, 0.01], [0.0, 0.0, 0.0105]])
    # spheres 0, 1 in different clumps overlap by 0.1 r; 2, 3 (same clump) overlap more but do not count
    clump_of = np.array([0, 1, 2, 2])
    assert run_record.max_overlap_fraction(xyz, R, clump_of, 0.05, 0.1) == pytest.approx(0.1, rel=1e-9)
    wall = np.array([[0.05 - 0.8 * R, 0.0, 0.0]])                            # 0.2 r into the drum wall
    assert run_record.max_overlap_fraction(wall, R, np.array([0]), 0.05, 0.1) == pytest.approx(0.2, rel=1e-9)


def _bed_turning_rigidly(case, omega):
    """Clumps on a ring at 0.04 m below the axis, turning with the drum: v = omega e_y x r."""
    ang = np.linspace(-2.2, -0.9, 12)
    pos = np.column_stack([0.046 * np.cos(ang), np.zeros(12), 0.046 * np.sin(ang)])
    vel = omega * np.column_stack([pos[:, 2], np.zeros(12), -pos[:, 0]])
    quat = np.tile([1.0, 0, 0, 0], (12, 1))
    cl = Clumps(pos=pos, quat=quat, vel=vel, angvel=np.zeros((12, 3)), rms_misfit_m=0.0, max_misfit_m=0.0)
    xyz = (pos[:, None, :] + np.asarray(TEMPLATE["spheres"])[None, :, :3] * 0.1).reshape(-1, 3)
    return cl, xyz


def test_sample_measures_the_wall_layer_turning_with_the_drum(case):
    cl, xyz = _bed_turning_rigidly(case, case.omega)
    s = runner.sample_row(case, xyz, np.full(len(xyz), R), cl, "settle", 1.0, 10)
    row = s.row
    assert s.failures == [] and s.finite
    assert row["wall_rotation_ratio"] == pytest.approx(1.0, rel=1e-9)
    ke = 0.5 * MASS * np.sum(cl.vel ** 2)
    assert row["kinetic_energy"] == pytest.approx(ke)
    assert case.omega == pytest.approx(25 * 2 * math.pi / 60)
    out = Clumps(pos=cl.pos + [0, 0.06, 0], quat=cl.quat, vel=cl.vel, angvel=cl.angvel, rms_misfit_m=0, max_misfit_m=0)
    failures = runner.sample_row(case, xyz, np.full(len(xyz), R), out, "settle", 1.0, 10).failures
    assert any("left the drum" in f for f in failures)
    assert run_record.failure_text(failures, 1.0).endswith(" at t=1.000 s")


def test_slipping_bed_is_flagged_as_the_yade_drum_flags_it(case):
    rows = [{"phase": "measure", "angle_deg": 30.0 + k % 3, "com_angle_deg": 28.0, "wall_rotation_ratio": 0.3}
            for k in range(30)]
    out = run_record.run_summary(rows, [], None, case.settings, 0.5, 0.7, 1.0, True)
    assert any("slips on the wall" in f for f in out["flags"])
    assert out["angle"]["mean_deg"] == pytest.approx(np.mean([30.0 + k % 3 for k in range(30)]))
    assert out["status"] == "inconsistent"
    ok = run_record.run_summary([dict(r, wall_rotation_ratio=0.9) for r in rows], [], None, case.settings, 0.5, 0.7,
                                1.0, True)
    assert ok["flags"] == [] and ok["status"] == "ok"


def test_drum_orientation_follows_the_turning_time(case):
    assert runner.drum_quat(case, 0.5, None) == (1.0, 0.0, 0.0, 0.0)
    w, x, y, z = runner.drum_quat(case, 1.0 + 0.6, 1.0)                    # a quarter turn in 0.6 s at 25 rpm
    assert (w, y) == pytest.approx((math.cos(math.pi / 4), math.sin(math.pi / 4)))


def test_a_blocked_fill_is_kept_aside_and_filled_again_from_a_higher_box(case, tmp_path, monkeypatch):
    """run_point's retry, with a stand-in for the LIGGGHTS point (no LIGGGHTS): the first fill is incomplete."""
    from analysis.study import run_files
    floors = []

    class FakePoint:
        def __init__(self, c, final, exe, nice=19, log=print):
            self.c, self.final = c, final

        def run(self):
            floors.append(self.c.insert_floor)
            os.makedirs(self.final, exist_ok=True)
            failed = self.c.insert_floor < 0.2
            s = {"status": "failed" if failed else "ok", "run": 4, "params": {}, "angle": {}, "dt": 1.0, "steps": 1,
                 "wall_time_s": 1.0, "failure": "619 of 627 ... insertion incomplete or particles lost" if failed else None}
            run_files.write_summary(self.final, s)
            return run_files.read_summary(self.final)

    monkeypatch.setattr(runner, "PointRun", FakePoint)
    s = runner.run_point(case, str(tmp_path), exe="/bin/true", log=lambda *a: None)
    assert floors == [-0.05, 0.25] and s["status"] == "ok"
    assert run_files.read_summary(str(tmp_path / "run27_fill_failed"))["status"] == "failed"


def test_a_points_checkpoint_identity_is_json_with_the_resolved_settings(case, tmp_path):
    """The identity a checkpoint stores (and a resumed point compares) is plain JSON: the case's settings are the
    resolved preset's, copied out of its read-only mapping, so the first checkpoint of a point can be written."""
    ident = runner.PointRun(case, str(tmp_path / "run27"), exe="/bin/true")._identity()
    assert json.loads(json.dumps(ident)) == ident
    assert ident["settings"]["speed_rpm"] == case.speed_rpm and ident["settings"]["n_particles"] == case.n_particles
