"""Eq. 7 on the particle's own rotation (contact_model.apply_object_rolling_torques) against closed forms.

A sphere, and a two-sphere clump (on a frictionless floor: its contacts are off the spin axis), resting on
the floor facet and spun about the vertical: YADE's own law (rolling spring off, no twist) gives no torque
then, and the only one is Eq. 7's: the spin decays linearly at mu_r sum(R_i Fn_i) / I_z, with R_i the
contact's distance from the particle's centre of mass. At rest it must stay at rest (no chatter).
"""
import math

import pytest

yade = pytest.importorskip("yade")
import builtins  # noqa: E402

from yade import O, PyRunner, utils  # noqa: E402

from yade_scripts import contact_model as cm  # noqa: E402
from yade_scripts import single_contact as sc  # noqa: E402

MU_R = 0.125
R = sc.RADIUS


def _scene(static_friction: float = 0.5, every: int = 1, demand_every: int | None = None):
    """demand_every: None = the reference engine (apply_object_rolling_torques, held ``every`` steps);
    K = ObjectRolling (torques every step, demand every K steps)."""
    p = sc.params(rolling_friction=0.0, interface_energy=0.0,      # YADE's rolling spring off
                  static_friction=static_friction)
    mat, wall = sc.scene(p, "exact", gravity=(0, 0, -9.81), dt_fraction=0.2)
    builtins.cm = cm                                               # PyRunner commands run in builtins' scope
    command = (f"cm.apply_object_rolling_torques({MU_R}, O.dt, {every})" if demand_every is None
               else f"cm.object_rolling_step({MU_R}, O.dt, {demand_every})")
    O.engines = O.engines[:3] + [PyRunner(command=command, iterPeriod=every if demand_every is None else 1)] \
        + O.engines[3:]
    return mat, sc.floor(wall)


def _spin_decay(body: int, w0: float, steps: int) -> float:
    O.bodies[body].state.angVel = (0, 0, w0)
    if O.bodies[body].isClump:                  # aspherical bodies are integrated through their angular momentum
        O.bodies[body].state.angMom = (0, 0, _inertia_z(body) * w0)
    t0 = O.time
    O.run(steps, True)
    return (w0 - O.bodies[body].state.angVel[2]) / (O.time - t0)


def _inertia_z(body: int) -> float:
    st = O.bodies[body].state
    rot = st.ori.toRotationMatrix()
    return sum(rot[2, k] ** 2 * st.inertia[k] for k in range(3))


@pytest.mark.parametrize("every,demand_every", [(1, None), (10, None), (1, 1), (1, 10)])
def test_sphere_spin_decays_at_mu_r_r_fn_over_i(every, demand_every):
    """every = 10: a permanent torque refreshed every 10 steps gives the same decay; demand_every: the split
    engine (ObjectRolling: torques every step, Eq. 7's demand every K steps) too."""
    mat, floor = _scene(every=every, demand_every=demand_every)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(3000, True)
    fn = O.interactions[floor, s].phys.normalForce.norm()
    assert fn == pytest.approx(O.bodies[s].state.mass * 9.81, rel=1e-3)
    rate = _spin_decay(s, 5.0, 100)                                # stays > 0 over these steps
    assert rate == pytest.approx(MU_R * R * fn / O.bodies[s].state.inertia[2], rel=2e-3)


@pytest.mark.parametrize("every,bound,demand_every", [(1, False, None), (10, False, None), (10, True, None),
                                                     (1, False, 1), (1, False, 10)])
