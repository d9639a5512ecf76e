"""One drum run in YADE, launched as yade-batch launches it (YADE_BATCH=table:line), on a tiny preset.

Checks the run's outputs and their consistency: finished folder (no .partial), a valid checksummed
summary, the time series and snapshot it describes, and the cross-section picture the report draws from it.
"""
import csv
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from analysis.study import frames as fr
from analysis.study import run_files
from analysis.paths import ROOT

TINY = """
[presets.tinyrun]
n_particles = 20
drum_diameter = 0.05
drum_length = 0.025
drum_segments = 24
sample_interval = 0.02
settle_min_time = 0.04
settle_max_time = 0.15
spinup_min_time = 0.1
spinup_max_time = 0.2
steady_window = 0.06
steady_tol_deg = 5.0
measure_min_time = 0.1
measure_max_time = 0.14
target_se_deg = 2.0
"""
MULTI_ROUND_FILL = TINY.replace("[presets.tinyrun]", "[presets.tinyfill]") + "fill_max_failures = 20\n"
OBJECT_ROLLING = TINY.replace("[presets.tinyrun]", "[presets.tinyobject]") + 'rolling_model = "object"\n'
# the corrected model's engine (preset paper_eq7): torques every step, demand every 10 steps
RESUME = OBJECT_ROLLING.replace("[presets.tinyobject]", "[presets.tinyresume]") + \
    "object_rolling_hold = 1\nobject_rolling_demand = 10\n"
# the JKR cohesion engine (yade_scripts/jkr_cohesion.py) in place of YADE's DMT-like adhesion
# (phases cut to the least that still measures: the engine costs about 4x a step)
JKR = (TINY.replace("[presets.tinyrun]", "[presets.tinyjkr]").replace("settle_min_time = 0.04", "settle_min_time = 0.02")
       .replace("settle_max_time = 0.15", "settle_max_time = 0.05").replace("spinup_min_time = 0.1", "spinup_min_time = 0.04")
       .replace("spinup_max_time = 0.2", "spinup_max_time = 0.06").replace("measure_min_time = 0.1", "measure_min_time = 0.06")
       .replace("measure_max_time = 0.14", "measure_max_time = 0.06") + 'cohesion_model = "jkr"\n')
# the normal damping kept out of the Coulomb cap (yade_scripts/normal_damping.py), phases cut as for JKR
CAPEL = JKR.replace("[presets.tinyjkr]", "[presets.tinycapel]").replace('cohesion_model = "jkr"', 'cap_normal_force = "elastic"')
# the tangential damping at every step with the cap on elastic plus damping (yade_scripts/capped_damping.py)
LAMMPS = CAPEL.replace("[presets.tinycapel]", "[presets.tinylammps]").replace('cap_normal_force = "elastic"',
                                                                          'tangential_damping = "capped"')
DAMAGED = TINY.replace("[presets.tinyrun]", "[presets.tinydamaged]")
WINDOW = TINY.replace("[presets.tinyrun]", "[presets.tinywindow]")
QUEUED = TINY.replace("[presets.tinyrun]", "[presets.tinyqueued]")


def _queue(study, preset: str) -> str:
    """What a campaign does before its jobs start: resolve ``preset`` once, write runs/<preset>/preset.json;
    the digest the job-table line carries."""
    from analysis.runs.request import build_request, start_campaign
    req = build_request(str(study), preset)
    start_campaign(req)
    return req.preset.digest


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("drumrun")
    study = base / "study"
    shutil.copytree(os.path.join(ROOT, "studies", "acerola_ccd"), study,
                    ignore=shutil.ignore_patterns("runs", "results", "report"))
    with open(study / "study.toml", "a") as f:
        f.write(TINY + MULTI_ROUND_FILL + OBJECT_ROLLING + RESUME + JKR + CAPEL + LAMMPS + DAMAGED + WINDOW + QUEUED)
    table = base / "jobs.table"
    table.write_text(
        "description run shear_modulus restitution static_friction rolling_friction interface_energy poisson_ratio preset preset_digest study\n"
        f"run27 27 6000000.0 0.5 0.5 0.125 0.06 0.25 'tinyrun' '{_queue(study, 'tinyrun')}' '{study}'\n")
    env = dict(os.environ, YADE_BATCH=f"{table}:2", PYTHONPATH=ROOT)
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "yade_scripts", "yade_job.py"), "--threads=1",
                           "-x", os.path.join(ROOT, "yade_scripts", "drum.py")],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    return proc, study / "runs" / "tinyrun" / "run27"


