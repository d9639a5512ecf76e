"""A resolved request: the study, its preset's settings and their digest, the design and the run ids (no YADE).

A preset is named in study.toml; it is resolved (``presets.preset_settings``: defaults filled in, validated, the
clump template checked) once per campaign, by :func:`resolve_preset`, which only the builder of the request
(``analysis.runs.request.build_request``) and the two places that have no campaign (the LIGGGHTS case of one
design run, analysis.crosscheck.liggghts_input; a drum run started without a job table) call. What is resolved
travels as frozen objects: :class:`Preset` (name, settings, digest) inside :class:`Request`.

The campaign writes its preset's settings and digest next to the runs, ``runs/<preset>/preset.json``
(:func:`write_preset_file`), and every job-table row carries the digest (column ``preset_digest``). The drum reads
its settings from that file (:func:`read_preset_file`) and refuses a digest that differs from its row's, so a
study.toml edited while a campaign runs changes none of its queued runs: they run with the settings the campaign
resolved; the next campaign resolves the new ones, sets aside the finished runs of the old ones
(analysis.runs.pipeline.set_aside_bad_runs) and writes a new preset.json.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Mapping

from analysis.errors import InputError
from analysis.study.definition import Study
from analysis.study.presets import ADDED_KEYS, preset_settings
from analysis.study.run_files import write_text_atomic

if TYPE_CHECKING:                # only the annotations name pandas: a YADE job reads its request without it
    import pandas as pd

PRESET_FILE = "preset.json"
PRESET_FILE_SCHEMA = 1


def digest_of(settings: Mapping[str, Any]) -> str:
    """sha256 (hex) of the canonical JSON of ``settings``: keys sorted, no spaces, no NaN; a key added after runs
    were committed (presets.ADDED_KEYS) is left out at its default."""
    own = {k: v for k, v in settings.items() if k not in ADDED_KEYS or v != ADDED_KEYS[k]}
    text = json.dumps(own, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Preset:
    """A resolved preset: its name, its full settings (read-only) and their digest (:func:`digest_of`)."""
    name: str
    settings: Mapping[str, Any]
    digest: str

    @classmethod
    def of(cls, name: str, settings: Mapping[str, Any]) -> "Preset":
        """The preset ``name`` with ``settings`` (copied, read-only) and their digest."""
        own = dict(settings)
        return cls(name, MappingProxyType(own), digest_of(own))

    def as_dict(self) -> dict:
        """A fresh, writable copy of the settings (what a summary records)."""
        return dict(self.settings)


@dataclass(frozen=True)
class Request:
    """What a campaign runs: the study, the resolved preset, the design (coded and physical columns) and the
    requested design run ids (all of them when none were asked), resolved once and passed down."""
    study: Study
    preset: Preset
    design: pd.DataFrame
    runs: tuple[int, ...]
    study_dir: str

    @property
    def runs_dir(self) -> str:
        """``<study>/runs/<preset>``: the run folders, the lock, the job tables and preset.json."""
        return os.path.join(self.study_dir, "runs", self.preset.name)

    def centre_runs(self) -> set[int]:
        """The design's centre points (every coded factor 0)."""
        coded = [f"x{i + 1}" for i in range(len(self.study.factors))]
        return {int(r) for r in self.design.loc[(self.design[coded] == 0).all(axis=1), "run"]}

    def centre_first(self, rows: list[dict]) -> list[dict]:
        """Job-table ``rows`` with the centre points first (the reference for the angle, the speed and
        reproducibility), the others in their order."""
        centre = self.centre_runs()
        return sorted(rows, key=lambda r: int(r["run"]) not in centre)

    def design_row(self, run: int):
        """The design line of run ``run``."""
        return self.design[self.design["run"] == run].iloc[0]


def resolve_preset(study: Study, name: str | None) -> Preset:
    """The preset ``name`` of ``study`` resolved (analysis.study.presets.preset_settings); InputError if bad or
    not given (a study has no default preset: its presets are its own names)."""
    return Preset.of(name, preset_settings(study, require_preset(study, name)))


def require_preset(study: Study, name: str | None, flag: str = "--preset") -> str:
    """``name``, or a one-line InputError naming the study's presets when none was given."""
    if not name:
        raise InputError(f"{flag}: give one of the presets of {study.path} "
                         f"({', '.join(sorted(study.presets)) or 'none'})"
                         + (" (make: PRESET=<name>)" if flag == "--preset" else ""))
    return name


def check_runs(design: pd.DataFrame, runs: list[int] | None) -> tuple[int, ...]:
    """The requested run ids in design order (all of them for None or empty); InputError for an unknown one."""
    all_runs = [int(r) for r in design["run"]]
    if runs:
        unknown = sorted(set(runs) - set(all_runs))
        if unknown:
            raise InputError(f"--runs: unknown run id {unknown[0]} (design has {all_runs[0]}..{all_runs[-1]})")
        all_runs = [r for r in all_runs if r in runs]
    return tuple(all_runs)


def preset_file_path(study_dir: str, preset: str) -> str:
    """``<study>/runs/<preset>/preset.json``."""
    return os.path.join(str(study_dir), "runs", preset, PRESET_FILE)


def write_preset_file(study_dir: str, preset: Preset) -> tuple[str, str | None]:
    """Write ``runs/<preset>/preset.json`` (atomically): name, digest, settings. Returns (path, the digest the file
    held before if it differed, else None): a changed preset whose finished runs a campaign sets aside."""
    path = preset_file_path(study_dir, preset.name)
    before = None
    try:
        with open(path, encoding="utf-8") as f:
            old = json.load(f).get("digest")
        before = old if old != preset.digest else None
    except (OSError, ValueError, AttributeError):
        pass
    os.makedirs(os.path.dirname(path), exist_ok=True)
    rec = {"schema": PRESET_FILE_SCHEMA, "preset": preset.name, "digest": preset.digest,
           "settings": preset.as_dict()}
    write_text_atomic(path, json.dumps(rec, indent=1, sort_keys=True) + "\n")
    return path, before


def read_preset_file(study_dir: str, name: str, digest: str) -> Preset:
    """The preset ``name`` as its campaign wrote it in ``runs/<name>/preset.json``, checked against ``digest`` (the
    job-table row's). InputError, one line, if the file is missing or damaged, is of another preset, its settings do
    not hash to its digest, or its digest is not ``digest``."""
    path = preset_file_path(study_dir, name)
    try:
        with open(path, encoding="utf-8") as f:
            rec = json.load(f)
    except OSError as exc:
        raise InputError(f"{path}: cannot read the preset's resolved settings ({exc.strerror}); "
                         f"start the run through its campaign (make ccd, confirm, calibrate, jobtable)") from None
    except ValueError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(rec, dict) or not isinstance(rec.get("settings"), dict) or not isinstance(rec.get("digest"), str):
        raise InputError(f"{path}: not a preset file (needs 'preset', 'digest' and 'settings')")
    if rec.get("preset") != name:
        raise InputError(f"{path}: holds preset {rec.get('preset')!r}, the job asks for {name!r}")
    preset = Preset.of(name, rec["settings"])
    if preset.digest != rec["digest"]:
        raise InputError(f"{path}: its settings hash to {preset.digest[:12]}, not to its digest {rec['digest'][:12]} "
                         f"(edited by hand?)")
    if preset.digest != digest:
        raise InputError(f"{path}: preset '{name}' has digest {preset.digest[:12]}, the job table's line "
                         f"{digest[:12] or '(none)'}: the table is of other settings (write it again: make ccd)")
    return preset
