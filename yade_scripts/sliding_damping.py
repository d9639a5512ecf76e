"""Tangential damping while a contact slides, outside the Coulomb cap (runs inside YADE 2023.02a).

YADE's ``Law2_ScGeom_MindlinPhys_Mindlin`` adds its tangential damping -cs v_s only to a contact that sticks; a
sliding contact carries the elastic force scaled to mu F_n and no damping (``pkg/dem/HertzMindlin.cpp``, measured
in docs/contact_model.md 8). This engine adds the missing term to every contact the law has just marked sliding
(``MindlinPhys.isSliding``), on top of the capped elastic force: the ordering ``damping_on_top`` of
analysis.model.oblique_contact, the one ordering of section 8 whose sliding friction depends on e
(J_t/(mu J_n) 3.6 at e 0.2 against 2.3 at e 0.8 in full sliding at mu 0.8), and the reading of EDEM's "limited by
mu_s F_n" in which the cap binds the spring alone.

The term is the law's own, with the law's quantities of this step: cs = 2 betas sqrt(m ks) with ks = kso sqrt(u_N)
(the law's ``phys.ks``), m the law's m* (the dynamic body's mass against a fixed one, m1 m2 / (m1 + m2) otherwise;
clump members carry their clump's mass in the drum) and v_s = ``geom.shearInc`` / dt. The law applies
-shearForce to id1 and +shearForce to id2 at the contact point; this engine adds shearForce's damping part
(-cs v_s) the same way, through each body's force and the torque about its own centre (clump members pass both
to their clump in NewtonIntegrator).

Run by a PyRunner every step between the InteractionLoop and NewtonIntegrator (``install``); the walk over the
real interactions in Python is its cost (bench/speed/sliding_damping_cost.py). Holds no
state a checkpoint must keep: the masses and states are read again when the scene or its body count changes. SI units.
"""
from __future__ import annotations

import contextlib
import gc
import math

from yade import O, PyRunner

from yade_scripts import contact_model

MODES = ("stick", "always")     # the preset's tangential_damping: YADE's law alone, or this engine on top
LABEL = "sliding_damping"