def test_run_finishes_with_a_valid_summary(tiny_run):
    proc, folder = tiny_run
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert folder.is_dir() and not (folder.parent / "run27.partial").exists()
    s = run_files.read_summary(str(folder))
    assert s is not None and s["status"] in ("ok", "inconsistent") and s["failure"] is None
    assert s["n_particles"] == 20 and s["n_spheres"] == 240
    assert s["params"]["shear_modulus"] == 6e6 and s["preset"] == "tinyrun"
    # time step: 20 % of the Rayleigh time of the member sphere, from the material (closed form)
    tpl = json.load(open(folder.parents[2] / "clump_template.json"))
    r = min(sp[3] for sp in tpl["spheres"])
    t_r = np.pi * r * np.sqrt(1344.85 / 6e6) / (0.1631 * 0.25 + 0.8766)
    assert s["dt"] == pytest.approx(0.2 * t_r, rel=1e-9)
    assert 0 < s["angle"]["mean_deg"] < 90 and s["angle"]["n_samples"] >= 3
    # where the wall time went: parts are positive, add up to no more than the run's wall time, and the
    # script's sampling is a share of the stepping phases (engines + sampling)
    w = s["wall_split"]
    assert w["covers"] == "the whole run" and min(w["build_s"], w["engines_s"], w["sampling_s"]) > 0
    assert w["build_s"] + w["engines_s"] + w["sampling_s"] + w["checkpoint_s"] <= s["wall_time_s"] + 1e-6
    assert w["sampling_share"] == pytest.approx(w["sampling_s"] / (w["engines_s"] + w["sampling_s"]))


