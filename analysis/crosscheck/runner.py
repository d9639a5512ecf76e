"""Run one LIGGGHTS drum point safely and measure it with the project's own code (the YADE drum's rules).

Layout (as the YADE runs, analysis.study.run_files): a point works in ``<run>.partial/`` and is renamed to
``<run>/`` only once its checksummed ``summary.json`` is written, so a folder without ``.partial`` and with
a valid summary is finished and is never recomputed.

How the phases are driven: LIGGGHTS only steps. Each LIGGGHTS process (a *segment*: ``in.segNN``,
``log.segNN``) dumps every sample (``sample_interval``) and writes restarts: every sample while the drum is
at rest, every 5 samples (0.2 s) while it turns. This driver reads each dump as it appears, rebuilds the
clumps (analysis.crosscheck.liggghts_dump), and applies the YADE drum's rules (yade_scripts/drum_run.py)
with the same functions (analysis.model.run_stats: settle_verdict, steady_verdict, measure_done, and the
run's flags and angle statistics at the end):

* fill: LIGGGHTS inserts the clumps (insert/rate/region, 0.4 s) in the upper drum; then
* settle (drum at rest): settled at the first sample with t >= settle_min_time and translational kinetic
  energy below 1/2 m settle_speed^2 per clump, else flagged at settle_max_time; the driver then ends the
  process and starts the drum turning from the restart written at that very sample;
* spin-up: steady when :func:`analysis.model.steady_state.is_steady` accepts the last two windows (after
  spinup_min_time), else flagged at spinup_max_time;
* measure: until measure_min_time has passed and the standard error is <= target_se_deg, or
  measure_max_time. Spin-up and measure are one LIGGGHTS process (nothing changes physically between them);
  samples after the stop are discarded.

Every accepted restart (one the process has already gone past) is a checkpoint: ``checkpoint.json`` holds
the driver's state at that sample, so an interrupted point resumes from it (frames and samples after it are
dropped). LIGGGHTS is started with a list of arguments (no shell), at ``nice -n 19``, in the point's own folder.
"""
from __future__ import annotations

import dataclasses
import fcntl
import glob
import json
import math
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.spatial import cKDTree

from analysis.crosscheck import liggghts_dump as ld
from analysis.crosscheck.liggghts_input import (RESTART_EVERY_SAMPLES, Case, case_files, case_record,
                                                segment_input)
from analysis.errors import InputError
from analysis.model import angle as angle_mod
from analysis.model import run_stats
from analysis.model.flow_field import Particle, flow_summary
from analysis.study import frames as frames_mod
from analysis.study import run_files
from analysis.study.preflight import preflight

LIGGGHTS = "/usr/bin/liggghts"
CHECKPOINT = "checkpoint.json"
POLL_S = 1.0
CODE = "liggghts_cdt"
RETRY_INSERT_FLOOR = 0.25   # drum radii: the insertion box's floor for a second fill when a heap blocked the first


def find_liggghts(path: str | None = None) -> str:
    """The LIGGGHTS executable; InputError (one line) if it is not installed."""
    exe = path or LIGGGHTS
    found = exe if os.path.isabs(exe) else shutil.which(exe)
    if not found or not os.access(found, os.X_OK):
        raise InputError(f"liggghts not found at {exe!r}: install Debian's package (make crosscheck does it, "
                         f"as root: apt-get install liggghts)")
    return found


def liggghts_version(exe: str) -> str:
    """The first line LIGGGHTS prints (its version and build)."""
    try:
        out = subprocess.run([exe, "-log", "none", "-h"], capture_output=True, text=True, timeout=60,
                             cwd=tempfile.gettempdir()).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        raise InputError(f"{exe}: cannot run ({exc})") from None
    return next((ln.strip() for ln in out.splitlines() if ln.startswith("LIGGGHTS")), "unknown")


def point_folder(root: str, case: Case) -> str:
    """``<root>/<case.label>``: the finished point's folder."""
    return os.path.join(root, case.label)


