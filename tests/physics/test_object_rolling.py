"""Eq. 7 on the particle's own rotation (contact_model.ObjectRolling) against closed forms and against its oracle.

A sphere, and a two-sphere clump (on a frictionless floor: its contacts are off the spin axis), resting on
the floor facet and spun about the vertical: YADE's own law (rolling spring off, no twist) gives no torque
then, and the only one is Eq. 7's: the spin decays linearly at mu_r sum(R_i Fn_i) / I_z, with R_i the
contact's distance from the particle's centre of mass. At rest it must stay at rest (no chatter). The engine
runs at the intervals (hold, demand) of the presets: (10, 10) paper_object_rolling, (1, 1)
paper_object_every_step, (1, 10) paper_eq7, and (5, 10), which no preset uses. Against the oracle
(object_rolling_oracle.py, the two engines the presets ran before this one): the same spins, step by step.
"""
import math

import numpy as np
import pytest

yade = pytest.importorskip("yade")
import builtins  # noqa: E402

from yade import Matrix3, O, PyRunner, utils  # noqa: E402

import object_rolling_oracle as oracle  # noqa: E402
from yade_scripts import contact_model as cm  # noqa: E402
from yade_scripts import scene  # noqa: E402
from yade_scripts import single_contact as sc  # noqa: E402

MU_R = 0.125
R = sc.RADIUS
INTERVALS = [(1, 1), (10, 10), (1, 10), (5, 10)]


def _settings(hold: int, demand: int) -> dict:
    return {"object_rolling_hold": hold, "object_rolling_demand": demand}


def _scene(static_friction: float = 0.5, hold: int | None = 1, demand: int = 1):
    """The floor scene, with the engine at (hold, demand) (hold None: no engine); (material, floor id)."""
    p = sc.params(rolling_friction=0.0, interface_energy=0.0,      # YADE's rolling spring off
                  static_friction=static_friction)
    mat, wall = sc.scene(p, "exact", gravity=(0, 0, -9.81), dt_fraction=0.2)
    if hold is not None:
        cm.install_engine(_settings(hold, demand), MU_R)
    return mat, sc.floor(wall)


def _spin_decay(body: int, w0: float, steps: int) -> float:
    _spin(body, (0, 0, w0))
    t0 = O.time
    O.run(steps, True)
    return (w0 - O.bodies[body].state.angVel[2]) / (O.time - t0)


def _spin(body: int, w) -> None:
    """Set a spin (an aspherical body is integrated through its angular momentum: set both)."""
    st = O.bodies[body].state
    st.angVel = w
    if O.bodies[body].isClump:
        rot = st.ori.toRotationMatrix()
        inertia = rot * Matrix3(st.inertia[0], 0, 0, 0, st.inertia[1], 0, 0, 0, st.inertia[2]) * rot.transpose()
        st.angMom = inertia * st.angVel


def _inertia_z(body: int) -> float:
    st = O.bodies[body].state
    rot = st.ori.toRotationMatrix()
    return sum(rot[2, k] ** 2 * st.inertia[k] for k in range(3))


@pytest.mark.parametrize("hold,demand", INTERVALS)
def test_sphere_spin_decays_at_mu_r_r_fn_over_i(hold, demand):
    """Held for 10 steps, recomputed every step, or applied every step from a demand 10 steps old: the same decay."""
    mat, floor = _scene(hold=hold, demand=demand)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(3000, True)
    fn = O.interactions[floor, s].phys.normalForce.norm()
    assert fn == pytest.approx(O.bodies[s].state.mass * 9.81, rel=1e-3)
    rate = _spin_decay(s, 5.0, 100)                                # stays > 0 over these steps
    assert rate == pytest.approx(MU_R * R * fn / O.bodies[s].state.inertia[2], rel=2e-3)