def test_timeseries_snapshot_and_picture_match_the_summary(tiny_run):
    _, folder = tiny_run
    s = run_files.read_summary(str(folder))
    rows = list(csv.DictReader(open(folder / "timeseries.csv")))
    phases = [r["phase"] for r in rows]
    assert phases[0] == "settle" and phases[-1] == "measure"
    assert phases == sorted(phases, key=["settle", "spinup", "measure"].index)
    meas = [abs(float(r["angle_deg"])) for r in rows if r["phase"] == "measure" and r["angle_deg"]]
    assert len(meas) == s["angle"]["n_samples"]
    assert np.mean(meas) == pytest.approx(s["angle"]["mean_deg"], rel=1e-5)
    # the drum turned: the wall layer moved with the wall while rotating
    ratios = [float(r["wall_rotation_ratio"]) for r in rows if r["phase"] != "settle"]
    assert np.median(ratios) > 0.5
    pts, rad = run_files.read_snapshot(str(folder / "snapshot.csv.gz"))
    assert len(pts) == 240
    assert np.all(np.hypot(pts[:, 0], pts[:, 2]) + rad <= 0.025 * 1.01)      # inside the drum
    assert not (folder / "cross_section.png").exists()         # derived: drawn outside YADE, by the report
    from analysis.report.runs_figures import cross_section_png
    assert cross_section_png(folder).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_frames_rebuild_the_snapshot_and_follow_the_samples(tiny_run):
    """frames.npz: one frame per sample (same iterations as timeseries.csv), checksummed in the summary; the
    last frame's clump poses rebuild the snapshot's sphere centres (written from YADE's own member
    positions) to 1e-6 m, and the member offsets are the clump template's spheres up to a rigid motion."""
    _, folder = tiny_run
    s = run_files.read_summary(str(folder))
    assert "frames.npz" in s["files"] and s["frames"]["n_frames"] > 0
    # the run records its measuring phase's flow (analysis.model.flow_field) in its summary
    assert s["flow"]["n_frames"] == s["angle"]["n_samples"] and 0 < s["flow"]["wall_rotation_ratio"] < 1.5
    assert s["flow"]["flowing_layer_status"] in ("layer", "none", "no_sign_change", "empty")
    f = fr.read_frames(str(folder))
    rows = list(csv.DictReader(open(folder / "timeseries.csv")))
    assert [int(r["iter"]) for r in rows] == list(f.iter)
    assert [r["phase"] for r in rows] == [fr.PHASES[k] for k in f.phase]
    assert f.pos.shape == (len(rows), 20, 3) and f.member_offsets.shape == (20, 12, 3)
    pts, rad = run_files.read_snapshot(str(folder / "snapshot.csv.gz"))
    rebuilt, radii = fr.frame_spheres(f, f.n_frames - 1)
    assert np.abs(rebuilt - pts).max() < 1e-6
    assert radii == pytest.approx(rad, rel=1e-6)
    tpl = json.load(open(folder.parents[2] / "clump_template.json"))
    def pair_distances(c):
        return np.sort(np.linalg.norm(c[:, None, :] - c[None, :, :], axis=2).ravel())
    # YADE's clump frame sits at the members' volume centroid (overlaps counted twice), not the template's
    # union centre of mass, so the offsets are the template up to a rotation and a shift: same pair distances
    want = pair_distances(np.asarray(tpl["spheres"])[:, :3])
    for offsets in f.member_offsets:
        assert pair_distances(offsets) == pytest.approx(want, abs=1e-9)
    # the drum's orientation turns at 25 rpm between two measuring frames
    k0, k1 = f.in_phase("measure")[:2]
    rel = fr.quat_to_matrix(f.drum_quat[k1]) @ fr.quat_to_matrix(f.drum_quat[k0]).T
    turned = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1, 1))
    assert turned / (f.time[k1] - f.time[k0]) == pytest.approx(25.0 * 2 * np.pi / 60, rel=1e-3)


def test_a_finished_run_is_not_recomputed(tiny_run):
    proc, folder = tiny_run
    before = (folder / "summary.json").read_bytes()
    table = folder.parents[3] / "jobs.table"
    env = dict(os.environ, YADE_BATCH=f"{table}:2", PYTHONPATH=ROOT)
    again = subprocess.run([sys.executable, os.path.join(ROOT, "yade_scripts", "yade_job.py"), "-x",
                            os.path.join(ROOT, "yade_scripts", "drum.py")],
                           env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "already complete" in again.stdout
    assert (folder / "summary.json").read_bytes() == before


def _centre_command(study, preset: str, columns: dict | None = None, **env_extra) -> tuple[list[str], dict]:
    """Command and environment of run 27 (centre point) of ``preset``, as yade-batch would start it;
    ``columns``: more job-table columns (name -> cell; default preset_digest: the one :func:`_queue` writes)."""
    table = study.parent / f"{preset}.table"
    extra = {"preset_digest": f"'{_queue(study, preset)}'"} if "preset_digest" not in (columns or {}) else {}
    extra.update(columns or {})
    table.write_text(
        "description run shear_modulus restitution static_friction rolling_friction interface_energy poisson_ratio preset study"
        + "".join(f" {k}" for k in extra) + "\n"
        f"run27 27 6000000.0 0.5 0.5 0.125 0.06 0.25 '{preset}' '{study}'" + "".join(f" {v}" for v in extra.values())
        + "\n")
    env = dict(os.environ, YADE_BATCH=f"{table}:2", PYTHONPATH=ROOT, **env_extra)
    return [sys.executable, os.path.join(ROOT, "yade_scripts", "yade_job.py"), "-x",
            os.path.join(ROOT, "yade_scripts", "drum.py")], env


def _centre_run(study, preset: str, columns: dict | None = None, **env_extra) -> subprocess.CompletedProcess:
    """Run 27 (centre point) of ``preset`` through the launcher, to the end."""
    cmd, env = _centre_command(study, preset, columns, **env_extra)
    return subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)


