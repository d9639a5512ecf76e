"""LIGGGHTS itself on the generated input (skipped when Debian's liggghts is not installed): a fill of 24 study
clumps, one sample, then a turning continuation from the restart; the dumps read back as rigid template clumps
inside the drum."""
import dataclasses
import os
import subprocess

import numpy as np
import pytest

from analysis.crosscheck import liggghts_dump as ld
from analysis.crosscheck import liggghts_input as li
from analysis.crosscheck.runner import LIGGGHTS
from analysis.paths import ROOT
from analysis.study.definition import load_study

pytestmark = pytest.mark.skipif(not os.access(LIGGGHTS, os.X_OK), reason="liggghts not installed (apt-get install liggghts)")


def _liggghts(folder, name):
    subprocess.run(["nice", "-n", "19", LIGGGHTS, "-in", name, "-log", f"log.{name}", "-screen", os.devnull],
                   cwd=folder, check=True, timeout=600, stdin=subprocess.DEVNULL)


def test_fill_sample_and_turn_with_the_generated_input(tmp_path):
    case = li.make_case(load_study(ROOT / "studies" / "acerola_ccd"), 27)
    case = dataclasses.replace(case, n_particles=24)
    for name, text in li.case_files(case).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "dumps").mkdir()
    (tmp_path / "restart").mkdir()
    ns = case.sample_steps
    (tmp_path / "in.fill").write_text(li.segment_input(case, restart_in=None, rotate=False, max_steps=ns,
                                                       restart_every=ns))
    _liggghts(tmp_path, "in.fill")
    first, second = case.insert_steps, case.insert_steps + ns
    assert sorted(os.listdir(tmp_path / "dumps")) == [f"d.{first}.txt", f"d.{second}.txt"]
    offsets = np.asarray([s[:3] for s in case.spheres])
    d = ld.read_dump(str(tmp_path / "dumps" / f"d.{second}.txt"))
    assert d.n_atoms == 24 * 12
    c = ld.dump_clumps(d, offsets)
    assert c.max_misfit_m < 1e-8
    assert np.all(np.hypot(c.pos[:, 0], c.pos[:, 2]) < 0.05) and np.all(np.abs(c.pos[:, 1]) < 0.05)
    # the turning continuation from the restart of that sample
    (tmp_path / "in.turn").write_text(li.segment_input(case, restart_in=f"restart/r.{second}.bin", rotate=True,
                                                       max_steps=ns, restart_every=5 * ns))
    _liggghts(tmp_path, "in.turn")
    d2 = ld.read_dump(str(tmp_path / "dumps" / f"d.{second + ns}.txt"))
    c2 = ld.dump_clumps(d2, offsets)
    assert d2.n_atoms == 24 * 12 and c2.max_misfit_m < 1e-8
    # the settled clumps lying on the wall are carried along by it: about +y, like the drum (omega > 0)
    low = c2.pos[:, 2] < -0.035
    w = (c2.vel[low, 0] * c2.pos[low, 2] - c2.vel[low, 2] * c2.pos[low, 0]) / np.hypot(c2.pos[low, 0], c2.pos[low, 2]) ** 2
    assert low.any() and np.mean(w) > 0
