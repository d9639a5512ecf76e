"""The state of a drum run in progress, declared once: what yade_scripts/drum_run.py changes while it runs
and what a checkpoint must hold to resume it (the scene itself is YADE's own file beside it).

Times are simulated seconds unless named ``*_s`` for wall seconds. The checkpoint payload
(``checkpoint.json`` in ``<run>.partial/``) is :meth:`DrumState.payload` plus the run's identity, the scene
file name, iteration, simulated time and date (yade_scripts/checkpoint.py); :meth:`DrumState.from_payload`
reads it back, including payloads written before the wall-time split was recorded.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

PHASES = ("settle", "spinup", "measure")


def _wall_split() -> dict:
    # build + fill, inside O.run (YADE's engines; the object-rolling PyRunner is one), the script's sampling
    return {"build_s": 0.0, "engines_s": 0.0, "sampling_s": 0.0}


@dataclass
class DrumState:
    phase: str = PHASES[0]                  # the phase under way
    phase_t0: float | None = None           # its start [s]; None until it starts
    rows: list = field(default_factory=list)        # samples so far (one dict per sample interval)
    flags: list = field(default_factory=list)       # reasons the run may be inconsistent
    failure: str | None = None              # why the run failed; None while it has not
    t_settled: float | None = None          # end of the settle phase [s]
    t_steady: float | None = None           # end of the spin-up phase [s]
    steady: bool = False                    # the spin-up reached the steady-state criterion
    t_end: float | None = None              # end of the measuring phase [s]
    resumed: list = field(default_factory=list)     # the checkpoints this run was resumed from
    wall_split: dict = field(default_factory=_wall_split)   # where the wall time went [s]
    rolling_stats: dict = field(default_factory=dict)       # object rolling: engine totals per phase
    checkpoint_cost_s: float = 0.0          # wall seconds spent writing checkpoints
    wall_split_from_iter: int | None = None  # resumed from a checkpoint without the split: it covers from here

    def payload(self) -> dict:
        """The JSON-ready fields (a checkpoint's run state)."""
        return asdict(self)

    @classmethod
    def from_payload(cls, data: dict, iteration: int) -> "DrumState":
        """The state a checkpoint holds; ``iteration``: the checkpoint's, where the wall split starts when the
        payload predates it. Unknown keys are ignored, missing ones take their defaults."""
        known = {f.name for f in fields(cls)}
        state = cls(**{k: v for k, v in data.items() if k in known and v is not None})
        if "wall_split" not in data:
            state.wall_split_from_iter = int(iteration)
        else:
            state.wall_split = {**_wall_split(), **data["wall_split"]}
        return state

    def wall_split_summary(self) -> dict:
        """Where the wall time went [s], and the driver's share of the stepping phases (sampling over
        engines + sampling): the project's overhead on YADE's C++ step loop."""
        w = dict(self.wall_split, checkpoint_s=self.checkpoint_cost_s)
        stepping = w["engines_s"] + w["sampling_s"]
        w["sampling_share"] = w["sampling_s"] / stepping if stepping > 0 else None
        since = self.wall_split_from_iter
        w["covers"] = "the whole run" if since is None else f"the run from iteration {since} on (resumed)"
        return w

    def rolling_summary(self) -> dict:
        """Object rolling: per phase, the share of particle updates held at the engine's cap and the applied
        over Eq. 7's demanded torque (sums of magnitudes over all updates)."""
        out = {}
        for phase, t in self.rolling_stats.items():
            out[phase] = dict(t, share_capped=t["capped"] / t["particles"] if t.get("particles") else None,
                              applied_over_demanded=t["applied_Nm"] / t["demanded_Nm"] if t.get("demanded_Nm") else None)
        return out