# --------------------------------------------------------------------------- one sample (pure)
def max_overlap_fraction(xyz: np.ndarray, radius: float, clump_of: np.ndarray, drum_r: float, drum_l: float) -> float:
    """Largest overlap between spheres of different clumps, or of a sphere with the drum, over the radius."""
    tree = cKDTree(xyz)
    pairs = tree.query_pairs(2.0 * radius, output_type="ndarray")
    m = 0.0
    if len(pairs):
        pairs = pairs[clump_of[pairs[:, 0]] != clump_of[pairs[:, 1]]]
        if len(pairs):
            d = np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1)
            m = float((2.0 * radius - d).max())
    rho = np.hypot(xyz[:, 0], xyz[:, 2])
    m = max(m, float((rho + radius - drum_r).max()), float((np.abs(xyz[:, 1]) + radius - 0.5 * drum_l).max()))
    return max(m, 0.0) / radius


def sample_row(case: Case, xyz: np.ndarray, radii: np.ndarray, clumps: ld.Clumps, phase: str, t: float,
               step: int) -> tuple[dict, list[str], list[str]]:
    """One sample as the YADE drum records it: (row, failures, flags). Same fields and thresholds as
    yade_scripts/drum_run.py DrumRun.sample, on sphere centres and rebuilt clumps."""
    s, failures, flags = case.settings, [], []
    pos, vel = clumps.pos, clumps.vel
    row = {"time": t, "phase": phase, "iter": int(step)}
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        return row, ["non-finite positions or velocities"], flags
    rho_ax = np.hypot(pos[:, 0], pos[:, 2])
    out = (rho_ax > case.drum_radius + 0.5 * case.radius) | (np.abs(pos[:, 1]) > 0.5 * case.drum_length + 0.5 * case.radius)
    ke = 0.5 * case.mass * float(np.sum(vel ** 2))
    row.update(kinetic_energy=ke, n_outside=int(out.sum()))
    if out.any():
        failures.append(f"{int(out.sum())} particles left the drum")
    if ke / len(pos) > 0.5 * case.mass * s["max_speed"] ** 2:
        failures.append(f"kinetic energy blow-up (mean speed above {s['max_speed']} m/s)")
    near_wall = rho_ax > case.drum_radius - 2.5 * case.radius
    w = (vel[:, 0] * pos[:, 2] - vel[:, 2] * pos[:, 0]) / np.maximum(rho_ax ** 2, 1e-12)
    row["wall_rotation_ratio"] = float(np.mean(w[near_wall]) / case.omega) if near_wall.any() else float("nan")
    if phase != "settle":
        try:
            fs = angle_mod.free_surface_angle(xyz, radii, case.drum_radius, axis="y")
            cm = angle_mod.com_angle(xyz, radii, axis="y")
            row.update(angle_deg=fs["angle_signed_deg"], com_angle_deg=cm["com_signed_deg"],
                       surface_rms_m=fs["residual_rms_m"])
        except Exception as exc:  # a bed the method cannot read is a result, not a crash (as the YADE drum)
            row.update(angle_deg=float("nan"), com_angle_deg=float("nan"))
            flags.append(f"angle not measurable at t={t:.2f}: {exc}")
    m = len(case.spheres)
    row["max_overlap_frac"] = max_overlap_fraction(xyz, case.radius, np.arange(len(xyz)) // m,
                                                   case.drum_radius, case.drum_length)
    if row["max_overlap_frac"] > s["max_overlap_fraction"]:
        failures.append(f"overlap {row['max_overlap_frac']:.2f} r exceeds {s['max_overlap_fraction']} r")
    return row, failures, flags




def summarize_angles(rows: list[dict], case: Case, flags: list[str]) -> dict:
    """The measuring phase's numbers and the run's flags, by the YADE drum's own rules (analysis.model.run_stats)."""
    angle, com_angle = run_stats.angle_statistics(rows)
    return {"flags": run_stats.run_flags(rows, flags, case.settings["slip_ratio"]), "angle": angle,
            "com_angle": com_angle, "wall_rotation_ratio": run_stats.wall_rotation_ratio(rows)}


def drum_quat(case: Case, t: float, t_spin: float | None) -> tuple[float, float, float, float]:
    """The drum's orientation (w, x, y, z) at time t: turned by omega (t - t_spin) about +y once it turns."""
    a = 0.0 if t_spin is None or t < t_spin else case.omega * (t - t_spin)
    return (math.cos(0.5 * a), 0.0, math.sin(0.5 * a), 0.0)


