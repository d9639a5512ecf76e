"""Replay a finished run's frames as ParaView files with YADE's own VTK writer (a YADE script).

    yade_scripts/yade_job.py -x yade_scripts/replay_vtk.py RUN_DIR OUT_DIR [PHASE] [EVERY]

RUN_DIR: a finished run folder with frames.npz (analysis.study.frames). Rebuilds the run's drum (the same facets)
and its clumps, then for every EVERY-th frame of PHASE (default 'measure', EVERY 1; PHASE 'all' for every
phase) puts each clump and member sphere where the frame has it (member velocity v + omega x r), turns the
drum's facets to the frame's orientation, and records the scene with YADE's VTKRecorder (compressed XML):
OUT_DIR/run-spheres.<k>.vtu (point arrays radii, id, clumpId, linVelVec, angVelVec, linVelLen, angVelLen) and
run-facets.<k>.vtu,
plus run-spheres.pvd and run-facets.pvd, ParaView collections with each frame's simulated time [s].
Nothing is simulated: no engine but the recorder runs. SI units.
"""
import json
import os
import sys

import numpy as np
from yade import O, Quaternion, Vector3, VTKRecorder, utils

from analysis.study import frames as frames_mod
from analysis.study.run_files import read_summary, write_text_atomic
from yade_scripts import contact_model, scene


def _quat(q) -> Quaternion:
    """YADE quaternion from (w, x, y, z)."""
    return Quaternion(float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _pvd(path: str, files: list[str], times: list[float]) -> None:
    rows = "\n".join(f'  <DataSet timestep="{t:.6g}" part="0" file="{os.path.basename(f)}"/>' for f, t in zip(files, times))
    write_text_atomic(path, '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n'
                      f"{rows}\n</Collection>\n</VTKFile>\n")


def main(run_dir: str, out: str, phase: str = "measure", every: int = 1) -> int:
    summary = read_summary(run_dir)
    if summary is None:
        print(f"replay_vtk: {run_dir}: not a finished run (no valid summary.json)", file=sys.stderr)
        return 2
    fr = frames_mod.read_frames(run_dir)
    idx = np.arange(fr.n_frames) if phase == "all" else fr.in_phase(phase)
    idx = idx[::max(1, every)]
    pr = summary["preset_settings"]
    os.makedirs(out, exist_ok=True)
    O.reset()
    mat = O.materials.append(contact_model.wall_material(dict(summary["params"]), compensate=False))
    facets = scene.build_drum(0.5 * pr["drum_diameter"], pr["drum_length"], mat, segments=pr["drum_segments"])
    f0 = [(Vector3(O.bodies[f].state.pos), Quaternion(O.bodies[f].state.ori)) for f in facets]
    # the drum turned about the axis through the origin: its turn since the build is frame q times q(facet 0 at build)^-1
    built0 = f0[0][1]
    centres = frames_mod.sphere_centres(fr.pos[0], fr.quat[0], fr.member_offsets)
    n, m = fr.member_offsets.shape[:2]
    clumps = []
    for c in range(n):
        members = [O.bodies.append(utils.sphere(tuple(centres[c * m + k]), float(fr.member_radii[c, k]), material=mat))
                   for k in range(m)]
        clumps.append((O.bodies.clump(members), members))
    O.engines = [VTKRecorder(fileName=os.path.join(out, "run-"), recorders=["spheres", "velocity", "facets", "ids",
                                                                           "clumpId"], compress=True, iterPeriod=1)]
    files_s, files_f, times = [], [], []
    for k in idx:
        k = int(k)
        pts = frames_mod.sphere_centres(fr.pos[k], fr.quat[k], fr.member_offsets)
        for c, (cid, members) in enumerate(clumps):
            st = O.bodies[cid].state
            x, v, w = Vector3(*map(float, fr.pos[k, c])), Vector3(*map(float, fr.vel[k, c])), Vector3(*map(float, fr.angvel[k, c]))
            st.pos, st.ori, st.vel, st.angVel = x, _quat(fr.quat[k, c]), v, w
            for j, mid in enumerate(members):
                p = Vector3(*map(float, pts[c * m + j]))
                ms = O.bodies[mid].state
                ms.pos, ms.vel, ms.angVel = p, v + w.cross(p - x), w
        turn = _quat(fr.drum_quat[k]) * built0.conjugate()
        for fid, (p0, q0) in zip(facets, f0):
            O.bodies[fid].state.pos = turn * p0
            O.bodies[fid].state.ori = turn * q0
        it = O.iter
        O.step()
        files_s.append(os.path.join(out, f"run-spheres.{it}.vtu"))
        files_f.append(os.path.join(out, f"run-facets.{it}.vtu"))
        times.append(float(fr.time[k]))
    _pvd(os.path.join(out, "run-spheres.pvd"), files_s, times)
    _pvd(os.path.join(out, "run-facets.pvd"), files_f, times)
    size = sum(os.path.getsize(f) for f in files_s + files_f if os.path.exists(f))
    info = {"run": summary["run"], "preset": summary["preset"], "phase": phase, "every": every, "frames": len(idx),
            "bytes": size, "spheres": int(n * m), "facets": len(facets)}
    write_text_atomic(os.path.join(out, "replay_vtk.json"), json.dumps(info, indent=1) + "\n")
    print(f"replay_vtk: {len(idx)} frames of {run_dir} -> {out} ({size / 1e6:.1f} MB)", flush=True)
    return 0


ARGS = sys.argv[1:]
if len(ARGS) < 2 or (len(ARGS) > 3 and not ARGS[3].isdigit()):
    print("usage: yade_scripts/yade_job.py -x yade_scripts/replay_vtk.py RUN_DIR OUT_DIR [PHASE] [EVERY]", file=sys.stderr)
    sys.exit(2)
sys.exit(main(ARGS[0], ARGS[1], ARGS[2] if len(ARGS) > 2 else "measure", int(ARGS[3]) if len(ARGS) > 3 else 1))
