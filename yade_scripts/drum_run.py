"""The drum run itself: build, run the phases, measure, record (runs inside YADE).

See yade_scripts/drum.py for the entry point and README for the model. SI units; angles in deg.
"""
from __future__ import annotations

import math
import os
import socket
import sys
import time

import numpy as np
from yade import O

from analysis.study import frames as frames_mod
from analysis.study import run_files
from analysis.model.clump_shape import mean_surface_lever
from analysis.model import jkr
from analysis.model.contact_params import effective_modulus, rayleigh_time, young_from_shear
from analysis.errors import InputError
from analysis.model.flow_field import particle_of_study
from analysis.model.packing import place_particles
from analysis.study.presets import load_template, run_folder, validate_params, with_measure_time
from analysis.study.request import Preset, read_preset_file, resolve_preset
from analysis.model import run_record, run_stats
from analysis.study.drum_state import PHASES, DrumState
from analysis.study.definition import load_study
from analysis.study.processes import try_lock
from yade_scripts import capped_damping, checkpoint, contact_model, jkr_cohesion, normal_damping, scene, sliding_damping

PARAM_NAMES = ("shear_modulus", "restitution", "static_friction", "rolling_friction",
               "interface_energy", "poisson_ratio")


def yade_version() -> str:
    import yade.config
    return str(yade.config.version)


