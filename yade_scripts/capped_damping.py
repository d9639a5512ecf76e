"""Tangential damping kept at every step, with the Coulomb cap on elastic plus damping (runs inside YADE 2023.02a).

YADE's ``Law2_ScGeom_MindlinPhys_Mindlin`` tests Coulomb on its elastic spring alone, adds the damping -cs v_s only
to a contact that sticks (uncapped), and gives a sliding contact no damping (``pkg/dem/HertzMindlin.cpp``; measured
in docs/contact_model.md 8). LAMMPS's granular pair styles and MercuryDPM order it otherwise: the trial total
T = E - cs v_s (E the spring) is capped at mu F_n, and where it binds the spring is rescaled so that
E - cs v_s = F_t. That is the ordering ``lammps`` of analysis.model.oblique_contact, and this engine gives it:

* the law runs with betas = 0 (no tangential damping of its own) and with each contact's
  ``tangensOfFrictionAngle`` multiplied by SCALE, so that it never caps: its ``shearElastic`` is then the
  trial spring E, and it applies -E to id1 and +E to id2 at the contact point;
* after the law, the engine computes cs = 2 betas sqrt(m* ks) (the law's own form, with betas from its command),
  T = E - cs v_s with v_s = ``shearInc`` / dt, and the cap mu F_n with mu the contact's true friction
  (``tangensOfFrictionAngle`` / SCALE) and F_n = |``normalForce``|, which the law holds with its normal damping;
  with adhesion the cap is mu (F_n + the adhesion force), as the law's (Thornton's) is;
* |T| > cap: F_t = cap T / |T| and the spring becomes F_t + cs v_s (``shearElastic``, which the law increments
  from at the next step); otherwise F_t = T. ``shearForce``, ``shearViscous`` and ``isSliding`` are set to match;
* the engine adds F_t - E's difference to the bodies as the law applies its force: -(F_t - E) to id1 at the
  contact point, its opposite to id2.

A contact's first step is the law's with its true friction (the Ip2 makes it then; the engine scales it after):
a trial spring the law capped on that step is taken as the law left it. Holds no state a checkpoint must keep:
the scaled friction is in each contact, and betas in the runner's command. Run by a PyRunner every step right
after the InteractionLoop (``install``). The walk over every real interaction in Python is its cost. SI units.
"""
from __future__ import annotations

import math

from yade import O, PyRunner

from yade_scripts import contact_model
from yade_scripts.sliding_damping import SlidingDamping, install_outside_law, kept_engine

LABEL = "capped_damping"
SCALE = 1e12        # the law's friction is the true one times SCALE: its cap never binds
SCALED = 1e6        # a tangensOfFrictionAngle above this is a scaled one (true frictions are far below)


class CappedDamping(SlidingDamping):
    """The engine (see the module docstring): ``step()`` once a step, after the law. The body table, m* and the
    force push are the sliding-damping engine's."""

    STAT_KEYS = ("calls", "contacts", "sliding", "dissipated_J", "friction_J")

    def __init__(self, betas: float):
        super().__init__()
        self.betas = float(betas)
        self.adhesive = False

    @property
    def ratio(self) -> float:
        return self.betas

    def _no_stats(self) -> dict:
        return {k: 0.0 if k.endswith("_J") else 0 for k in self.STAT_KEYS}

    def take_stats(self) -> dict:
        out = super().take_stats()
        out["friction_J"] = float(out["friction_J"])
        return out

    def _bind(self) -> None:
        super()._bind()
        self.adhesive = bool(contact_model.scene_law().includeAdhesion)     # the law's cap follows it

    def step(self) -> int:
        """Cap elastic plus damping on every real contact; returns how many slide."""
        n_all = n_slide = 0
        damped = friction = 0.0
        forces, dt = O.forces, O.dt
        for i in self.contacts():
            ph = i.phys
            if ph.ks <= 0.0:
                continue
            n_all += 1
            tan = ph.tangensOfFrictionAngle
            if tan > SCALED:
                tan /= SCALE
            else:                                   # a contact's first step: the Ip2's friction
                ph.tangensOfFrictionAngle = tan * SCALE
            id1, id2 = i.id1, i.id2
            cs = 2.0 * self.betas * math.sqrt(self.reduced_mass(id1, id2) * ph.ks)
            g = i.geom
            inc = g.shearInc
            visc = inc * (cs / dt)                  # cs v_s
            spring = ph.shearElastic * 1.0          # a copy: the attribute is the law's own vector
            trial = spring - visc
            fn = ph.normalForce.norm()
            cap = tan * (fn + ph.adhesionForce if self.adhesive else fn)
            size = trial.norm()
            if size > cap:
                ft = trial * (cap / size)
                ph.shearElastic = ft + visc
                ph.isSliding = True
                friction += abs(ft.dot(inc))
                n_slide += 1
            else:
                ft = trial
                ph.isSliding = False
                damped += visc.dot(inc)
            ph.shearForce = ft
            ph.shearViscous = visc
            s1, s2 = self.body[id1][2], self.body[id2][2]
            # the law applied -spring to id1; the force is -ft: add spring - ft on id1, its opposite on id2
            self.push(forces, id1, id2, spring - ft, g.contactPoint, s1.pos, s2.pos)
        self._count(contacts=n_all, sliding=n_slide, dissipated_J=damped, friction_J=friction)
        return n_slide


_ENGINE: list = [None]


def engine(betas: float | None = None) -> CappedDamping:
    """The process's one engine (made on first use, with ``betas``; a later call with another betas remakes it)."""
    return kept_engine(_ENGINE, CappedDamping, betas, "capped_damping")


def capped_damping_step(betas: float) -> int:
    """The PyRunner's entry."""
    return engine(betas).step()


def install(betas: float) -> PyRunner:
    """Take the tangential damping and the cap out of the law: the scene's Mindlin Ip2 (built with the betan and
    betas given, contact_model.damping_ratios) gets betas = 0 and keeps its betan (every existing contact too, its
    friction scaled), and the engine's PyRunner (label 'capped_damping', every step) goes right after the
    InteractionLoop with ``betas`` in its command. A scene that has the runner already (a checkpoint) keeps it.
    Returns the runner."""
    return install_outside_law(
        LABEL, f"import yade_scripts.capped_damping as _cd; _cd.capped_damping_step({float(betas)!r})", "betas",
        _scale_friction)


def _scale_friction(phys) -> None:
    """A contact's friction scaled (once) so that the law's own cap never binds."""
    if phys.tangensOfFrictionAngle <= SCALED:
        phys.tangensOfFrictionAngle *= SCALE
