"""The oracle of the object-rolling engine (yade_scripts.contact_model.ObjectRolling): the reference engine.

``apply_object_rolling_torques`` is the engine preset paper_object_rolling ran before the one ObjectRolling
engine (in yade_scripts/contact_model.py of commit 0c87488), kept as it was, with two changes that leave its
torques alone: its sphere -> particle map is made at every call (the drum's cached map, bind_particles, and its
staleness check are gone), and ``lever`` may hand it the contacts' sum instead of walking them. ``HeldDemand`` is,
built on it, the schedule of the split engine preset paper_eq7 ran (contact_model.ObjectRolling of that commit):
a torque at every step from the particle's current spin, Eq. 7's demand from the walk at the first call and
every K calls. Neither is used by the drum: tests/physics/test_object_rolling.py steps the same scenes with the
oracle and with the engine.
"""
from __future__ import annotations

from yade import O, Sphere, Vector3

# totals of apply_object_rolling_torques since the last take_stats(), as the engine records them
STATS: dict = {"calls": 0, "particles": 0, "capped": 0, "demanded_Nm": 0.0, "applied_Nm": 0.0}
_HELD: set = set()          # bodies holding a permanent torque from apply_object_rolling_torques


def take_stats() -> dict:
    """STATS since the last call, and reset them."""
    out = dict(STATS)
    for k in STATS:
        STATS[k] = 0 if isinstance(STATS[k], int) else 0.0
    return out


def lever_forces() -> dict[int, float]:
    """sum_c R_c |Fn_c| of each particle in contact (R_c: contact point to the particle's centre of mass),
    from the current interactions; walls get nothing."""
    of = {b.id: (b.clumpId if b.isClumpMember else b.id) for b in O.bodies
          if b is not None and isinstance(b.shape, Sphere)}
    acc: dict[int, float] = {}
    pos: dict = {}
    for i in O.interactions.all(True):
        cp, fn = i.geom.contactPoint, i.phys.normalForce.norm()
        for bid in (i.id1, i.id2):
            pid = of.get(bid)
            if pid is None:        # a wall
                continue
            p = pos.get(pid)
            if p is None:
                p = pos[pid] = O.bodies[pid].state.pos
            acc[pid] = acc.get(pid, 0.0) + (cp - p).norm() * fn
    return acc


def apply_object_rolling_torques(mu_r: float, dt: float, every: int = 1, lever: dict | None = None) -> int:
    """Eq. 7 as the paper writes it: each particle gets tau = -mu_r sum_c(R_c |Fn_c|) omega/|omega|, omega its
    own angular velocity. Called by a PyRunner with iterPeriod = every between the InteractionLoop and
    NewtonIntegrator, YADE's rolling spring off. every = 1: a one-step torque (O.forces.addT); every = N > 1: a
    permanent torque (O.forces.setPermT) held for the next N steps, then recomputed. Capped at
    I_min |omega| / (every dt). ``lever``: sum_c R_c |Fn_c| per particle (default: lever_forces() now).
    Returns the number of particles torqued. SI units."""
    acc = lever_forces() if lever is None else lever
    n = 0
    held = _HELD
    for pid in [k for k in held if k not in acc]:      # contacts gone (or another scene): release the torque
        held.discard(pid)
        if pid < len(O.bodies) and O.bodies[pid] is not None:
            O.forces.setPermT(pid, Vector3.Zero)
    demanded = applied = 0.0
    capped = 0
    for pid, lever_force in acc.items():
        st = O.bodies[pid].state
        w = st.angVel.norm()
        demand = mu_r * lever_force
        tau = min(demand, min(st.inertia) * w / (every * dt)) if w > 0.0 else 0.0
        torque = -tau * st.angVel / w if w > 0.0 else Vector3.Zero
        if every == 1:
            O.forces.addT(pid, torque)
        else:
            O.forces.setPermT(pid, torque)
            held.add(pid)
        n += int(w > 0.0)
        demanded += demand
        applied += tau
        capped += int(tau < demand)
    STATS["calls"] += 1
    STATS["particles"] += len(acc)
    STATS["capped"] += capped
    STATS["demanded_Nm"] += demanded
    STATS["applied_Nm"] += applied
    return n


class HeldDemand:
    """Torques every step (call it from a PyRunner with iterPeriod = 1), Eq. 7's demand of the particles with a
    non-zero one walked at the first call and every ``k`` calls after (the old split engine's schedule)."""

    def __init__(self, mu_r: float, k: int):
        self.mu_r, self.k, self.calls, self.lever = mu_r, k, 0, {}

    def __call__(self, dt: float) -> int:
        if self.calls % self.k == 0:
            self.lever = {p: f for p, f in lever_forces().items() if f > 0.0}
        self.calls += 1
        return apply_object_rolling_torques(self.mu_r, dt, 1, self.lever)