@pytest.mark.parametrize("hold,demand", INTERVALS)
def test_clump_spin_uses_the_distance_from_the_clump_centre_and_stops_without_chatter(hold, demand):
    """The lever is the contact's distance from the clump's centre; the engine's totals record the torque it
    applied within the demand."""
    mat, floor = _scene(static_friction=0.0, hold=hold, demand=demand)   # off-axis contacts: Coulomb would brake it too
    cid, members = O.bodies.appendClumped([utils.sphere((-R, 0, R * 0.999), R, material=mat),
                                           utils.sphere((R, 0, R * 0.999), R, material=mat)])
    O.run(4000, True)
    fns = [O.interactions[floor, m].phys.normalForce.norm() for m in members]
    mass = O.bodies[cid].state.mass
    assert sum(fns) == pytest.approx(mass * 9.81, rel=1e-3)
    lever = math.hypot(R, R)                                       # contact below a member: (+-r, 0, -r) from the centre
    cm.engine_for(_settings(hold, demand), MU_R).take_stats()
    rate = _spin_decay(cid, 3.0, 60)
    assert rate == pytest.approx(MU_R * lever * sum(fns) / _inertia_z(cid), rel=5e-3)
    O.run(4000, True)                                              # long enough to stop
    assert abs(O.bodies[cid].state.angVel[2]) < 1e-3
    rec = cm.engine_for(_settings(hold, demand), MU_R).take_stats()
    assert rec["calls"] == (60 + 4000) // hold and 0 < rec["applied_Nm"] <= rec["demanded_Nm"]


def test_a_changed_body_count_binds_the_engine_again():
    """Bodies appended after the engine bound (the fill's rounds do so): the torque goes to the clump, as computed
    from the scene itself, not to whatever the old map named."""
    mat, floor = _scene(static_friction=0.0)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(10, True)                                          # bound: floor facet + 1 sphere
    O.bodies.erase(s)
    cid, members = O.bodies.appendClumped([utils.sphere((-R, 0, R * 0.999), R, material=mat),
                                           utils.sphere((R, 0, R * 0.999), R, material=mat)])
    O.run(4000, True)
    fns = [O.interactions[floor, m].phys.normalForce.norm() for m in members]
    rate = _spin_decay(cid, 3.0, 60)
    assert rate == pytest.approx(MU_R * math.hypot(R, R) * sum(fns) / _inertia_z(cid), rel=5e-3)


@pytest.mark.parametrize("steps_after_save", [20, 0])
def test_the_engine_binds_again_after_the_scene_is_replaced(tmp_path, steps_after_save):
    """A scene replaced by one with the same number of bodies (a resume's O.load) is bound again: the torque
    goes to the new scene's particle, not to the old scene's state; also when it is loaded at the very iteration
    it was saved at (same body count, same iteration: only the scene object itself tells the two apart)."""
    mat, floor = _scene(static_friction=0.0, hold=1, demand=10)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(3000, True)
    path = str(tmp_path / "rebind.yade")
    O.save(path)
    if steps_after_save:                 # (O.run(0) would run for ever)
        O.run(steps_after_save, True)
    O.load(path)
    assert not cm.engine_for(_settings(1, 10), MU_R).bound()
    fn = O.interactions[floor, s].phys.normalForce.norm()
    rate = _spin_decay(s, 5.0, 100)
    assert rate == pytest.approx(MU_R * R * fn / O.bodies[s].state.inertia[2], rel=2e-3)


