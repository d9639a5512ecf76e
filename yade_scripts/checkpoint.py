"""Checkpoints of a drum run (inside YADE): the scene (O.save) and the run's state beside it.

In ``<run>.partial/``: ``checkpoint-<iter>.yade.bin.gz`` (YADE's scene) and ``checkpoint.json``: the run's
identity (parameters, preset settings, seed: a checkpoint of other settings is never resumed), the scene
file's name, iteration and simulated time, the wall seconds so far, and the run's state
(analysis.study.drum_state.DrumState). The scene is written first, then the state (atomically), then the
older scene is removed, so the state always names a complete scene. A damaged or foreign checkpoint is
reported and the run starts over; it never fails the run.
"""
from __future__ import annotations

import json
import os
import time
from typing import Callable

from yade import O

from analysis.study import run_files
from analysis.study.drum_state import PHASES, DrumState

# wall seconds between checkpoints: an operating setting, not physics, so not in the preset
EVERY_S = float(os.environ.get("DRUM_CHECKPOINT_S", "600"))
STATE_FILE = "checkpoint.json"


def save(work: str, identity: dict, state: DrumState, t_wall0: float) -> str:
    """Write the scene and the run's state into ``work``; the scene file's name. Adds the cost to
    ``state.checkpoint_cost_s``."""
    name = f"checkpoint-{O.iter}.yade.bin.gz"
    t0 = time.time()
    O.save(os.path.join(work, name))
    state.checkpoint_cost_s += time.time() - t0
    data = {"identity": identity, "scene": name, "iter": O.iter, "time": O.time, **state.payload(),
            "wall_s": time.time() - t_wall0, "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "save_s": time.time() - t0, "scene_bytes": os.path.getsize(os.path.join(work, name))}
    run_files.write_json_atomic(os.path.join(work, STATE_FILE), data)
    remove(work, keep=name)
    return name


def remove(work: str, keep: str | None = None) -> None:
    """Delete the scene files but ``keep``; with no ``keep``, the state file too (the run is finished)."""
    for f in os.listdir(work):
        if f.startswith("checkpoint-") and f != keep:
            os.remove(os.path.join(work, f))
    if keep is None and os.path.exists(os.path.join(work, STATE_FILE)):
        os.remove(os.path.join(work, STATE_FILE))


def load(work: str, identity: dict, before_load: Callable[[], object]) -> tuple[DrumState, float, dict] | None:
    """Load the scene of the checkpoint in ``work`` if it belongs to ``identity``: (state, wall seconds so
    far, the checkpoint's record); None if there is none usable. ``before_load`` runs just before O.load
    (the run's own set-up of what the scene does not hold)."""
    path = os.path.join(work, STATE_FILE)
    try:
        with open(path, encoding="utf-8") as f:
            st = json.load(f)
        scene_file = os.path.join(work, st["scene"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not os.path.exists(scene_file):
        return None
    if json.loads(json.dumps(identity)) != st.get("identity"):
        print(f"drum: {path} is of other parameters or preset settings; starting over", flush=True)
        return None
    if st.get("phase") not in PHASES:
        return None
    before_load()
    O.reset()
    try:
        O.load(scene_file)
    except Exception as exc:   # a damaged scene file: start over rather than fail the run
        print(f"drum: cannot load {scene_file} ({exc}); starting over", flush=True)
        return None
    if O.iter != st["iter"]:
        print(f"drum: {scene_file} holds iteration {O.iter}, not {st['iter']}; starting over", flush=True)
        return None
    return DrumState.from_payload(st, int(st["iter"])), float(st["wall_s"]), st