class DrumRun:
    """State and phases of one run."""

    def __init__(self, params: dict, study_dir: str, preset_name: str, out_dir: str, seed: int,
                 measure_time: float = 0.0, preset: Preset | None = None):
        """``measure_time`` > 0 [simulated s]: a measuring phase of exactly that length (the preset's
        measure_min_time = measure_max_time = it; a confirmation's longer window); 0: the preset's.

        ``preset``: the settings the campaign resolved (:func:`run_from_table` reads them from
        ``runs/<preset>/preset.json`` and checks their digest against the job table's). None is the fallback of
        the callers without a campaign (drum.py started without a job table, bench/speed/jkr_cost.py, the study's
        measurement scripts that build a DrumRun themselves): the preset is then resolved from study.toml as it
        is now (analysis.study.request.resolve_preset)."""
        self.study = load_study(study_dir)
        self.preset_name = preset_name
        resolved = preset if preset is not None else resolve_preset(self.study, preset_name)
        self.preset_digest = resolved.digest
        self.preset = with_measure_time(resolved.as_dict(), measure_time)
        self.params = params
        self.out_dir = out_dir
        self.work = out_dir + ".partial"
        self.seed = seed
        self.t_wall0 = time.time()
        self.t_checkpoint = time.time()
        self.state = DrumState()            # what changes while the run runs; the checkpoint payload
        # set by build() or resume(): the geometry (SI), the scene's body ids and the sampling interval
        self.template: dict = {}
        self.radius = self.drum_r = self.drum_l = self.omega = self.mass = self.rayleigh = float("nan")
        self.drum: run_record.Drum | None = None
        self.rolling_lever_factor = 1.0
        self.facets: list[int] = []
        self.clumps: list[int] = []
        self.members = np.zeros(0, dtype=int)
        self.member_radii = np.zeros(0)
        self.pmat = -1
        self.rotation = None
        self.sample_steps = 1
        self.last_spheres = None            # (sphere centres, radii) of the last sample whose surface was read

    # ------------------------------------------------------------------ build
    def _setup(self) -> np.ndarray:
        """What the scene does not hold: template, geometry, masses, Rayleigh time. Returns the template's spheres."""
        pr, p = self.preset, self.params
        tpl = load_template(os.path.join(self.study.directory, pr["template"]))
        self.template = tpl
        spheres = np.asarray(tpl["spheres"], dtype=float)
        self.radius = float(spheres[:, 3].min())
        self.drum_r = 0.5 * pr["drum_diameter"]
        self.drum_l = pr["drum_length"]
        self.omega = pr["speed_rpm"] * 2 * math.pi / 60.0
        self.mass = float(tpl["mass"])
        self.rayleigh = rayleigh_time(self.radius, self.study.material["real_density"], p["shear_modulus"],
                                      p["poisson_ratio"])
        self.drum = run_record.Drum(self.drum_r, self.drum_l, self.radius, self.mass, self.omega)
        # Eq. 7's lever: YADE caps the rolling moment at eta * Rmean * |Fn| with Rmean the member radius;
        # 'particle' scales eta by the clump's mean surface distance from its centre of mass / r (EDEM's R_i)
        self.rolling_lever_factor = 1.0
        if pr["rolling_lever"] == "particle":
            self.rolling_lever_factor = mean_surface_lever(spheres[:, :3], spheres[:, 3]) / self.radius
        return spheres

    def _object_mu_r(self) -> float:
        """mu_r of the object-rolling engine (rolling_model 'object' takes rolling_lever 'sphere': no factor)."""
        return float(self.params["rolling_friction"])

    def _jkr_settings(self) -> tuple[float, bool]:
        """(w [J/m^2], hysteresis) of the JKR engine: the preset's convention applied to the run's gamma."""
        return (jkr.work_of_adhesion(float(self.params["interface_energy"]), self.preset["jkr_work"]),
                bool(self.preset["jkr_hysteresis"]))

    def _add_jkr_engine(self) -> None:
        """cohesion_model 'jkr': the Mindlin law without its own adhesion and with neverErase, and the JKR
        engine (yade_scripts.jkr_cohesion) right after the InteractionLoop, every step."""
        w, hysteresis = self._jkr_settings()
        p = self.params
        e = young_from_shear(p["shear_modulus"], p["poisson_ratio"])
        r = max(float(sph[3]) for sph in self.template["spheres"])    # the widest reach of a neck
        jkr_cohesion.configure_scene(w, effective_modulus(e, p["poisson_ratio"], e, p["poisson_ratio"]),
                                     r / 2, 2 * r, hysteresis)
        jkr_cohesion.reset_engines()
        cmd = f"import yade_scripts.jkr_cohesion as _jc; _jc.jkr_step({w!r}, {hysteresis!r}, 'repulsive')"
        contact_model.runner_after_interaction_loop("jkr_cohesion", cmd, 1)
        print(f"drum: cohesion model 'jkr': w = {w:g} J/m^2 ({self.preset['jkr_work']}), "
              f"hysteresis {hysteresis}", flush=True)

    def build(self) -> None:
        t_build = time.time()
        pr, p = self.preset, self.params
        spheres = self._setup()
        tpl = self.template
        O.reset()
        pmat = O.materials.append(contact_model.particle_material(p, self.study.material["real_density"]))
        wmat = O.materials.append(contact_model.wall_material(p, pr.get("wall_friction")))
        self.facets = scene.build_drum(self.drum_r, self.drum_l, wmat, segments=pr["drum_segments"])
        self.pmat = pmat
        O.dt = pr["dt_fraction"] * self.rayleigh
        verlet = pr["verlet_factor"] * self.radius
        matcher = (contact_model.wall_friction_matcher(pmat, wmat, pr["wall_friction"])
                   if pr["wall_friction"] is not None else None)
        p_roll = dict(p, rolling_friction=p["rolling_friction"] * self.rolling_lever_factor)
        if pr["rolling_model"] == "object":      # Eq. 7 on each particle's own rotation; YADE's spring off
            p_roll["rolling_friction"] = 0.0
        O.engines = scene.engines(p_roll, self.radius, self.mass * 9.81, verlet, pr["restitution_convention"],
                                  dt=O.dt, inertia=float(min(tpl["principal_inertia"])), frict_angle=matcher)
        if pr["rolling_model"] == "object":
            contact_model.install_engine(pr, self._object_mu_r())
            print("drum: rolling model 'object': Eq. 7 on each particle's own rotation, R_i per contact", flush=True)
        if pr["cohesion_model"] == "jkr":
            self._add_jkr_engine()
        if pr["tangential_damping"] == "always":
            sliding_damping.install()
        if pr["tangential_damping"] == "capped":
            capped_damping.install(contact_model.damping_ratios(p, pr["restitution_convention"])[1])
        if pr["cap_normal_force"] == "elastic":     # first after the InteractionLoop: later engines read |F_n|
            normal_damping.install(contact_model.damping_ratios(p, pr["restitution_convention"])[0])
        self.rotation = next(e for e in O.engines if e.label == "drum_rotation")
        self.rotation.ids = list(self.facets)
        self.sample_steps = max(1, int(round(pr["sample_interval"] / O.dt)))
        self.clumps = []
        self.fill(spheres)
        self.state.wall_split["build_s"] += time.time() - t_build

    def _bind_members(self) -> None:
        """The member sphere ids of the clumps, in clump order, and their radii [m]."""
        self.members = np.array([k for c in self.clumps for k in O.bodies[c].shape.members.keys()])
        self.member_radii = np.array([O.bodies[int(k)].shape.radius for k in self.members])

    def fill(self, template: np.ndarray) -> None:
        """Random non-overlapping clumps in rounds: what fits by random sequential addition, a short
        settling under gravity, then the rest in the free space above the bed (fixed seed)."""
        pr = self.preset
        n, m = pr["n_particles"], len(template)
        for rnd in range(pr["fill_rounds"]):
            obstacles, z_min = None, None
            if self.clumps:
                pts = scene.sphere_positions(self.members)
                obstacles = np.column_stack([pts, self.member_radii])
                z_min = float(np.percentile(pts[:, 2], 95))
            placed = place_particles(template, n - len(self.clumps), self.drum_r, self.drum_l,
                                     seed=[self.seed, rnd], obstacles=obstacles, z_min=z_min,
                                     max_failures=pr["fill_max_failures"])
            self.clumps += scene.add_clumps(placed.spheres, m, self.pmat, self.mass,
                                            np.asarray(self.template["principal_inertia"]))
            self._bind_members()
            contact_model.use_clump_masses_for_damping()
            print(f"drum: fill round {rnd}: {len(self.clumps)}/{n} clumps ({placed.tries} tries)", flush=True)
            if len(self.clumps) == n:
                return
            O.run(max(1, int(pr["fill_settle_time"] / O.dt)), True)
        raise InputError(f"could place only {len(self.clumps)} of {n} particles in the drum "
                         f"(D={2 * self.drum_r} m, L={self.drum_l} m) in {pr['fill_rounds']} rounds")

    # ------------------------------------------------------------------ checkpoint (yade_scripts/checkpoint.py)
    def identity(self) -> dict:
        """What a checkpoint must match to be resumed: the run's parameters, preset settings and seed."""
        return {"params": {k: float(self.params[k]) for k in PARAM_NAMES}, "run": int(self.params.get("run", 0)),
                "preset": self.preset_name, "preset_settings": self.preset, "seed": self.seed,
                "study": self.study.name}

    def save_checkpoint(self, force: bool = False) -> str | None:
        """Every checkpoint.EVERY_S wall seconds, or now (``force``); the scene file written, or None."""
        if not force and time.time() - self.t_checkpoint < checkpoint.EVERY_S:
            return None
        name = checkpoint.save(self.work, self.identity(), self.state, self.t_wall0)
        self.t_checkpoint = time.time()
        return name

    def resume(self) -> bool:
        """Load the last checkpoint in ``<out>.partial`` if it belongs to this run; False if there is none
        usable (then the caller starts over). Samples after the checkpoint are dropped from timeseries.csv."""
        found = checkpoint.load(self.work, self.identity(), before_load=self._setup)
        if found is None:
            return False
        self.state, wall_s, info = found
        self.rotation = next(e for e in O.engines if e.label == "drum_rotation")
        self.facets = list(self.rotation.ids)
        self.clumps = [b.id for b in O.bodies if b is not None and b.isClump]
        self._bind_members()
        self.sample_steps = max(1, int(round(self.preset["sample_interval"] / O.dt)))
        self.t_wall0 = time.time() - wall_s
        self.state.resumed = list(self.state.resumed) + [{"iter": O.iter, "time": O.time, "phase": self.state.phase,
                                                          "checkpoint_date": info.get("date"),
                                                          "date": run_record.now()}]
        run_record.rewind(self.work, self.state.rows, O.iter)
        jkr_cohesion.reset_engines()        # the JKR engine's contact states rebind from the loaded scene
        if self.preset["rolling_model"] == "object":   # the engine from the settings; held torques are not saved
            contact_model.install_engine(self.preset, self._object_mu_r())
            contact_model.ensure_engine(self.preset, self._object_mu_r())
        print(f"drum: resumed from {info['scene']} (t = {O.time:.3f} s, phase {self.state.phase}, "
              f"{len(self.state.rows)} samples kept)", flush=True)
        return True

    def _enter(self, phase: str) -> float:
        """Start ``phase`` (or continue it after a resume); its start time [s simulated]."""
        if self.state.phase == phase and self.state.phase_t0 is not None:
            return self.state.phase_t0
        self.state.phase, self.state.phase_t0 = phase, O.time
        return O.time

    def run_phases(self) -> None:
        """The phases from the one under way (settle after a fresh build) to the end, or the first failure."""
        steps = {"settle": self.settle, "spinup": self.spin_up, "measure": self.measure}
        for name in PHASES[PHASES.index(self.state.phase):]:
            if self.state.failure is not None:
                return
            steps[name]()

    # ------------------------------------------------------------------ measure
    def sample(self, phase: str) -> dict:
        """Write the frame and measure the sample (analysis.model.run_record); the row, kept unless the
        positions or velocities were not finite."""
        frame = scene.clump_frame(self.clumps)
        q = O.bodies[self.facets[0]].state.ori
        frames_mod.write_frame(self.work, O.iter, O.time, phase, (q[3], q[0], q[1], q[2]), **frame)
        s = run_record.measure_sample(self.drum, self.preset, phase, O.time, O.iter, frame["pos"], frame["vel"],
                                      lambda: (scene.sphere_positions(self.members), self.member_radii),
                                      self._max_overlap)
        if s.failures:
            self._fail(run_record.failure_text(s.failures, O.time))
        self.state.flags += s.flags
        if s.spheres is not None:
            self.last_spheres = s.spheres
        if s.finite:
            self.state.rows.append(s.row)
            run_files.append_timeseries(self.work, s.row)
        return s.row

    def _fail(self, reason: str) -> None:
        """Record a failure (several are joined, none is lost)."""
        self.state.failure = reason if self.state.failure is None else f"{self.state.failure}; {reason}"

    def _max_overlap(self) -> float:
        m = 0.0
        for i in O.interactions:
            if i.isReal:
                m = max(m, i.geom.penetrationDepth)
        return m / self.radius

    def progress(self, phase: str, target_time: float) -> None:
        run_files.write_json_atomic(os.path.join(self.work, "progress.json"), {
            "phase": phase, "time": O.time, "target_time": target_time,
            "wall_s": time.time() - self.t_wall0, "iter": O.iter, "dt": O.dt})

    def run_chunk(self, phase: str, target_time: float) -> dict:
        t0 = time.time()
        O.run(self.sample_steps, True)
        t1 = time.time()
        if self.preset["rolling_model"] == "object":
            tot = self.state.rolling_stats.setdefault(phase, {})
            for k, v in contact_model.engine_for(self.preset, self._object_mu_r()).take_stats().items():
                tot[k] = tot.get(k, 0) + v
        row = self.sample(phase)
        self.progress(phase, target_time)
        self.state.wall_split["engines_s"] += t1 - t0
        self.state.wall_split["sampling_s"] += time.time() - t1
        self.save_checkpoint()
        return row

    # ------------------------------------------------------------------ phases
    def _run_phase(self, phase: str, target_time: float) -> run_record.PhaseEnd | None:
        """Sample ``phase`` (started by :meth:`_enter`) until it ends by its rule (run_record.phase_end; its
        flag recorded) or the run fails (None). ``target_time``: the latest end of the run [s], for progress."""
        t0 = self._enter(phase)
        ke_limit = run_stats.settle_energy_limit(self.mass, len(self.clumps), self.preset)
        while self.state.failure is None:
            row = self.run_chunk(phase, target_time)
            end = run_record.phase_end(phase, row, self.state.rows, O.time, O.time - t0, ke_limit, self.preset)
            if end is not None:
                if end.flag:
                    self.state.flags.append(end.flag)
                return end
        return None

    def settle(self) -> None:
        pr = self.preset
        self._run_phase("settle", pr["settle_max_time"] + pr["spinup_max_time"] + pr["measure_max_time"])
        self.state.t_settled = O.time

    def spin_up(self) -> None:
        pr = self.preset
        self.rotation.angularVelocity = self.omega
        self.state.steady = False
        t0 = self._enter("spinup")
        end = self._run_phase("spinup", t0 + pr["spinup_max_time"] + pr["measure_max_time"])
        self.state.steady = end is not None and end.steady
        self.state.t_steady = O.time

    def measure(self) -> None:
        t0 = self._enter("measure")
        self._run_phase("measure", t0 + self.preset["measure_max_time"])
        self.state.t_end = O.time

    # ------------------------------------------------------------------ record
    def _cohesion_summary(self) -> dict:
        """Which cohesion law ran; for 'jkr' its settings and the engine's contact counts (summed over the
        steps since the process started, or since it resumed)."""
        if self.preset["cohesion_model"] != "jkr":
            return {"model": "mindlin"}
        w, hysteresis = self._jkr_settings()
        return {"model": "jkr", "w": w, "convention": self.preset["jkr_work"], "hysteresis": hysteresis,
                "engine_counts": jkr_cohesion.take_stats()}

    def finish(self, yade_batch: str) -> int:
        """Write the snapshot, the summary (schema drum-run-summary/1) and publish the run folder; the exit
        status: 3 for a failed run, else 0."""
        pr, st = self.preset, self.state
        summary = run_record.run_summary(st.rows, st.flags, st.failure, pr, st.t_settled, st.t_steady, O.time,
                                         st.steady)
        summary.update({
            "schema": run_files.SUMMARY_SCHEMA,
            "run": int(self.params.get("run", 0)), "description": self.params.get("description", ""),
            "preset": self.preset_name, "study": self.study.name, "seed": self.seed,
            "params": {k: float(self.params[k]) for k in PARAM_NAMES},
            "preset_settings": pr, "preset_digest": self.preset_digest,
            "dt": O.dt, "rayleigh_time": self.rayleigh, "steps": O.iter,
            "rolling_lever_factor": self.rolling_lever_factor,
            "n_particles": len(self.clumps), "n_spheres": len(self.members),
            "wall_time_s": time.time() - self.t_wall0,
            "threads": int(os.environ.get("OMP_NUM_THREADS", "1")),
            "yade_version": yade_version(), "host": socket.gethostname(),
            "job": yade_batch,
            "resumed_from": st.resumed,
            "checkpoint_wall_s": st.checkpoint_cost_s,
            "wall_split": st.wall_split_summary(),
            "object_rolling": st.rolling_summary() if pr["rolling_model"] == "object" else None,
            "cohesion": self._cohesion_summary(),
            "sliding_damping": (sliding_damping.engine().take_stats() if pr["tangential_damping"] == "always"
                                else None),
            **({"normal_damping": normal_damping.engine().take_stats()} if pr["cap_normal_force"] == "elastic"
               else {}),
            **({"capped_damping": capped_damping.engine().take_stats()} if pr["tangential_damping"] == "capped"
               else {}),
        })
        if st.failure is None and self.last_spheres is not None:
            # the bed as the last readable sample saw it (analysis.report.runs_figures draws it)
            pts, rad = self.last_spheres
            run_files.write_snapshot(os.path.join(self.work, "snapshot.csv.gz"), pts, rad,
                                     np.repeat(np.arange(len(self.clumps)), len(pts) // len(self.clumps)))
        checkpoint.remove(self.work)
        offsets, radii = scene.member_offsets(self.clumps)
        run_record.record_run(self.work, self.out_dir, summary, st.rows, offsets, radii, self.drum,
                              particle_of_study(self.study, self.template))
        return 0 if summary["status"] != "failed" else 3


def run_from_table(table, yade_batch: str) -> int:
    """Entry called by drum.py with ``yade.params.table``. Returns the process exit status."""
    params = {k: float(getattr(table, k)) for k in PARAM_NAMES}
    params["run"] = int(table.run)
    params["description"] = O.tags["description"] if "description" in O.tags.keys() else f"run{params['run']:02d}"
    study_dir = table.study
    preset = table.preset
    out = table.out or run_folder(study_dir, preset, params["run"])
    validate_params(params, f"run {params['run']}")
    # one seed per run (study seed + run id): replicated design points get independent fills,
    # so the centre replicates measure pure error; a table 'seed' column overrides it
    seed = int(table.seed) or (load_study(study_dir).seed + params["run"])
    measure_time = float(table.measure_time)
    resolved = None           # drum.py alone (no job table): the preset as study.toml has it now (DrumRun)
    if yade_batch:            # a job-table line: the settings its campaign resolved, with the table's digest
        try:
            resolved = read_preset_file(study_dir, preset, str(table.preset_digest or ""))
        except InputError as exc:
            print(f"drum: refused: {exc}", file=sys.stderr, flush=True)
            return 2
    if run_files.is_complete(out):
        print(f"drum: {out} already complete, nothing to do")
        return 0
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    if try_lock(out + ".lock") is None:     # held until the process ends, however it ends
        print(f"drum: {out} is being computed by another process; not starting a second copy", file=sys.stderr)
        return 4
    if run_files.is_complete(out):          # published by another job between the first check and the lock
        print(f"drum: {out} already complete, nothing to do")
        return 0
    run = DrumRun(params, study_dir, preset, out, seed, measure_time, resolved)
    if not run.resume():
        run_files.start_work_dir(run.work)
        run.build()
        run.save_checkpoint(force=True)     # the fill is the slowest part to redo
    print(f"drum: run {params['run']} preset {preset}: {len(run.clumps)} clumps, dt={O.dt:.3g} s, "
          f"sample every {run.sample_steps} steps", flush=True)
    run.run_phases()
    return run.finish(yade_batch)