def test_a_resume_rebuilds_the_engine_from_the_settings_and_restores_held_torques(tmp_path):
    """What drum_run.resume does after loading a checkpoint: install_engine sets the saved PyRunner's command and
    period from the settings (a scene saved with an older command runs the engine of today's settings) and keeps
    its schedule; ensure_engine binds the engine and, with hold > 1, applies the held torques at once (O.save
    does not keep permanent torques): -min(D, I |omega| / (hold dt)) omega/|omega| with D = mu_r r Fn."""
    mat, floor = _scene(static_friction=0.0, hold=None)
    O.engines = O.engines[:3] + [PyRunner(command="pass", iterPeriod=3, label="object_rolling")] + O.engines[3:]
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(3000, True)
    O.bodies[s].state.angVel = (0, 0, 5.0)
    path = str(tmp_path / "resume.yade")
    O.save(path)
    O.load(path)
    settings = _settings(10, 10)
    runner = cm.install_engine(settings, MU_R)
    assert runner.command == cm.rolling_command(settings, MU_R) and runner.iterPeriod == 10
    assert [e.label for e in O.engines].count("object_rolling") == 1 and runner.iterLast == 2997
    eng = cm.ensure_engine(settings, MU_R)
    assert eng.bound() and eng.calls == 1
    contact, st = O.interactions[floor, s], O.bodies[s].state
    lever = (contact.geom.contactPoint - st.pos).norm()            # r less half the overlap
    want = min(MU_R * lever * contact.phys.normalForce.norm(), st.inertia[2] * 5.0 / (10 * O.dt))
    O.run(1, True)                     # (a loaded scene's O.forces reads 0 until its first step; the runner waits)
    assert runner.iterLast == 2997 and O.forces.permT(s)[2] == pytest.approx(-want, rel=1e-12)
    assert cm.ensure_engine(settings, MU_R) is eng and eng.calls == 1      # bound: nothing more
    cm.engine_for(_settings(1, 10), MU_R)                                   # another engine: the held torque goes
    assert tuple(O.forces.permT(s)) == (0, 0, 0)


def test_bad_intervals_are_refused():
    for hold, demand in ((0, 10), (3, 10), (1, 0), (True, 1), (1.5, 3)):
        with pytest.raises(ValueError, match="multiple of hold"):
            cm.ObjectRolling(MU_R, hold, demand)


# ---- against the oracle: the two engines the presets ran before this one ----------------------------------
ORACLES = {  # (hold, demand): (the old engine's PyRunner command, its iterPeriod)
    (10, 10): ("oracle.apply_object_rolling_torques({mu_r}, O.dt, 10)", 10),     # paper_object_rolling
    (1, 1): ("oracle.apply_object_rolling_torques({mu_r}, O.dt, 1)", 1),         # paper_object_every_step
    (1, 10): ("held_demand(O.dt)", 1),                                           # paper_eq7
}
SPIN_TOL = 1e-10     # largest |omega difference| over the run, relative to the largest |omega| (measured 2e-15 to 5e-14)


def _bed() -> list[int]:
    """Five clumps (two- and three-sphere) settled without the engine in a small drum (D 24 mm, 12 mm long): three on
    its floor, two (three-sphere) on them; their ids."""
    p = sc.params(rolling_friction=0.0, interface_energy=0.0, static_friction=0.3)
    mat, wall = sc.scene(p, "exact", gravity=(0, 0, -9.81), dt_fraction=0.2)
    scene.build_drum(0.012, 0.012, wall, segments=24)
    z1 = -0.012 + 2.0 * R
    ids = []
    for x, z, top in ((-2.2 * R, z1, False), (0.0, z1, False), (2.2 * R, z1, False),
                      (-1.1 * R, z1 + 2.2 * R, True), (1.1 * R, z1 + 2.2 * R, True)):
        centres = [(x, -0.6 * R, z), (x, 0.6 * R, z)] + ([(x, 0.0, z + 0.9 * R)] if top else [])
        spheres = [utils.sphere(c, R, material=mat, mask=scene.PARTICLE_MASK) for c in centres]
        ids.append(O.bodies.appendClumped(spheres)[0])
    O.run(3000, True)
    return ids


def _spins_with(runner: PyRunner, ids: list[int], steps: int) -> np.ndarray:
    """From the settled bed: spins set, the rolling engine's PyRunner in, then the spins after each step."""
    O.loadTmp("object_rolling_bed")
    O.engines = O.engines[:3] + [runner] + O.engines[3:]
    for k, cid in enumerate(ids):
        _spin(cid, (3.0 * k, 2.0 - k, 20.0 - 3.0 * k))
    out = []
    for _ in range(steps):
        O.step()
        out.append([tuple(O.bodies[c].state.angVel) for c in ids])
    return np.array(out)


