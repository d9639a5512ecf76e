"""Run one LIGGGHTS drum point safely and measure it with the project's own code (the YADE drum's rules).

Layout (as the YADE runs, analysis.study.run_files): a point works in ``<run>.partial/`` and is renamed to
``<run>/`` only once its checksummed ``summary.json`` is written, so a folder without ``.partial`` and with
a valid summary is finished and is never recomputed.

How the phases are driven: LIGGGHTS only steps. Each LIGGGHTS process (a *segment*: ``in.segNN``,
``log.segNN``) dumps every sample (``sample_interval``) and writes restarts: every sample while the drum is
at rest, every 5 samples (0.2 s) while it turns. This driver reads each dump as it appears, rebuilds the
clumps (analysis.crosscheck.liggghts_dump), and measures and records them as the YADE drum
(yade_scripts/drum_run.py) does, with the same code (analysis.model.run_record: the sample, the phase ends,
the summary):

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
dropped). Each segment dumps and writes restarts in folders of its own (``dumps/segNN``, ``restart/segNN``):
a process told to stop can still write a dump or a restart before it dies, and the next segment, which starts
again from the checkpoint, must never read those as its own. LIGGGHTS is started with a list of arguments
(no shell), at ``nice -n 19``, in the point's own folder.
"""
from __future__ import annotations

import dataclasses
import functools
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

from analysis.crosscheck import liggghts_dump as ld
from analysis.crosscheck.liggghts_input import (RESTART_EVERY_SAMPLES, Case, case_files, case_record,
                                                segment_input)
from analysis.errors import InputError
from analysis.model import run_record, run_stats
from analysis.model.flow_field import Particle
from analysis.study import frames as frames_mod
from analysis.study import run_files
from analysis.study.preflight import preflight
from analysis.study.processes import die_with_parent, nice_autogroup, try_lock, unlock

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


# --------------------------------------------------------------------------- one sample
def sample_row(case: Case, xyz: np.ndarray, radii: np.ndarray, clumps: ld.Clumps, phase: str, t: float,
               step: int) -> run_record.Sample:
    """One sample as the YADE drum records it (analysis.model.run_record.measure_sample), on the dump's sphere
    centres ``xyz`` and ``radii`` and the rebuilt clumps; the overlap from the sphere centres."""
    clump_of = np.arange(len(xyz)) // len(case.spheres)
    return run_record.measure_sample(
        case.drum, case.settings, phase, t, step, clumps.pos, clumps.vel, lambda: (xyz, radii),
        lambda: run_record.max_overlap_fraction(xyz, case.radius, clump_of, case.drum_radius, case.drum_length))


def drum_quat(case: Case, t: float, t_spin: float | None) -> tuple[float, float, float, float]:
    """The drum's orientation (w, x, y, z) at time t: turned by omega (t - t_spin) about +y once it turns."""
    a = 0.0 if t_spin is None or t < t_spin else case.omega * (t - t_spin)
    return (math.cos(0.5 * a), 0.0, math.sin(0.5 * a), 0.0)


# --------------------------------------------------------------------------- the driver
def restart_step(path: str) -> int | None:
    """The step of a LIGGGHTS restart file ``.../r.<step>.bin``, or None for any other name."""
    m = re.search(r"r\.(\d+)\.bin$", path)
    return int(m.group(1)) if m else None