# --------------------------------------------------------------------------- the driver
class PointRun:
    """One point's run: its folders, its LIGGGHTS segments and its state (resumable)."""

    def __init__(self, case: Case, final_dir: str, exe: str, nice: int = 19, log=print):
        self.case, self.final, self.work = case, final_dir, final_dir + ".partial"
        self.exe, self.nice, self.log = exe, int(nice), log
        self.offsets = np.asarray([sp[:3] for sp in case.spheres], dtype=float)
        self.radii = np.tile(np.asarray([sp[3] for sp in case.spheres], dtype=float), case.n_particles)
        self.st = self._fresh_state()
        self.pending: dict[int, dict] = {}

    def _identity(self) -> dict:
        return json.loads(json.dumps({"case": case_record(self.case), "params": self.case.params,
                                      "settings": self.case.settings, "cohesion": self.case.cohesion}))

    def _fresh_state(self) -> dict:
        return {"phase": "settle", "phase_t0": None, "t_spin": None, "t_settled": None, "t_steady": None,
                "steady": False, "rows": [], "flags": [], "failure": None, "restart": None, "restart_step": None,
                "last_step": -1, "segments": [], "resumed": [], "max_misfit_m": 0.0, "done": False}

    # ---- state on disk
    def _save_checkpoint(self, snapshot: dict) -> None:
        """Make ``snapshot`` (the state right after its sample) the checkpoint; older restarts are removed."""
        run_files.write_json_atomic(os.path.join(self.work, CHECKPOINT), {"identity": self._identity(), **snapshot})
        self.st["restart"], self.st["restart_step"] = snapshot["restart"], snapshot["restart_step"]
        for f in glob.glob(os.path.join(self.work, "restart", "r.*.bin")):
            m = re.search(r"r\.(\d+)\.bin$", f)
            if m and int(m.group(1)) < int(snapshot["restart_step"]):
                os.remove(f)

    def _resume(self) -> bool:
        path = os.path.join(self.work, CHECKPOINT)
        try:
            with open(path, encoding="utf-8") as f:
                ck = json.load(f)
        except (OSError, ValueError):
            return False
        if ck.get("identity") != self._identity() or not ck.get("restart"):
            self.log(f"crosscheck: {path} is of another input; starting over")
            return False
        if not os.path.exists(os.path.join(self.work, ck["restart"])):
            return False
        ck.pop("identity")
        self.st = ck
        step = int(ck["restart_step"])
        frames_mod.drop_frames_after(self.work, step)
        for f in glob.glob(os.path.join(self.work, "dumps", "d.*.txt")):
            os.remove(f)
        ts = os.path.join(self.work, "timeseries.csv")
        if os.path.exists(ts):
            os.remove(ts)
        for row in self.st["rows"]:
            run_files.append_timeseries(self.work, row)
        self.st["resumed"].append({"step": step, "phase": ck["phase"], "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        self.log(f"crosscheck: {self.case.label}: resumed from {ck['restart']} (phase {ck['phase']}, "
                 f"{len(ck['rows'])} samples kept)")
        return True

    def _start_fresh(self) -> None:
        run_files.start_work_dir(self.work)
        for name, text in case_files(self.case).items():
            run_files.write_text_atomic(os.path.join(self.work, name), text)
        os.makedirs(os.path.join(self.work, "dumps"))
        os.makedirs(os.path.join(self.work, "restart"))
        self.st = self._fresh_state()

    # ---- one LIGGGHTS process
    def _segment(self) -> None:
        c, st = self.case, self.st
        # a fresh number after a resume too (the interrupted segment's input and log are kept)
        k = max([len(st["segments"])] + [int(m.group(1)) + 1 for f in os.listdir(self.work)
                                          if (m := re.match(r"in\.seg(\d+)$", f))])
        rotate = st["phase"] in ("spinup", "measure")
        s = c.settings
        if rotate:
            t_left = s["spinup_max_time"] + s["measure_max_time"]
            every = RESTART_EVERY_SAMPLES * c.sample_steps
        else:
            t_left = s["settle_max_time"]
            every = c.sample_steps
        max_steps = int(math.ceil(t_left / c.dt / c.sample_steps) + 2) * c.sample_steps
        name = f"in.seg{k:02d}"
        text = segment_input(c, restart_in=st["restart"], rotate=rotate, max_steps=max_steps, restart_every=every)
        run_files.write_text_atomic(os.path.join(self.work, name), text)
        os.makedirs(os.path.join(self.work, "dumps"), exist_ok=True)
        os.makedirs(os.path.join(self.work, "restart"), exist_ok=True)
        args = ["nice", "-n", str(self.nice), self.exe, "-in", name, "-log", f"log.seg{k:02d}", "-screen", os.devnull,
                "-nocite"]
        seg = {"input": name, "log": f"log.seg{k:02d}", "restart_in": st["restart"], "rotate": rotate,
               "start_step": st["last_step"] if st["restart"] else 0, "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        self.log(f"crosscheck: {c.label}: segment {k} ({'turning' if rotate else 'fill + settle' if st['restart'] is None else 'settle'}), "
                 f"{' '.join(args)}")
        t0 = time.time()
        with open(os.path.join(self.work, f"err.seg{k:02d}"), "wb") as err_file:
            proc = subprocess.Popen(args, cwd=self.work, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=err_file, preexec_fn=_die_with_parent, start_new_session=True)
        _nice_autogroup(proc.pid, self.nice)
        rusage, stop, status = None, False, None
        try:
            while True:
                pid, status, rusage = os.wait4(proc.pid, os.WNOHANG)
                exited = pid == proc.pid
                stop = self._consume(exited)
                if stop or exited:
                    break
                time.sleep(POLL_S)
            if not exited:
                proc.send_signal(signal.SIGTERM)
                _, status, rusage = os.wait4(proc.pid, 0)
        except BaseException:
            if proc.poll() is None:
                proc.kill()
            raise
        proc.returncode = os.waitstatus_to_exitcode(status) if status is not None else None
        err = _log_tail(os.path.join(self.work, f"err.seg{k:02d}"))
        seg.update(end_step=st["last_step"], wall_s=time.time() - t0,
                   cpu_s=(rusage.ru_utime + rusage.ru_stime) if rusage else None, exit=proc.returncode,
                   ended_by_driver=bool(stop))
        st["segments"].append(seg)
        if not stop and not st["done"] and st["failure"] is None:
            tail = _log_tail(os.path.join(self.work, seg["log"])) or err
            st["failure"] = f"LIGGGHTS segment {k} ended (exit {proc.returncode}) before its rule was met: {tail}"

    def _dump_steps(self) -> list[int]:
        out = []
        for f in glob.glob(os.path.join(self.work, "dumps", "d.*.txt")):
            m = re.search(r"d\.(\d+)\.txt$", f)
            if m:
                out.append(int(m.group(1)))
        return sorted(out)

    def _consume(self, exited: bool) -> bool:
        """Process the new complete dumps in order; True when the segment's work is done (kill it)."""
        steps = [s for s in self._dump_steps() if s > self.st["last_step"]]
        for i, step in enumerate(steps):
            path = os.path.join(self.work, "dumps", f"d.{step}.txt")
            later = i + 1 < len(steps)
            if not (later or exited) and not ld.dump_is_complete(path):
                return False
            self._accept_restarts(step)
            end = self._process(step, path)
            os.remove(path)
            if end:
                if self.st["failure"] is None and self.st["phase"] == "spinup" and not self.st["done"]:     # settle -> turning: need r.<step>
                    return self._wait_restart(step, exited)
                return True
        if exited:
            self._accept_restarts(10 ** 18)
        return False

    def _wait_restart(self, step: int, exited: bool) -> bool:
        """The settle phase ended at ``step``: wait until LIGGGHTS has gone past it (its restart is whole)."""
        snap = self.pending.get(step)
        rfile = os.path.join(self.work, "restart", f"r.{step}.bin")
        deadline = time.time() + 3600
        while time.time() < deadline:
            if exited or any(s > step for s in self._dump_steps()):
                break
            time.sleep(POLL_S)
        if os.path.exists(rfile) and snap is not None:
            self._save_checkpoint(snap)
            self.pending.clear()
        else:
            self.st["failure"] = f"no restart at step {step} to turn the drum from"
        for f in glob.glob(os.path.join(self.work, "dumps", "d.*.txt")):
            os.remove(f)
        return True

    def _accept_restarts(self, seen_step: int) -> None:
        """Restarts at steps below ``seen_step`` are whole: the newest becomes the checkpoint."""
        ok = [s for s in self.pending if s < seen_step
              and os.path.exists(os.path.join(self.work, "restart", f"r.{s}.bin"))]
        if ok:
            self._save_checkpoint(self.pending[max(ok)])
            for s in [s for s in self.pending if s <= max(ok)]:
                del self.pending[s]

    def _process(self, step: int, path: str) -> bool:
        """One sample; True when the current phase has ended (or the run failed)."""
        c, st = self.case, self.st
        dump = ld.read_dump(path)
        t = step * c.dt
        n_exp = c.n_particles * len(c.spheres)
        if dump.n_atoms != n_exp:
            st["failure"] = (f"{dump.n_atoms} of {n_exp} spheres in the drum at t={t:.3f} s (dump {step}): "
                             f"insertion incomplete or particles lost")
            return True
        cl = ld.dump_clumps(dump, self.offsets)
        st["max_misfit_m"] = max(st["max_misfit_m"], cl.max_misfit_m)
        phase = st["phase"]
        frames_mod.write_frame(self.work, step, t, phase, drum_quat(c, t, st["t_spin"]), cl.pos, cl.quat, cl.vel,
                               cl.angvel)
        row, failures, flags = sample_row(c, dump.xyz(), self.radii, cl, phase, t, step)
        st["rows"].append(row)
        st["flags"] += flags
        st["last_step"] = step
        run_files.append_timeseries(self.work, row)
        if failures:
            st["failure"] = "; ".join(f"{f} at t={t:.3f} s" for f in failures)
            return True
        end = False
        if phase == "settle":
            res = run_stats.settle_verdict(t, row.get("kinetic_energy", math.inf),
                                           run_stats.settle_energy_limit(c.mass, c.n_particles, c.settings), c.settings)
            if res:
                if res == "unsettled":
                    st["flags"].append(f"bed not settled at t={t:.2f} s (kinetic energy {row['kinetic_energy']:.3g} J)")
                st.update(phase="spinup", phase_t0=t, t_spin=t, t_settled=t)
                end = True
        elif phase == "spinup":
            res = run_stats.steady_verdict(run_stats.phase_angles(st["rows"], "spinup"), t - st["phase_t0"],
                                           c.settings)
            if res:
                st["steady"] = res == "steady"
                if not st["steady"]:
                    st["flags"].append(f"no steady state within {c.settings['spinup_max_time']} s of rotation")
                st.update(phase="measure", phase_t0=t, t_steady=t)
        elif phase == "measure":
            if run_stats.measure_done(run_stats.phase_angles(st["rows"], "measure"), t - st["phase_t0"], c.settings):
                st["done"] = True
                st["t_end"] = t
                end = True
        every = c.sample_steps * (1 if phase == "settle" else RESTART_EVERY_SAMPLES)
        if step % every == 0 or end:
            snap = json.loads(json.dumps(dict(st, restart=f"restart/r.{step}.bin", restart_step=step),
                                         default=float))
            self.pending[step] = snap
        return end

    # ---- the whole point
    def run(self) -> dict:
        """Run (or resume) the point to its end; returns the summary."""
        os.makedirs(os.path.dirname(os.path.abspath(self.final)), exist_ok=True)
        if not self._resume():
            self._start_fresh()
        self.t_wall0 = time.time()
        while not self.st["done"] and self.st["failure"] is None:
            self._segment()
        return self.finish()

    def finish(self) -> dict:
        c, st = self.case, self.st
        out = summarize_angles(st["rows"], c, st["flags"])
        status = "failed" if st["failure"] else ("inconsistent" if out["flags"] else "ok")
        segs = st["segments"]
        turning = [g for g in segs if g["rotate"] and g.get("cpu_s") is not None]
        sim_turn = sum((g["end_step"] - g["start_step"]) * c.dt for g in turning)
        cpu_turn = sum(g["cpu_s"] for g in turning)
        summary = {
            "status": status, "failure": st["failure"], "run": c.run, "code": CODE,
            "description": f"LIGGGHTS cdt cross-check of design run {c.run}",
            "preset": c.preset, "cohesion": c.cohesion, "seed": c.seed,
            "params": dict(c.params, poisson_ratio=c.poisson),
            "preset_settings": c.settings, "input": case_record(c),
            **out,
            "phases": {"settled_s": st["t_settled"], "steady_s": st["t_steady"], "end_s": st.get("t_end"),
                       "steady_reached": st["steady"]},
            "dt": c.dt, "rayleigh_time": c.rayleigh, "steps": st["last_step"],
            "n_particles": c.n_particles, "n_spheres": c.n_particles * len(c.spheres),
            "rigid_fit_max_misfit_m": st["max_misfit_m"],
            "segments": segs,
            "wall_time_s": sum(g["wall_s"] for g in segs),
            "cpu_time_s": sum(g["cpu_s"] or 0.0 for g in segs),
            "turning_cpu_s_per_simulated_s": cpu_turn / sim_turn if sim_turn > 0 else None,
            "turning_simulated_s": sim_turn,
            "liggghts_version": liggghts_version(self.exe), "liggghts": self.exe, "nice": self.nice,
            "uname": " ".join(platform.uname()), "nproc": os.cpu_count(),
            "machine": f"{platform.machine()} {os.cpu_count()} cores",
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "resumed_from": st["resumed"],
            "timing_covers": ("the segments listed; the work of a segment interrupted after its last checkpoint is "
                              "not in wall_time_s / cpu_time_s" if st["resumed"] else "the whole point"),
            "python": sys.version.split()[0],
        }
        for d in ("dumps", "restart"):
            shutil.rmtree(os.path.join(self.work, d), ignore_errors=True)
        for f in glob.glob(os.path.join(self.work, "restart_forced_*")):
            os.remove(f)
        ck = os.path.join(self.work, CHECKPOINT)
        if os.path.exists(ck):
            os.remove(ck)
        packed = frames_mod.pack_frames(self.work, np.repeat(self.offsets[None], c.n_particles, axis=0),
                                        self.radii.reshape(c.n_particles, -1))
        summary["frames"] = ({"file": frames_mod.FRAMES_FILE, "n_frames": len(st["rows"]),
                              "bytes": os.path.getsize(packed)} if packed else None)
        if packed and st["failure"] is None and any(r["phase"] == "measure" for r in st["rows"]):
            try:
                summary["flow"] = flow_summary(frames_mod.read_frames(packed), c.drum_radius, c.drum_length,
                                               Particle(c.particle_diameter, c.particle_volume))
            except (InputError, ValueError) as exc:
                summary["flow"] = {"error": str(exc)}
        summary["files"] = run_files.file_digests(self.work)
        summary = run_files.json_safe(summary)
        run_files.write_summary(self.work, summary)
        run_files.publish(self.work, self.final)
        return run_files.read_summary(self.final)


def _nice_autogroup(pid: int, nice: int) -> None:
    """With the kernel's autogroup scheduling (``/proc/sys/kernel/sched_autogroup_enabled`` = 1), ``nice`` only
    orders processes within one session: a process in its own session gets a whole session's share of the CPU
    whatever its nice level. LIGGGHTS is started in a session of its own (``start_new_session``), and that
    session's autogroup is given the same nice level, so it takes only what the other sessions leave."""
    try:
        with open(f"/proc/{pid}/autogroup", "w", encoding="ascii") as f:
            f.write(str(int(nice)))
    except OSError:
        pass


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the driver dies (Linux prctl PR_SET_PDEATHSIG), so an interrupted
    driver never leaves a LIGGGHTS process running on its own (nice keeps the pid: it execs LIGGGHTS)."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _log_tail(path: str) -> str:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            lines = [ln.strip() for ln in f if ln.strip()]
    except OSError:
        return ""
    errs = [ln for ln in lines if ln.startswith("ERROR")]
    return (errs[-1] if errs else (lines[-1] if lines else ""))[:300]


def run_point(case: Case, root: str, exe: str | None = None, nice: int = 19, log=print) -> dict:
    """Run (or resume, or skip if finished) one point under ``root``; returns its summary. A lock keeps a
    second driver off the same point."""
    exe = find_liggghts(exe)
    final = point_folder(root, case)
    done = run_files.read_summary(final)
    if done is not None and not final.endswith(".partial"):
        log(f"crosscheck: {final} already complete, nothing to do")
        return done
    preflight(root, 1, case.n_particles)
    lock = os.open(final + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise InputError(f"{final} is being computed by another process") from None
    try:
        summary = PointRun(case, final, exe, nice=nice, log=log).run()
        if (summary["status"] == "failed" and "insertion incomplete" in (summary.get("failure") or "")
                and case.insert_floor < RETRY_INSERT_FLOOR):
            # a steep heap reached the insertion box: keep the failed fill, fill again from a higher box
            aside = final + "_fill_failed"
            if os.path.exists(aside):
                shutil.rmtree(aside)
            os.replace(final, aside)
            log(f"crosscheck: {case.label}: fill incomplete ({summary['failure']}); kept as {aside}, filling again "
                f"with the insertion box from {RETRY_INSERT_FLOOR} R")
            summary = PointRun(dataclasses.replace(case, insert_floor=RETRY_INSERT_FLOOR), final, exe, nice=nice,
                               log=log).run()
        return summary
    finally:
        os.close(lock)