def _finished_centre_run(study, preset: str, columns: dict | None = None) -> tuple[str, dict]:
    """Run 27 of ``preset`` to the end (_centre_run), which must succeed: its stdout and its summary."""
    proc = _centre_run(study, preset, columns)
    assert proc.returncode == 0, proc.stdout[-1500:] + proc.stderr[-1500:]
    s = run_files.read_summary(str(study / "runs" / preset / "run27"))
    assert s is not None and s["failure"] is None
    return proc.stdout, s


def test_fill_in_several_rounds_places_every_particle(tiny_run):
    """A round of random addition stops after fill_max_failures rejections; the rest is added above the
    settled bed in later rounds (the path a full 627-particle drum takes)."""
    _, folder = tiny_run
    study = folder.parents[2]
    out, s = _finished_centre_run(study, "tinyfill")
    rounds = [ln for ln in out.splitlines() if ln.startswith("drum: fill round")]
    assert len(rounds) >= 2 and rounds[-1].split(":")[2].strip().startswith("20/20"), rounds
    assert s["n_particles"] == 20


def test_object_rolling_model_runs_and_is_recorded(tiny_run):
    """rolling_model = 'object' (Eq. 7 on each particle's own rotation, a PyRunner every step) runs a whole
    drum run; the summary records the model and the torques act (the particles' spin is damped: checked in
    tests/physics/test_object_rolling.py against closed forms)."""
    _, folder = tiny_run
    study = folder.parents[2]
    out, s = _finished_centre_run(study, "tinyobject")
    assert "rolling model 'object'" in out and s["preset_settings"]["rolling_model"] == "object"
    assert s["angle"]["mean_deg"] is not None
    # the engine's record of its cap: every step an update, applied <= demanded, the share capped a fraction
    rec = s["object_rolling"]["measure"]
    calls = sum(t["calls"] for t in s["object_rolling"].values())
    assert abs(calls - s["steps"] / s["preset_settings"]["object_rolling_hold"]) <= 2
    assert 0 < rec["applied_Nm"] <= rec["demanded_Nm"] and 0 <= rec["share_capped"] <= 1
    assert rec["applied_over_demanded"] == pytest.approx(rec["applied_Nm"] / rec["demanded_Nm"])


def test_jkr_cohesion_model_runs_and_is_recorded(tiny_run):
    """cohesion_model = 'jkr' runs a whole drum run with the JKR engine every step (single contacts against
    JKR's closed forms: tests/physics/test_jkr_contact.py): the summary names the model, its work of adhesion
    (Eq. 12's convention: w = gamma of the run), and the engine's counts show it carried the contacts; the
    plain preset's summary says 'mindlin'."""
    _, folder = tiny_run
    study = folder.parents[2]
    out, s = _finished_centre_run(study, "tinyjkr")
    assert "cohesion model 'jkr'" in out and s["angle"]["mean_deg"] is not None
    c = s["cohesion"]
    assert c["model"] == "jkr" and c["w"] == s["params"]["interface_energy"] == 0.06 and c["hysteresis"] is True
    n = c["engine_counts"]
    assert abs(n["calls"] - s["steps"]) <= 2                  # every step, fill included
    assert n["contacts"] > n["calls"] and n["bonded"] >= n["contacts"] and n["necks"] > 0
    assert run_files.read_summary(str(folder))["cohesion"] == {"model": "mindlin"}