@contextlib.contextmanager
def collector_off():
    """Python's cyclic garbage collector paused (a walk over the contacts makes no cycles; the collector's passes
    would double its cost), and restored as it was."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


class SlidingDamping:
    """The engine (see the module docstring): ``step()`` once a step, after the law."""

    STAT_KEYS = ("calls", "contacts", "sliding", "dissipated_J")     # counts since the last take_stats

    def __init__(self):
        self.scene = None
        self.n_bodies = -1
        self.body: dict = {}        # body id -> (mass [kg], dynamic, State)
        self.stats = self._no_stats()

    def _no_stats(self) -> dict:
        return {k: 0.0 if k == "dissipated_J" else 0 for k in self.STAT_KEYS}

    def _count(self, **counts) -> None:
        """One call's counts added to the totals."""
        self.stats["calls"] += 1
        for k, v in counts.items():
            self.stats[k] += v

    def take_stats(self) -> dict:
        """Totals since the last call (calls, contacts walked, the engine's own counts, energy it dissipated [J]),
        and reset them."""
        out, self.stats = self.stats, self._no_stats()
        out["dissipated_J"] = float(out["dissipated_J"])
        return out

    def bound(self) -> bool:
        return self.scene is not None and self.n_bodies == len(O.bodies) and self.scene == O._sceneObj

    def _bind(self) -> None:
        self.body = {b.id: (b.state.mass, bool(b.dynamic), b.state) for b in O.bodies if b is not None}
        self.scene, self.n_bodies = O._sceneObj, len(O.bodies)

    def reduced_mass(self, id1: int, id2: int) -> float:
        """The law's m* of a pair (HertzMindlin.cpp: the dynamic body's mass against a fixed one)."""
        m1, d1, _ = self.body[id1]
        m2, d2, _ = self.body[id2]
        if d2 and not d1:
            return m2
        if d1 and not d2:
            return m1
        return m1 * m2 / (m1 + m2)

    @staticmethod
    def push(forces, id1: int, id2: int, f1, cpt, pos1, pos2) -> None:
        """``f1`` on body id1 and -f1 on id2 at the contact point ``cpt``, with the torque about each body's own
        centre ``pos1``, ``pos2`` (as the law applies its force; clump members pass both to their clump)."""
        forces.addF(id1, f1)
        forces.addT(id1, (cpt - pos1).cross(f1))
        forces.addF(id2, -f1)
        forces.addT(id2, (cpt - pos2).cross(-f1))

    def contacts(self):
        """The scene's real interactions, with the body table bound to the scene first and Python's collector
        paused while they are walked."""
        if not self.bound():
            self._bind()
        with collector_off():
            yield from O.interactions.all(True)

    def step(self) -> int:
        """Add -cs v_s to every contact sliding this step; returns how many."""
        n = n_all = 0
        dissipated = 0.0
        forces, dt = O.forces, O.dt
        for i in self.contacts():
            n_all += 1
            ph = i.phys
            if not ph.isSliding or ph.ks <= 0.0:
                continue
            id1, id2 = i.id1, i.id2
            cs = 2.0 * ph.betas * math.sqrt(self.reduced_mass(id1, id2) * ph.ks)
            if cs == 0.0:
                continue
            g = i.geom
            f1 = g.shearInc * (cs / dt)           # on id1: -(-cs v_s); on id2 its opposite
            self.push(forces, id1, id2, f1, g.contactPoint, self.body[id1][2].pos, self.body[id2][2].pos)
            dissipated += f1.dot(g.shearInc)
            n += 1
        self._count(contacts=n_all, sliding=n, dissipated_J=dissipated)
        return n


def kept_engine(slot: list, make, ratio: float | None, name: str):
    """The process's one engine held in ``slot``, made by ``make(ratio)`` on first use; a later call with another
    damping ratio remakes it, one with ``ratio`` None returns the one made (a PyRunner's command carries the ratio)."""
    if slot[0] is None or (ratio is not None and slot[0].ratio != float(ratio)):
        if ratio is None:
            raise RuntimeError(f"{name}: the engine is made with its damping ratio")
        slot[0] = make(ratio)
    return slot[0]


def install_outside_law(label: str, command: str, ratio: str, per_contact=None) -> PyRunner:
    """An engine that takes the law's damping ``ratio`` ('betan' or 'betas') over: the scene's Mindlin Ip2 and every
    existing contact get it at 0 (and ``per_contact(phys)`` on each contact), and the engine's PyRunner ``label``
    (every step, ``command`` carrying the ratio) goes right after the InteractionLoop. A scene that has the runner
    already (a checkpoint, whose law is set so) keeps it untouched. Returns the runner."""
    kept = contact_model.labelled_runner(label)
    if kept is not None:
        return kept
    setattr(contact_model.scene_ip2(), ratio, 0.0)
    for i in O.interactions.all(True):
        setattr(i.phys, ratio, 0.0)
        if per_contact is not None:
            per_contact(i.phys)
    return contact_model.runner_after_interaction_loop(label, command, 1)


_ENGINE: list = [None]


def engine() -> SlidingDamping:
    """The process's one engine (made on first use)."""
    if _ENGINE[0] is None:
        _ENGINE[0] = SlidingDamping()
    return _ENGINE[0]


def sliding_damping_step() -> int:
    """The PyRunner's entry."""
    return engine().step()


def install() -> PyRunner:
    """The engine's PyRunner (label 'sliding_damping', every step) right after the InteractionLoop; a scene that
    has one (a checkpoint) keeps it. Returns it."""
    return contact_model.runner_after_interaction_loop(
        LABEL, "import yade_scripts.sliding_damping as _sd; _sd.sliding_damping_step()", 1)