class PointRun:
    """One point's run: its folders, its LIGGGHTS segments and its state (resumable)."""

    def __init__(self, case: Case, final_dir: str, exe: str, nice: int = 19, log=print):
        self.case, self.final, self.work = case, final_dir, final_dir + ".partial"
        self.exe, self.nice, self.log = exe, int(nice), log
        self.offsets = np.asarray([sp[:3] for sp in case.spheres], dtype=float)
        self.radii = np.tile(np.asarray([sp[3] for sp in case.spheres], dtype=float), case.n_particles)
        self.st = self._fresh_state()
        self.pending: dict[int, dict] = {}
        self.seg = "seg00"           # the running segment's folder name under dumps/ and restart/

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
        keep = os.path.join(self.work, snapshot["restart"])
        for f in glob.glob(os.path.join(self.work, "restart", "**", "r.*.bin"), recursive=True):
            step = restart_step(f)
            newer_of_this_segment = (os.path.dirname(f) == self._restart_dir()
                                     and step is not None and step > int(snapshot["restart_step"]))
            if f != keep and not newer_of_this_segment:
                os.remove(f)

    def _dump_dir(self) -> str:
        return os.path.join(self.work, "dumps", self.seg)

    def _restart_dir(self) -> str:
        return os.path.join(self.work, "restart", self.seg)

    def _restart_file(self, step: int) -> str:
        """The running segment's restart at ``step``, relative to the work folder (as a checkpoint names it)."""
        return f"restart/{self.seg}/r.{step}.bin"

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
        run_record.rewind(self.work, self.st["rows"], step)
        shutil.rmtree(os.path.join(self.work, "dumps"), ignore_errors=True)    # the interrupted segments' dumps
        self.st["resumed"].append({"step": step, "phase": ck["phase"], "date": run_record.now()})
        self.log(f"crosscheck: {self.case.label}: resumed from {ck['restart']} (phase {ck['phase']}, "
                 f"{len(ck['rows'])} samples kept)")
        return True

    def _start_fresh(self) -> None:
        run_files.start_work_dir(self.work)
        for name, text in case_files(self.case).items():
            run_files.write_text_atomic(os.path.join(self.work, name), text)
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
        name, self.seg = f"in.seg{k:02d}", f"seg{k:02d}"
        self.pending.clear()
        text = segment_input(c, restart_in=st["restart"], rotate=rotate, max_steps=max_steps, restart_every=every,
                             dump_dir=f"dumps/{self.seg}", restart_dir=f"restart/{self.seg}")
        run_files.write_text_atomic(os.path.join(self.work, name), text)
        os.makedirs(self._dump_dir(), exist_ok=True)
        os.makedirs(self._restart_dir(), exist_ok=True)
        args = ["nice", "-n", str(self.nice), self.exe, "-in", name, "-log", f"log.seg{k:02d}", "-screen", os.devnull,
                "-nocite"]
        seg = {"input": name, "log": f"log.seg{k:02d}", "restart_in": st["restart"], "rotate": rotate,
               "start_step": st["last_step"] if st["restart"] else 0, "date": run_record.now()}
        self.log(f"crosscheck: {c.label}: segment {k} ({'turning' if rotate else 'fill + settle' if st['restart'] is None else 'settle'}), "
                 f"{' '.join(args)}")
        t0 = time.time()
        with open(os.path.join(self.work, f"err.seg{k:02d}"), "wb") as err_file:
            proc = subprocess.Popen(args, cwd=self.work, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=err_file, start_new_session=True,
                                    # SIGTERM when the driver dies: no LIGGGHTS left running on its own (nice
                                    # keeps the pid: it execs LIGGGHTS)
                                    preexec_fn=functools.partial(die_with_parent, signal.SIGTERM))
        nice_autogroup(proc.pid, self.nice)      # nice alone does not order a process in its own session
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
                # os.kill, not proc.send_signal: that polls first and, had LIGGGHTS just ended, would reap it
                # before the wait4 below (ECHILD). The pid stays ours until wait4 reaps it.
                os.kill(proc.pid, signal.SIGTERM)
                _, status, rusage = os.wait4(proc.pid, 0)
        except BaseException:
            if proc.poll() is None:
                proc.kill()
            raise
        proc.returncode = os.waitstatus_to_exitcode(status) if status is not None else None
        # the process is gone: its dumps not read are of no use (the next segment starts from the checkpoint)
        shutil.rmtree(self._dump_dir(), ignore_errors=True)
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
        for f in glob.glob(os.path.join(self._dump_dir(), "d.*.txt")):
            m = re.search(r"d\.(\d+)\.txt$", f)
            if m:
                out.append(int(m.group(1)))
        return sorted(out)

    def _consume(self, exited: bool) -> bool:
        """Process the new complete dumps in order; True when the segment's work is done (kill it)."""
        steps = [s for s in self._dump_steps() if s > self.st["last_step"]]
        for i, step in enumerate(steps):
            path = os.path.join(self._dump_dir(), f"d.{step}.txt")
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
        rfile = os.path.join(self.work, self._restart_file(step))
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
        return True

    def _accept_restarts(self, seen_step: int) -> None:
        """Restarts at steps below ``seen_step`` are whole: the newest becomes the checkpoint."""
        ok = [s for s in self.pending if s < seen_step
              and os.path.exists(os.path.join(self.work, self._restart_file(s)))]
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
        sample = sample_row(c, dump.xyz(), self.radii, cl, phase, t, step)
        row = sample.row
        st["rows"].append(row)
        st["flags"] += sample.flags
        st["last_step"] = step
        run_files.append_timeseries(self.work, row)
        if sample.failures:
            st["failure"] = run_record.failure_text(sample.failures, t)
            return True
        ke_limit = run_stats.settle_energy_limit(c.mass, c.n_particles, c.settings)
        t0 = st["phase_t0"] if st["phase_t0"] is not None else t
        res = run_record.phase_end(phase, row, st["rows"], t, t - t0, ke_limit, c.settings)
        end = res is not None and phase != "spinup"          # spin-up and measure are one segment
        if res is not None:
            if res.flag:
                st["flags"].append(res.flag)
            if phase == "settle":
                st.update(phase="spinup", phase_t0=t, t_spin=t, t_settled=t)
            elif phase == "spinup":
                st.update(phase="measure", phase_t0=t, t_steady=t, steady=res.steady)
            else:
                st.update(done=True, t_end=t)
        every = c.sample_steps * (1 if phase == "settle" else RESTART_EVERY_SAMPLES)
        if step % every == 0 or end:
            snap = json.loads(json.dumps(dict(st, restart=self._restart_file(step), restart_step=step),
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
        """Write the summary (schema drum-run-summary/1, with the LIGGGHTS segments' timing) and publish the
        point's folder; the summary read back."""
        c, st = self.case, self.st
        segs = st["segments"]
        turning = [g for g in segs if g["rotate"] and g.get("cpu_s") is not None]
        sim_turn = sum((g["end_step"] - g["start_step"]) * c.dt for g in turning)
        cpu_turn = sum(g["cpu_s"] for g in turning)
        summary = run_record.run_summary(st["rows"], st["flags"], st["failure"], c.settings, st["t_settled"],
                                         st["t_steady"], st.get("t_end"), st["steady"])
        summary.update({
            "run": c.run, "code": CODE,
            "description": f"LIGGGHTS cdt cross-check of design run {c.run}",
            "preset": c.preset, "cohesion": c.cohesion, "seed": c.seed,
            "params": dict(c.params, poisson_ratio=c.poisson),
            "preset_settings": c.settings, "input": case_record(c),
            "dt": c.dt, "rayleigh_time": c.rayleigh, "steps": st["last_step"],
            "n_particles": c.n_particles, "n_spheres": c.n_particles * len(c.spheres),
            "rigid_fit_max_misfit_m": st["max_misfit_m"],
            "segments": segs,
            "wall_time_s": sum(g["wall_s"] for g in segs),
            "cpu_time_s": sum(g["cpu_s"] or 0.0 for g in segs),
            "turning_cpu_s_per_simulated_s": cpu_turn / sim_turn if sim_turn > 0 else None,
            "turning_simulated_s": sim_turn,
            "liggghts_version": liggghts_version(self.exe), "liggghts": self.exe, "nice": self.nice,
            "uname": " ".join(platform.uname()), "nproc": os.cpu_count(), "resumed_from": st["resumed"],
            "timing_covers": ("the segments listed; the work of a segment interrupted after its last checkpoint is "
                              "not in wall_time_s / cpu_time_s" if st["resumed"] else "the whole point"),
            "python": sys.version.split()[0],
        })
        for d in ("dumps", "restart"):
            shutil.rmtree(os.path.join(self.work, d), ignore_errors=True)
        for f in glob.glob(os.path.join(self.work, "restart_forced_*")) + [os.path.join(self.work, CHECKPOINT)]:
            if os.path.exists(f):
                os.remove(f)
        run_record.record_run(self.work, self.final, summary, st["rows"],
                              np.repeat(self.offsets[None], c.n_particles, axis=0),
                              self.radii.reshape(c.n_particles, -1), c.drum,
                              Particle(c.particle_diameter, c.particle_volume), nan_as_null=True)
        return run_files.read_summary(self.final)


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
    lock = try_lock(final + ".lock")
    if lock is None:
        raise InputError(f"{final} is being computed by another process")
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
        unlock(lock)