@pytest.mark.parametrize("preset,key,value,record,counted,energies", [
    ("tinycapel", "cap_normal_force", "elastic", "normal_damping", "clipped", ("dissipated_J",)),
    ("tinylammps", "tangential_damping", "capped", "capped_damping", "sliding", ("dissipated_J", "friction_J"))])
def test_a_damping_engine_runs_and_is_recorded(tiny_run, preset, key, value, record, counted, energies):
    """A preset's damping engine (cap_normal_force = 'elastic': the normal-damping engine; tangential_damping =
    'capped': the capped-damping engine) runs a whole drum run (clumps, facets, adhesion) every step (single
    contacts against the integrator: tests/physics/test_oblique_impact.py): its counts show it walked the contacts,
    some of them clipped or at the cap, and dissipated energy; the plain preset's summary has no such record."""
    _, folder = tiny_run
    study = folder.parents[2]
    _, s = _finished_centre_run(study, preset)
    assert s["angle"]["mean_deg"] is not None and s["preset_settings"][key] == value
    n = s[record]
    assert abs(n["calls"] - s["steps"]) <= 2                  # every step, fill included
    assert n["contacts"] > n["calls"] and 0 < n[counted] < n["contacts"]
    assert all(n[k] > 0 for k in energies), n
    assert record not in run_files.read_summary(str(folder))


def test_a_measure_time_column_sets_the_measuring_window(tiny_run):
    """A job-table column measure_time (what make confirm MEASURE=s writes) makes the measuring phase last
    that long, past the preset's measure_max_time (0.14 s here) and whatever its SE; the summary records the
    window it used."""
    _, folder = tiny_run
    study = folder.parents[2]
    _, s = _finished_centre_run(study, "tinywindow", {"measure_time": "0.3"})
    assert s["preset_settings"]["measure_min_time"] == s["preset_settings"]["measure_max_time"] == 0.3
    with open(study / "runs" / "tinywindow" / "run27" / "timeseries.csv") as f:
        t = [float(r["time"]) for r in csv.DictReader(f) if r["phase"] == "measure"]
    interval = s["preset_settings"]["sample_interval"]
    assert 0.3 - interval - 1e-9 <= t[-1] - t[0] <= 0.3 + 1e-9, (t[0], t[-1])
    assert s["angle"]["n_samples"] == len(t) >= 14


def _kill_at_checkpoint(study, preset: str, phase: str, min_phase_time: float) -> dict:
    """Start run 27 of ``preset`` with a checkpoint after every sample, SIGKILL it once a checkpoint in
    ``phase`` is ``min_phase_time`` s into that phase; the last checkpoint state written before the kill."""
    import signal
    import time
    work = study / "runs" / preset / "run27.partial"
    cmd, env = _centre_command(study, preset, DRUM_CHECKPOINT_S="0")
    first = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    seen, deadline = False, time.time() + 400
    try:
        while time.time() < deadline and first.poll() is None:
            try:
                st = json.load(open(work / "checkpoint.json"))
            except (OSError, ValueError):
                st = None
            if st and st["phase"] == phase and st["time"] - (st["phase_t0"] or 0) >= min_phase_time:
                seen = True
                break
            time.sleep(0.2)
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
    assert seen, f"the run never checkpointed in {phase}"
    assert not (work.parent / "run27").exists()
    return json.load(open(work / "checkpoint.json"))


