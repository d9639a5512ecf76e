"""The normal damping kept out of the Coulomb cap's F_n (runs inside YADE 2023.02a).

YADE's ``Law2_ScGeom_MindlinPhys_Mindlin`` subtracts the normal damping c_n v_n from the normal force before its
Coulomb test, so the cap is mu (F_el + damping): on approach the damping raises the cap, on rebound it lowers it
(``pkg/dem/HertzMindlin.cpp``; measured in docs/contact_model.md 8). This engine gives the ordering
``yade_fn_el`` of analysis.model.oblique_contact instead, the cap on mu F_el: the law runs with betan = 0 (its
normal force is then the elastic one, with the adhesion, and the Coulomb test and the sticking contact's tangential
damping are the law's own on that force), and the engine adds the normal damping the law would have added, with the
law's clip, to every real contact after the law: c_n = 2 betan sqrt(m* k_n), k_n = the law's ``phys.kn``, v_n the
normal part of the relative velocity at the contact point (``ScGeom.getIncidentVel`` without the ratcheting
correction: each body's velocity plus its spin crossed with the lever from its centre). Without adhesion the total
normal force is not let below zero (the damping then only cancels the elastic force); with adhesion the damping's
pull is limited to the adhesion force, as the law does.

``phys.normalForce`` and ``phys.normalViscous`` are then set to what the law itself would hold (the total and the
damping part), so the engines after this one (the object-rolling engine reads |F_n|) see YADE's normal force.

Run by a PyRunner every step right after the InteractionLoop (``install``), before the other PyRunners there; the
command carries betan, so a scene loaded from a checkpoint (whose Ip2 already has betan = 0) goes on with it. The
walk over every real interaction in Python is its cost. SI units.
"""
from __future__ import annotations

import math

from yade import O, PyRunner

from yade_scripts import contact_model
from yade_scripts.sliding_damping import SlidingDamping, install_outside_law, kept_engine

MODES = ("total", "elastic")    # the preset's cap_normal_force: YADE's law alone, or this engine
LABEL = "normal_damping"


class NormalDampingOutsideCap(SlidingDamping):
    """The engine (see the module docstring): ``step()`` once a step, after the law. The body table and m* are
    those of the sliding-damping engine."""

    STAT_KEYS = ("calls", "contacts", "clipped", "dissipated_J")     # clipped: contacts whose damping was limited

    def __init__(self, betan: float):
        super().__init__()
        self.betan = float(betan)
        self.adhesive = False

    @property
    def ratio(self) -> float:
        return self.betan

    def _bind(self) -> None:
        super()._bind()
        self.adhesive = bool(contact_model.scene_law().includeAdhesion)     # the law's clip follows it

    def step(self) -> int:
        """Add the normal damping to every real contact; returns how many contacts were walked."""
        n_all = n_clip = 0
        dissipated = 0.0
        forces, dt = O.forces, O.dt
        for i in self.contacts():
            ph = i.phys
            if ph.kn <= 0.0:
                continue
            n_all += 1
            id1, id2 = i.id1, i.id2
            cn = 2.0 * self.betan * math.sqrt(self.reduced_mass(id1, id2) * ph.kn)
            g = i.geom
            nrm, cpt = g.normal, g.contactPoint
            s1, s2 = self.body[id1][2], self.body[id2][2]
            rel = (s2.vel + s2.angVel.cross(cpt - s2.pos)) - (s1.vel + s1.angVel.cross(cpt - s1.pos))
            vn = nrm.dot(rel)
            visc = nrm * (cn * vn)                  # the law's normalViscous
            fn_el = ph.normalForce * 1.0            # a copy: the attribute is the law's own vector
            total = fn_el - visc
            adhesion = ph.adhesionForce             # in the phys even where the law ignores it
            if total.dot(nrm) < 0.0:
                if adhesion == 0.0 or not self.adhesive:
                    visc, total = fn_el, fn_el * 0.0    # the damping only cancels the elastic force
                    n_clip += 1
                elif visc.norm() > adhesion:
                    visc = visc * (adhesion / visc.norm())
                    total = fn_el - visc
                    n_clip += 1
            # the law applied -fn_el to id1 and +fn_el to id2 at the contact point; the total is fn_el - visc
            self.push(forces, id1, id2, visc, cpt, s1.pos, s2.pos)
            ph.normalForce = total
            ph.normalViscous = visc
            dissipated += visc.dot(nrm) * vn * dt
        self._count(contacts=n_all, clipped=n_clip, dissipated_J=dissipated)
        return n_all


_ENGINE: list = [None]


def engine(betan: float | None = None) -> NormalDampingOutsideCap:
    """The process's one engine (made on first use, with ``betan``; a later call with another betan remakes it)."""
    return kept_engine(_ENGINE, NormalDampingOutsideCap, betan, "normal_damping")


def normal_damping_step(betan: float) -> int:
    """The PyRunner's entry."""
    return engine(betan).step()


def _command(betan: float) -> str:
    return f"import yade_scripts.normal_damping as _nd; _nd.normal_damping_step({float(betan)!r})"


def betan_of(runner: PyRunner) -> float:
    """The betan an installed runner (a scene loaded from a checkpoint) carries in its command."""
    return float(runner.command.rsplit("(", 1)[1].rstrip(")"))


def install(betan: float) -> PyRunner:
    """Take the normal damping out of the law: the scene's Mindlin Ip2 (built with betan and betas given,
    contact_model.damping_ratios) gets betan = 0 and keeps its betas (every existing contact too), and the
    engine's PyRunner (label 'normal_damping', every step) goes right after the InteractionLoop with ``betan`` in its
    command. A scene that has the runner already (a checkpoint) keeps it.
    Returns the runner."""
    return install_outside_law(LABEL, _command(betan), "betan")