@pytest.mark.parametrize("hold,demand", sorted(ORACLES))
def test_the_engine_gives_the_old_engines_spins(hold, demand):
    """From one settled bed of five clumps touching the drum and each other, spun in all directions: 300 steps
    with the old engine of these intervals, then with ObjectRolling; the spins after every step agree within
    SPIN_TOL of the largest spin (rounding only: the torque's formula differs by the order of its operations), the
    torques applied and demanded in total within 1e-9, the updates at the cap exactly."""
    ids = _bed()
    between = [i for i in O.interactions.all(True) if O.bodies[i.id1].isClumpMember and O.bodies[i.id2].isClumpMember]
    assert len({O.bodies[i.id1].clumpId for i in between} | {O.bodies[i.id2].clumpId for i in between}) >= 4
    O.saveTmp("object_rolling_bed")
    command, period = ORACLES[(hold, demand)]
    builtins.oracle = oracle                                      # PyRunner commands run in builtins' scope
    builtins.held_demand = oracle.HeldDemand(MU_R, demand)
    oracle.take_stats()
    old = _spins_with(PyRunner(command=command.format(mu_r=MU_R), iterPeriod=period), ids, 300)
    old_stats = oracle.take_stats()
    settings = _settings(hold, demand)
    cm.engine_for(settings, MU_R).take_stats()
    new = _spins_with(PyRunner(command=cm.rolling_command(settings, MU_R), iterPeriod=hold), ids, 300)
    new_stats = cm.engine_for(settings, MU_R).take_stats()
    assert np.abs(new - old).max() <= SPIN_TOL * np.abs(old).max()
    assert new_stats["calls"] == old_stats["calls"] == 300 // hold
    for k in ("applied_Nm", "demanded_Nm"):
        assert new_stats[k] == pytest.approx(old_stats[k], rel=1e-9) and new_stats[k] > 0
    assert new_stats["capped"] == old_stats["capped"] > 0


def test_edems_uncapped_torque_reverses_a_slow_spin_instead_of_stopping_it():
    """object_rolling_cap = 'none' (EDEM's constant torque as it reads): a fast spin decays at the same
    mu_r R Fn / I as with the cap; once slow, the full torque reverses the spin at every step, a chatter about
    zero of amplitude at most D dt / I, where the capped engine ('stop') holds the sphere at rest."""
    p = sc.params(rolling_friction=0.0, interface_energy=0.0, static_friction=0.5)
    mat, wall = sc.scene(p, "exact", gravity=(0, 0, -9.81), dt_fraction=0.2)
    floor = sc.floor(wall)
    settings = {"object_rolling_hold": 1, "object_rolling_demand": 1, "object_rolling_cap": "none"}
    cm.install_engine(settings, MU_R)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(3000, True)
    fn = O.interactions[floor, s].phys.normalForce.norm()
    inertia = O.bodies[s].state.inertia[2]
    assert _spin_decay(s, 5.0, 100) == pytest.approx(MU_R * R * fn / inertia, rel=2e-3)
    step = MU_R * R * fn * O.dt / inertia                          # the spin one step of full torque removes
    _spin(s, (0, 0, 0.3 * step))
    cm.engine_for(settings, MU_R).take_stats()
    w = []
    for _ in range(40):
        O.run(1, True)
        w.append(O.bodies[s].state.angVel[2])
    w = np.array(w)
    assert np.all(np.abs(w) <= 1.001 * step) and np.abs(w).max() > 0.3 * step   # bounded, and not at rest
    assert np.sum(np.diff(np.sign(w)) != 0) >= 20                              # it reverses, step after step
    rec = cm.engine_for(settings, MU_R).take_stats()
    assert rec["calls"] == 40 and rec["capped"] == 40          # every update would have been capped: all reverse
    assert rec["applied_Nm"] == pytest.approx(rec["demanded_Nm"], rel=1e-9)    # the full torque, every time


def test_a_bad_cap_is_refused():
    with pytest.raises(ValueError, match="cap 'half'"):
        cm.ObjectRolling(MU_R, 1, 1, cap="half")