def test_a_killed_run_resumes_from_its_last_checkpoint(tiny_run):
    """SIGKILL during spin-up (a checkpoint after every sample: DRUM_CHECKPOINT_S=0), then the same job again:
    it loads the last checkpoint instead of starting over, keeps the samples before it, and finishes a valid
    run that says where it resumed; no checkpoint file is left in the published folder. Object rolling as the
    corrected model applies it (hold 1, demand 10; the engine made again from the settings and bound to the loaded
    scene, no command string executed) is the model used."""
    _, folder = tiny_run
    study = folder.parents[2]
    state = _kill_at_checkpoint(study, "tinyresume", "spinup", 0.03)
    stdout, s = _finished_centre_run(study, "tinyresume")
    assert f"resumed from {state['scene']}" in stdout and "fill round" not in stdout
    out = study / "runs" / "tinyresume" / "run27"
    assert s["angle"]["mean_deg"] is not None
    assert [r["iter"] for r in s["resumed_from"]] == [state["iter"]] and s["resumed_from"][0]["phase"] == "spinup"
    assert s["steps"] > state["iter"] and s["wall_time_s"] > state["wall_s"]
    # the wall split goes on from the checkpoint's (it does not restart at the resume)
    assert s["wall_split"]["covers"] == "the whole run"
    assert s["wall_split"]["engines_s"] > state["wall_split"]["engines_s"] > 0
    assert s["wall_split"]["build_s"] == pytest.approx(state["wall_split"]["build_s"])
    rows = list(csv.DictReader(open(out / "timeseries.csv")))
    iters = [int(r["iter"]) for r in rows]
    assert iters == sorted(set(iters)), "samples repeated or out of order after the resume"
    kept = [int(r["iter"]) for r in state["rows"]]
    assert iters[:len(kept)] == kept and iters[len(kept)] > state["iter"]
    assert not [f for f in os.listdir(out) if f.startswith("checkpoint")]
    # the engine ran every step, before and after the resume (its totals are carried by the checkpoint)
    assert abs(sum(t["calls"] for t in s["object_rolling"].values()) - s["steps"]) <= 3
    # frames: those after the checkpoint were dropped with the samples, so the two still agree
    assert list(fr.read_frames(str(out)).iter) == iters and not (out / fr.FRAME_DIR).exists()


def test_a_damaged_checkpoint_scene_makes_the_run_start_over(tiny_run):
    """A checkpoint whose scene file is damaged (a disk filled up, a copy cut short) is not loaded half: the
    run says so, starts over from the fill and finishes valid, with no resume recorded."""
    _, folder = tiny_run
    study = folder.parents[2]
    state = _kill_at_checkpoint(study, "tinydamaged", "settle", 0.0)
    scene = study / "runs" / "tinydamaged" / "run27.partial" / state["scene"]
    scene.write_bytes(scene.read_bytes()[:200])
    out, s = _finished_centre_run(study, "tinydamaged")
    assert "cannot load" in out and "starting over" in out and "fill round 0" in out and s["resumed_from"] == []


def test_a_checkpoint_of_other_settings_is_not_resumed(tiny_run):
    """A checkpoint whose parameters do not match the job's (an edited table or preset) is ignored: the run
    starts over from the fill."""
    _, folder = tiny_run
    study = folder.parents[2]
    work = study / "runs" / "tinyrun" / "run28.partial"
    work.mkdir(parents=True)
    (work / "checkpoint-100.yade.bin.gz").write_bytes(b"not a scene")
    ident = {"params": {"shear_modulus": 1.0}, "run": 28, "preset": "tinyrun"}
    (work / "checkpoint.json").write_text(json.dumps({"identity": ident, "scene": "checkpoint-100.yade.bin.gz",
                                                      "iter": 100}))
    table = study.parent / "run28.table"
    table.write_text(
        "description run shear_modulus restitution static_friction rolling_friction interface_energy poisson_ratio preset preset_digest study\n"
        f"run28 28 6000000.0 0.5 0.5 0.125 0.06 0.25 'tinyrun' '{_queue(study, 'tinyrun')}' '{study}'\n")
    env = dict(os.environ, YADE_BATCH=f"{table}:2", PYTHONPATH=ROOT)
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "yade_scripts", "yade_job.py"), "-x",
                           os.path.join(ROOT, "yade_scripts", "drum.py")],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-1500:] + proc.stderr[-1500:]
    assert "other parameters or preset settings; starting over" in proc.stdout and "fill round 0" in proc.stdout
    s = run_files.read_summary(str(work.parent / "run28"))
    assert s is not None and s["resumed_from"] == [] and s["failure"] is None