def test_clump_spin_uses_the_distance_from_the_clump_centre_and_stops_without_chatter(every, bound, demand_every):
    """bound: the sphere -> particle map of cm.bind_particles (the drum's fast path) gives the same decay;
    demand_every: the split engine, whose totals record the torque it applied within the demand."""
    cm.take_object_rolling_stats()
    mat, floor = _scene(static_friction=0.0, every=every, demand_every=demand_every)   # off-axis contacts: Coulomb friction would brake it too
    cid, members = O.bodies.appendClumped([utils.sphere((-R, 0, R * 0.999), R, material=mat),
                                           utils.sphere((R, 0, R * 0.999), R, material=mat)])
    if bound:
        assert cm.bind_particles() == 2
    O.run(4000, True)
    fns = [O.interactions[floor, m].phys.normalForce.norm() for m in members]
    mass = O.bodies[cid].state.mass
    assert sum(fns) == pytest.approx(mass * 9.81, rel=1e-3)
    lever = math.hypot(R, R)                                       # contact below a member: (+-r, 0, -r) from the centre
    rate = _spin_decay(cid, 3.0, 60)
    assert rate == pytest.approx(MU_R * lever * sum(fns) / _inertia_z(cid), rel=5e-3)
    O.run(4000, True)                                              # long enough to stop
    assert abs(O.bodies[cid].state.angVel[2]) < 1e-3
    rec = cm.take_object_rolling_stats()
    assert rec["calls"] > 0 and 0 < rec["applied_Nm"] <= rec["demanded_Nm"]


def test_a_stale_particle_map_is_not_used():
    """A map bound for another scene (other body count) is ignored: the torque goes to the clump, as
    computed from the scene itself, not to whatever the old map named."""
    mat, floor = _scene(static_friction=0.0, every=1)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    cm.bind_particles()                                      # bound: floor facets + 1 sphere
    O.bodies.erase(s)
    cid, members = O.bodies.appendClumped([utils.sphere((-R, 0, R * 0.999), R, material=mat),
                                           utils.sphere((R, 0, R * 0.999), R, material=mat)])
    O.run(4000, True)
    fns = [O.interactions[floor, m].phys.normalForce.norm() for m in members]
    rate = _spin_decay(cid, 3.0, 60)
    assert rate == pytest.approx(MU_R * math.hypot(R, R) * sum(fns) / _inertia_z(cid), rel=5e-3)


def test_split_engine_at_k_1_applies_the_reference_engines_torque():
    """At demand_every = 1 the split engine is the reference engine at every = 1, term for term: the same
    spins after 300 steps of three clumps spinning on the floor and on each other (to rounding)."""
    spins = []
    cm.take_object_rolling_stats()
    for demand_every in (None, 1):
        mat, floor = _scene(static_friction=0.3, every=1, demand_every=demand_every)
        ids = []
        for k, x in enumerate((-3 * R, 0.0, 3 * R)):
            cid, _ = O.bodies.appendClumped([utils.sphere((x - 0.6 * R, 0, R * 0.999), R, material=mat),
                                             utils.sphere((x + 0.6 * R, 0, R * 0.999 + 0.2 * R), R, material=mat)])
            ids.append(cid)
        O.run(2000, True)
        for k, cid in enumerate(ids):
            O.bodies[cid].state.angVel = (0.5 * k, 0.2, 3.0 - k)
            O.bodies[cid].state.angMom = O.bodies[cid].state.inertia[0] * O.bodies[cid].state.angVel
        O.run(300, True)
        spins.append([tuple(O.bodies[c].state.angVel) for c in ids])
    import numpy as np
    ref, split = np.array(spins[0]), np.array(spins[1])
    assert np.abs(split - ref).max() <= 1e-9 * np.abs(ref).max()
    assert cm.take_object_rolling_stats()["applied_Nm"] > 0           # and torques were applied


def test_split_engine_binds_again_after_the_scene_is_replaced():
    """A scene replaced by one with the same number of bodies (a resume's O.load) is bound again: the
    torque goes to the new scene's particle, not to the old scene's state."""
    mat, floor = _scene(static_friction=0.0, demand_every=10)
    s = O.bodies.append(utils.sphere((0, 0, R * 0.999), R, material=mat))
    O.run(3000, True)
    path = "/tmp/test_object_rolling_rebind.yade"
    O.save(path)
    O.run(20, True)                    # bound to this scene now
    O.load(path)
    fn = O.interactions[floor, s].phys.normalForce.norm()
    rate = _spin_decay(s, 5.0, 100)
    assert rate == pytest.approx(MU_R * R * fn / O.bodies[s].state.inertia[2], rel=2e-3)
