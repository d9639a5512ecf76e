"""LIGGGHTS itself on the generated input (skipped when Debian's liggghts is not installed): a fill of 24 study
clumps, one sample, then a turning continuation from the restart; the dumps read back as rigid template clumps
inside the drum."""
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from analysis.crosscheck import liggghts_dump as ld
from analysis.crosscheck import liggghts_input as li
from analysis.crosscheck.runner import LIGGGHTS
from analysis.paths import ROOT
from analysis.study.definition import load_study

pytestmark = pytest.mark.skipif(not os.access(LIGGGHTS, os.X_OK), reason="liggghts not installed (apt-get install liggghts)")


def _liggghts(folder, name):
    # at the tests' own priority: at nice 19 this test waits for every other busy test worker
    subprocess.run([LIGGGHTS, "-in", name, "-log", f"log.{name}", "-screen", os.devnull],
                   cwd=folder, check=True, timeout=600, stdin=subprocess.DEVNULL)


def test_fill_sample_and_turn_with_the_generated_input(tmp_path):
    case = li.make_case(load_study(ROOT / "studies" / "acerola_ccd"), 27)
    case = dataclasses.replace(case, n_particles=24, insert_time=0.1)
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


# the driver runs LIGGGHTS at the tests' priority (nice 0), not a campaign's nice 19
DRIVER = """
import dataclasses, sys
from analysis.crosscheck import liggghts_input as li, runner
from analysis.paths import ROOT
from analysis.study.definition import load_study
case = li.make_case(load_study(ROOT / "studies" / "acerola_ccd"), 27)
short = dict(case.settings, settle_speed=0.05, settle_max_time=0.7, spinup_min_time=0.2, spinup_max_time=0.4,
             steady_window=0.08, measure_min_time=0.12, measure_max_time=0.2)
case = dataclasses.replace(case, n_particles=24, settings=short, insert_time=0.1)
print(runner.run_point(case, sys.argv[1], nice=0)["status"])
"""


def _processes_in(folder):
    out = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                if os.readlink(f"/proc/{p}/cwd") == str(folder):
                    out.append(int(p))
            except OSError:
                pass
    return out


def test_a_point_killed_while_turning_resumes_from_its_restart(tmp_path):
    """A whole (tiny: 24 clumps, short phases) point through the driver, its driver killed (SIGKILL) once a
    turning checkpoint exists; LIGGGHTS dies with it; the same command resumes and finishes the point."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    root = tmp_path / "points"
    work = root / "run27.partial"
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, str(root)], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    dt = li.make_case(load_study(ROOT / "studies" / "acerola_ccd"), 27).dt
    deadline = time.time() + 500
    ck = None
    while time.time() < deadline and proc.poll() is None:
        try:
            ck = json.loads((work / "checkpoint.json").read_text())
            # a checkpoint taken while the drum turns (not the one it started turning from)
            if ck["t_spin"] is not None and ck["restart_step"] * dt > ck["t_spin"] + 1e-9:
                break
        except (OSError, ValueError, KeyError, IndexError):
            pass
        time.sleep(0.2)
    assert proc.poll() is None, proc.stdout.read().decode()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(3)
    assert _processes_in(work) == []                  # no LIGGGHTS left running on its own
    assert not (root / "run27").exists()              # nothing looks finished
    r = subprocess.run([sys.executable, "-c", DRIVER, str(root)], env=env, cwd=ROOT, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "resumed from restart/seg01/r." in r.stdout
    s = json.loads((root / "run27" / "summary.json").read_text())
    assert s["nice"] == 0
    assert s["resumed_from"] and s["resumed_from"][0]["step"] == ck["restart_step"]
    ts = np.loadtxt(root / "run27" / "timeseries.csv", delimiter=",", skiprows=1, usecols=0)
    assert np.all(np.diff(ts) > 0.03) and np.allclose(np.diff(ts), 0.04, atol=1e-3)   # no sample twice, none lost
    assert not work.exists() and (root / "run27" / "frames.npz").exists()
    # the interrupted turning segment keeps its input and log; the resumed one has the next number
    assert [g["input"] for g in s["segments"]][-1] == "in.seg02"
    assert (root / "run27" / "in.seg01").exists() and (root / "run27" / "log.seg01").exists()


# LIGGGHTS behind a wrapper whose SIGTERM takes effect late: the process writes one more dump after the driver
# has told it to stop (as a process behind on a loaded machine does), and the wrapper notes that dump's name
LATE_STOP = """#!/usr/bin/python3
import glob, os, signal, subprocess, sys, time
child = subprocess.Popen(["%s"] + sys.argv[1:], stdin=subprocess.DEVNULL)
stop = []
signal.signal(signal.SIGTERM, lambda sig, frame: stop.append(set(glob.glob("dumps/**/d.*.txt", recursive=True))))
while child.poll() is None and not stop:
    time.sleep(0.01)
if stop:
    deadline = time.time() + 30
    while child.poll() is None and time.time() < deadline:
        new = set(glob.glob("dumps/**/d.*.txt", recursive=True)) - stop[0]
        if new:
            time.sleep(0.5)                       # that dump written whole
            with open(os.environ["LATE_LOG"], "a") as f:
                f.write(" ".join(sorted(new)) + "\\n")
            break
        time.sleep(0.01)
    child.terminate()
    child.wait()
    sys.exit(143)
sys.exit(child.returncode)
"""


def test_a_dump_written_after_its_process_was_told_to_stop_is_not_taken_as_the_next_segments(tmp_path):
    """The settle segment is stopped once its last sample is read; a dump it writes after that (a later step,
    the drum at rest) must not become a sample of the turning segment, which starts again from the settle
    end's restart: the timeseries stays whole, each turning sample from the turning process."""
    wrapper = tmp_path / "liggghts_late_stop"
    wrapper.write_text(LATE_STOP % LIGGGHTS)
    wrapper.chmod(0o755)
    late_log = tmp_path / "late.txt"
    env = dict(os.environ, PYTHONPATH=str(ROOT), LATE_LOG=str(late_log))
    # a long settle segment (its rule still ends it at about 0.3 s): LIGGGHTS is still running when it is told
    # to stop, however far behind it the driver is on a loaded machine
    driver = DRIVER.replace("nice=0)", f"nice=0, exe={str(wrapper)!r})").replace("settle_max_time=0.7",
                                                                                 "settle_max_time=6.0")
    assert driver.count("settle_max_time=6.0") == 1 and str(wrapper) in driver
    root = tmp_path / "points"
    r = subprocess.run([sys.executable, "-c", driver, str(root)], env=env, cwd=ROOT, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    late = late_log.read_text().split()
    assert late, "the wrapper saw no dump after a stop: the test did not test anything"
    s = json.loads((root / "run27" / "summary.json").read_text())
    assert s["failure"] is None and len(s["segments"]) == 2         # the tiny bed is too short to be "ok"
    ts = np.loadtxt(root / "run27" / "timeseries.csv", delimiter=",", skiprows=1, usecols=0)
    assert np.allclose(np.diff(ts), 0.04, atol=1e-3)                    # no sample lost, none twice