def test_inspect_reads_the_runs_frames_and_refuses_a_run_without(tiny_run, tmp_path):
    """analysis inspect on the tiny run: flow figure, GIF (one picture per frame) and inspect.json whose
    line-fit mean is the summary's angle; a run folder without frames.npz gives one line and exit 2."""
    _, folder = tiny_run
    out = tmp_path / "inspect"
    env = dict(os.environ, PYTHONPATH=ROOT)
    proc = subprocess.run([sys.executable, "-m", "analysis", "inspect", "--run", str(folder), "--out", str(out)],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = json.load(open(out / "inspect.json"))
    s = run_files.read_summary(str(folder))
    assert res["estimators"]["free_surface"]["mean_deg"] == pytest.approx(s["angle"]["mean_deg"], rel=1e-4)
    assert res["estimators"]["free_surface"]["n_valid"] == s["angle"]["n_samples"]
    assert (out / "flow.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    assert Image.open(out / "animation.gif").n_frames == len(fr.read_frames(str(folder)).in_phase("measure"))
    bare = tmp_path / "bare"
    shutil.copytree(folder, bare)
    (bare / "frames.npz").unlink()
    proc = subprocess.run([sys.executable, "-m", "analysis", "inspect", "--run", str(bare), "--out", str(tmp_path / "o2")],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "frames" in proc.stderr, proc.stderr


VTK_READER = """
import sys, numpy as np
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
from vtkmodules.util.numpy_support import vtk_to_numpy
out = {}
for i, (path, arrays) in enumerate(zip(sys.argv[2::2], sys.argv[3::2])):
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    out[f"{i}:points"] = vtk_to_numpy(g.GetPoints().GetData())
    for a in filter(None, arrays.split(",")):
        out[f"{i}:{a}"] = vtk_to_numpy(g.GetPointData().GetArray(a))
np.savez(sys.argv[1], **out)
"""


def _read_vtk(tmp_path, *files_and_arrays) -> dict:
    """Points and point arrays of VTK XML files, read by python3-vtk9 in a process of its own: on some machines
    (AMD EPYC, Debian 12) vtkmodules crashes (SIGSEGV in vtkIdTypeArray()) in a process that imported YADE, as
    this pytest process has when the physics tests ran first."""
    dump = tmp_path / "vtk_arrays.npz"
    args = [str(v) for fa in files_and_arrays for v in fa]
    proc = subprocess.run([sys.executable, "-c", VTK_READER, str(dump), *args], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-1500:]
    with np.load(dump) as z:
        return {k: z[k] for k in z.files}


def test_replay_to_paraview_files_read_back_with_vtk(tiny_run, tmp_path):
    """yade_scripts/replay_vtk.py: YADE's VTKRecorder files of the measuring frames, read back with Debian's
    python3-vtk9: one sphere per member with the frame's centres (to float precision), clump ids, velocities;
    the facets turned with the drum; .pvd collections whose times are the frames' times."""
    pytest.importorskip("vtkmodules")
    _, folder = tiny_run
    out = tmp_path / "vtk"
    env = dict(os.environ, PYTHONPATH=ROOT)
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "yade_scripts", "yade_job.py"), "-x",
                           os.path.join(ROOT, "yade_scripts", "replay_vtk.py"), str(folder), str(out)],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-1500:] + proc.stderr[-1500:]
    f = fr.read_frames(str(folder))
    meas = f.in_phase("measure")
    import xml.etree.ElementTree as ET
    sets = ET.parse(out / "run-spheres.pvd").getroot().findall(".//DataSet")
    assert len(sets) == len(meas)
    assert [float(d.get("timestep")) for d in sets] == pytest.approx(list(f.time[meas]), rel=1e-5)
    k = len(meas) // 2
    facet_file = out / ET.parse(out / "run-facets.pvd").getroot().findall(".//DataSet")[k].get("file")
    got = _read_vtk(tmp_path, (out / sets[k].get("file"), "radii,clumpId,linVelVec"), (facet_file, ""))
    pts = got["0:points"]
    want, radii = fr.frame_spheres(f, int(meas[k]))
    assert pts.shape == want.shape and np.abs(pts - want).max() < 1e-6
    assert got["0:radii"] == pytest.approx(radii, rel=1e-6)
    ids = got["0:clumpId"]
    assert len(set(ids.tolist())) == f.pos.shape[1]
    v = got["0:linVelVec"]
    assert np.abs(v.mean(axis=0) - f.vel[meas[k]].mean(axis=0)).max() < 0.05     # members move with their clumps
    fp = got["1:points"]
    assert np.hypot(fp[:, 0], fp[:, 2]).max() == pytest.approx(0.025, rel=1e-6)     # the drum's rim


