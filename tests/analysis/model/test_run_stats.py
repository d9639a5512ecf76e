"""analysis.model.run_stats: a run's flags, status and angle statistics from hand-made samples (no YADE)."""
import math

import numpy as np
import pytest

from analysis.model import run_stats


def rows(angles, wall=1.0, phase="measure", com=None):
    com = angles if com is None else com
    return [{"phase": phase, "angle_deg": a, "com_angle_deg": c, "wall_rotation_ratio": wall}
            for a, c in zip(angles, com)]


def test_statistics_are_of_the_measuring_phase_magnitudes():
    """Signed angles -50, -52, -54 deg (the surface rises the other way) -> 52 +- 2 (ddof 1), SE 2/sqrt(3);
    spin-up samples do not count."""
    r = rows([10.0, 20.0], phase="spinup") + rows([-50.0, -52.0, -54.0], com=[-40.0, -41.0, -42.0])
    angle, com = run_stats.angle_statistics(r)
    assert angle["mean_deg"] == pytest.approx(52.0) and angle["std_deg"] == pytest.approx(2.0)
    assert angle["se_deg"] == pytest.approx(2.0 / math.sqrt(3)) and angle["n_samples"] == 3
    assert com["mean_deg"] == pytest.approx(41.0) and com["std_deg"] == pytest.approx(1.0)


def test_unreadable_samples_are_left_out_and_flagged_past_20_percent():
    r = rows([50.0, np.nan, 52.0, 54.0, 56.0])                  # 1 of 5 unreadable: 80 %, not flagged
    assert run_stats.angle_statistics(r)[0]["n_samples"] == 4
    assert run_stats.run_flags(r, [], 0.5) == []
    r2 = rows([50.0, np.nan, np.nan, 54.0, 56.0])              # 60 % readable
    assert run_stats.run_flags(r2, [], 0.5) == ["free surface unreadable in more than 20 % of samples"]


def test_a_slipping_bed_is_flagged_inconsistent_and_a_failure_wins():
    r = rows([50.0, 51.0], wall=0.12)
    flags = run_stats.run_flags(r, ["bed not settled at t=2.00 s"], slip_ratio=0.5)
    assert flags == ["bed not settled at t=2.00 s", "bed slips on the wall: wall-layer rotation 0.12 of the drum's"]
    assert run_stats.run_status(None, flags) == "inconsistent"
    assert run_stats.run_status("overlap 0.30 r exceeds 0.25 r at t=1.000 s", flags) == "failed"
    assert run_stats.run_status(None, []) == "ok"


def test_no_measuring_phase_gives_no_angle_and_no_new_flag():
    r = rows([40.0], phase="spinup")
    angle, com = run_stats.angle_statistics(r)
    assert angle["mean_deg"] is None and angle["se_deg"] is None and com["mean_deg"] is None
    assert math.isnan(run_stats.wall_rotation_ratio(r)) and run_stats.run_flags(r, ["x"], 0.5) == ["x"]
