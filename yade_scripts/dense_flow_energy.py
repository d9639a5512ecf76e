"""Where the energy goes in a dense flow, by restitution (runs inside YADE): the smoke preset's small drum (40 acerola
clumps, D 0.05 m, 25 rpm; DrumRun builds and fills it as a CCD run does), at mu_s 0.8, mu_r 0.2, G 9 MPa, no
cohesion, e 0.2, 0.5 and 0.8.

After 0.25 s of settling and 0.5 s of rotation (--spin), a window of 0.3 s (--window) records, every 5th step: the power the turning wall
puts into the bed, -(F.v + T.omega) summed over the facets; the rolling moment's dissipation, -M.(omega2 - omega1)
summed over the contacts (YADE's law puts -M on body 1 and +M on body 2 and tracks no rolling energy); and, from the
law's own trackers (calcEnergy), the normal damping, shear damping and friction. Kinetic and potential energy
at the window's ends close the balance. Granular temperature proxy: the clumps' mean kinetic energy of their
motion relative to the drum's rigid rotation (40 clumps resolve no local mean flow), translational and rotational.

``python3 -m yade_scripts.dense_flow_energy [--out FILE]``: studies/acerola_ccd/measurements/dense_flow_energy.json
(not timed on an idle machine; one level took over 20 min at load 12-18 on the 2 shared cores).
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yade.config
from yade import O, PyRunner, Vector3

from analysis.study.run_files import write_text_atomic
from yade_scripts import capped_damping, contact_model as cm, drum_run, sliding_damping
from yade_scripts.oblique_impact import machine

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "studies/acerola_ccd/measurements/dense_flow_energy.json"
PARAMS = {"shear_modulus": 9.0e6, "static_friction": 0.8, "rolling_friction": 0.2, "interface_energy": 0.0,
          "poisson_ratio": 0.25}
E_LEVELS = (0.2, 0.5, 0.8)
SETTLE, SPIN, WINDOW = 0.25, 0.5, 0.3      # simulated seconds
TICK_EVERY = 5      # steps between samples of the wall power and rolling dissipation (each sample weighs TICK_EVERY dt)
SEED = 20261224

_ACC: dict = {}


def _tick() -> None:
    """After NewtonIntegrator, every TICK_EVERY steps: wall power and rolling dissipation of this step's forces,
    counted for TICK_EVERY steps (a sampled time integral: a Python walk every step costs more than the step)."""
    dt = O.dt * TICK_EVERY
    p_in = 0.0
    for fid in _ACC["facets"]:
        st = O.bodies[fid].state
        p_in -= O.forces.f(fid).dot(st.vel) + O.forces.t(fid).dot(st.angVel)
    roll = 0.0
    for i in O.interactions:
        if not i.isReal:
            continue
        m = i.phys.momentBend + i.phys.momentTwist
        w1 = O.bodies[_ACC["owner"].get(i.id1, i.id1)].state.angVel
        w2 = O.bodies[_ACC["owner"].get(i.id2, i.id2)].state.angVel
        roll -= m.dot(w2 - w1)
    _ACC["wall_work"] += p_in * dt
    _ACC["rolling"] += roll * dt
    _ACC["samples"] += 1


def _energies(clumps, omega: float) -> dict:
    """Kinetic, potential (gravity along -z) and the relative-to-rigid-rotation kinetic energies of the clumps."""
    ke = pe = rel_t = rel_r = 0.0
    w_drum = Vector3(0.0, omega, 0.0)
    for c in clumps:
        st = O.bodies[c].state
        w_local = st.ori.conjugate() * st.angVel
        rot = 0.5 * sum(st.inertia[k] * w_local[k] ** 2 for k in range(3))
        ke += 0.5 * st.mass * st.vel.squaredNorm() + rot
        pe += st.mass * 9.81 * st.pos[2]
        dv = st.vel - w_drum.cross(st.pos)
        rel_t += 0.5 * st.mass * dv.squaredNorm()
        dw = st.ori.conjugate() * (st.angVel - w_drum)
        rel_r += 0.5 * sum(st.inertia[k] * dw[k] ** 2 for k in range(3))
    n = len(clumps)
    return {"kinetic": ke, "potential": pe, "rel_trans_per_clump": rel_t / n, "rel_rot_per_clump": rel_r / n}


def run(e: float, workdir: str, spin: float = SPIN, window: float = WINDOW, tangential_damping: str = "stick") -> dict:
    """One level; ``tangential_damping`` 'always': with the sliding-damping engine (its dissipation reported as a
    share of its own, "sliding_damping"); 'capped': with the capped-damping engine (its damping and sliding friction
    as "capped_damping" and "capped_friction"; the law then neither damps the shear nor caps)."""
    params = dict(PARAMS, restitution=e)
    dr = drum_run.DrumRun(params, str(ROOT / "studies/acerola_ccd"), "smoke", str(Path(workdir) / f"e{e}"), SEED)
    dr.preset = dict(dr.preset, tangential_damping=tangential_damping)
    dr.build()
    law = cm.scene_law()
    O.trackEnergy = True
    law.calcEnergy = True
    O.run(max(1, int(SETTLE / O.dt)), True)
    dr.rotation.angularVelocity = dr.omega
    O.run(max(1, int(spin / O.dt)), True)
    owner = {}
    for c in dr.clumps:
        for mid in O.bodies[c].shape.members.keys():
            owner[mid] = c
    _ACC.clear()
    _ACC.update(facets=list(dr.facets), owner=owner, wall_work=0.0, rolling=0.0, samples=0)
    trackers = ("normDampDissip", "shearDampDissip", "frictionDissipation")
    before = {k: getattr(law, k) for k in trackers}
    e0 = _energies(dr.clumps, dr.omega)
    sliding_damping.engine().take_stats()
    if tangential_damping == "capped":
        capped_damping.engine().take_stats()
    O.engines = O.engines + [PyRunner(command="import yade_scripts.dense_flow_energy as d; d._tick()", iterPeriod=TICK_EVERY)]
    t_wall = time.time()
    n = max(1, int(window / O.dt))
    samples = []
    for _ in range(10):
        O.run(n // 10, True)
        samples.append(_energies(dr.clumps, dr.omega))
    e1 = samples[-1]
    span = (n // 10) * 10 * O.dt
    out = {k: getattr(law, k) - before[k] for k in trackers}
    out["rolling"] = _ACC["rolling"]
    if tangential_damping == "always":
        trackers = trackers + ("sliding_damping",)
        out["sliding_damping"] = sliding_damping.engine().take_stats()["dissipated_J"]
    elif tangential_damping == "capped":
        trackers = trackers + ("capped_damping", "capped_friction")
        stats = capped_damping.engine().take_stats()
        out["capped_damping"], out["capped_friction"] = stats["dissipated_J"], stats["friction_J"]
    out["wall_work"] = _ACC["wall_work"]
    out["delta_kinetic"] = e1["kinetic"] - e0["kinetic"]
    out["delta_potential"] = e1["potential"] - e0["potential"]
    out["dissipated_by_balance"] = out["wall_work"] - out["delta_kinetic"] - out["delta_potential"]
    tracked = sum(out[k] for k in trackers) + out["rolling"]
    return {"e": e, "tangential_damping": tangential_damping, "window_s": span, "samples": _ACC["samples"], "dt": O.dt,
            "wall_time_s": round(time.time() - t_wall, 1),
            "energies_J": out, "tracked_over_balance": tracked / out["dissipated_by_balance"],
            "shares_of_balance": {k: out[k] / out["dissipated_by_balance"] for k in trackers + ("rolling",)},
            "power_W": out["dissipated_by_balance"] / span,
            "granular_temperature_proxy_J": {
                "translational": float(np.mean([s["rel_trans_per_clump"] for s in samples])),
                "rotational": float(np.mean([s["rel_rot_per_clump"] for s in samples]))}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--e", type=float, action="append", help="restitution level(s) to run (default: all three)")
    ap.add_argument("--spin", type=float, default=SPIN, help=f"simulated s of rotation before the window (default {SPIN})")
    ap.add_argument("--window", type=float, default=WINDOW, help=f"simulated s of the measuring window (default {WINDOW})")
    ap.add_argument("--tangential-damping", choices=("stick", "always", "capped"), default="stick",
                    help="'always': with the sliding-damping engine, 'capped': with the capped-damping engine "
                         "(preset key tangential_damping)")
    ap.add_argument("--merge", type=Path, nargs="+", help="merge these outputs (one level each) into --out, run nothing")
    args = ap.parse_args(argv)
    for name in ("spin", "window"):
        v = getattr(args, name)
        if not (v > 0 and v < 60):
            print(f"dense_flow_energy: --{name} {v!r}: must be a number of simulated seconds in (0, 60)", file=sys.stderr)
            return 2
    if args.merge:
        parts = [json.loads(p.read_text()) for p in args.merge]
        data = dict(parts[0], rows=sorted((r for p in parts for r in p["rows"]), key=lambda r: r["e"]))
        write_text_atomic(str(args.out), json.dumps(data, indent=1) + "\n")
        return 0
    # the PyRunner's command imports this module by name: under -m that would be a second copy without _ACC
    sys.modules.setdefault("yade_scripts.dense_flow_energy", sys.modules[__name__])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for e in args.e or E_LEVELS:
            rows.append(run(e, tmp, args.spin, args.window, args.tangential_damping))
            print(f"dense_flow_energy: e = {e}: {rows[-1]['shares_of_balance']}", flush=True)
    data = {"about": "energy budget of the smoke drum's dense flow by restitution (yade_scripts.dense_flow_energy; "
                     "docs/contact_model.md section 8.1)",
            "yade_version": str(yade.config.version),
            "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"),
            "machine": machine(), "params": PARAMS, "preset": "smoke", "seed": SEED,
            "phases_s": {"settle": SETTLE, "spin_up": args.spin, "window": args.window}, "tick_every_steps": TICK_EVERY, "rows": rows}
    write_text_atomic(str(args.out), json.dumps(data, indent=1) + "\n")
    print(f"dense_flow_energy: -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