def test_a_study_edited_during_a_ccd_changes_no_queued_run(tiny_run):
    """The campaign resolved the preset and wrote its job table and preset.json; study.toml is then edited (the
    preset's n_particles and measuring window): the queued job runs with the settings the campaign resolved, not
    the edited ones, and records their digest. The semantics chosen: run as queued (not refuse), because the queued
    runs belong to the campaign that resolved them; the next campaign resolves the edit and sets these runs aside as
    stale (analysis.runs.pipeline._stale_reason)."""
    from analysis.runs.pipeline import _stale_reason
    from analysis.runs.request import build_request
    _, folder = tiny_run
    study = folder.parents[2]
    queued = build_request(str(study), "tinyqueued").preset
    cmd, env = _centre_command(study, "tinyqueued")           # the queued job: table line + preset.json
    toml = study / "study.toml"
    before = toml.read_text()
    head, tail = before.split("[presets.tinyqueued]", 1)
    toml.write_text(head + "[presets.tinyqueued]" + tail.replace("n_particles = 20", "n_particles = 16", 1)
                    .replace("measure_max_time = 0.14", "measure_max_time = 0.3", 1))
    edited = build_request(str(study), "tinyqueued").preset
    assert edited.settings["n_particles"] == 16 and edited.digest != queued.digest
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-1500:] + proc.stderr[-1500:]
    s = run_files.read_summary(str(study / "runs" / "tinyqueued" / "run27"))
    assert s is not None and s["failure"] is None
    assert s["preset_settings"] == queued.as_dict() and s["preset_digest"] == queued.digest
    assert s["n_particles"] == 20
    # the next campaign sees the edit: this finished run of the old settings is stale
    req = build_request(str(study), "tinyqueued", [27])
    assert "changed since the run" in _stale_reason(s, req, 27)


def test_a_job_of_another_digest_is_refused_in_one_line(tiny_run):
    """A job-table line whose preset_digest is not the one in runs/<preset>/preset.json (a table of other settings),
    or a table without the column: the drum refuses the job in one line, exit 2, before anything is built."""
    _, folder = tiny_run
    study = folder.parents[2]
    _queue(study, "tinyqueued")
    bare = study.parent / "bare.table"
    bare.write_text(
        "description run shear_modulus restitution static_friction rolling_friction interface_energy poisson_ratio preset study\n"
        f"run28 28 6000000.0 0.5 0.5 0.125 0.06 0.25 'tinyqueued' '{study}'\n")
    other = _centre_command(study, "tinyqueued", {"preset_digest": "'" + "0" * 64 + "'"})
    cmd, env = other
    for env_ in (env, dict(env, YADE_BATCH=f"{bare}:2")):
        proc = subprocess.run(cmd, env=env_, cwd=ROOT, capture_output=True, text=True, timeout=300)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-1500:]
        assert lines[0].startswith("drum: refused: ") and "preset.json" in lines[0] and "digest" in lines[0]
        assert "0" * 12 in lines[0] or "(none)" in lines[0]
    assert not list((study / "runs" / "tinyqueued").glob("run28*"))
