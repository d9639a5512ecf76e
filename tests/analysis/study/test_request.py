"""analysis.study.request: the resolved preset (settings, digest), preset.json and the refusal of another digest."""
import dataclasses
import hashlib
import json
import subprocess
from collections import defaultdict

import pytest

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.study.definition import load_study
from analysis.study.presets import preset_settings
from analysis.study.request import (Preset, check_runs, digest_of, preset_file_path, read_preset_file,
                                    resolve_preset, write_preset_file)

STUDY = load_study(ROOT / "studies/acerola_ccd")


def _committed_summaries() -> dict[tuple[str, str], list[str]]:
    """(study folder, preset) -> the summary.json paths of its committed run folders (git ls-files)."""
    out = subprocess.run(["git", "ls-files", "-z", "--", "studies/*/runs/*/*/summary.json"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    found = defaultdict(list)
    for path in filter(None, out.split("\0")):
        study, _, preset = path.split("/")[1:4]
        found[(study, preset)].append(path)
    return dict(found)


COMMITTED = _committed_summaries()
MEASURING_WINDOW = ("measure_min_time", "measure_max_time")


def test_digest_is_sha256_of_the_canonical_json():
    s = {"b": 1, "a": [0.5, None], "c": "x"}
    want = hashlib.sha256(b'{"a":[0.5,null],"b":1,"c":"x"}').hexdigest()
    assert digest_of(s) == want == digest_of(dict(reversed(list(s.items()))))
    assert digest_of({**s, "b": 2}) != want
    with pytest.raises(ValueError):
        digest_of({"a": float("nan")})


def test_a_resolved_preset_is_frozen_and_carries_the_digest_of_its_settings():
    p = resolve_preset(STUDY, "paper")
    assert p.name == "paper" and dict(p.settings) == preset_settings(STUDY, "paper")
    assert p.digest == digest_of(preset_settings(STUDY, "paper")) and len(p.digest) == 64
    with pytest.raises(TypeError):
        p.settings["n_particles"] = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.digest = "x"
    copy = p.as_dict()
    copy["n_particles"] = 1
    assert p.settings["n_particles"] != 1 and Preset.of("paper", copy).digest != p.digest
    assert resolve_preset(STUDY, "paper") == p                  # the same study resolves to the same preset
    assert resolve_preset(STUDY, "paper_eq7").digest != p.digest


def test_unknown_preset_is_one_line():
    with pytest.raises(InputError, match="no preset 'nosuch'"):
        resolve_preset(STUDY, "nosuch")


def test_check_runs():
    import pandas as pd
    d = pd.DataFrame({"run": [1, 2, 3, 4]})
    assert check_runs(d, None) == (1, 2, 3, 4) and check_runs(d, [4, 2]) == (2, 4)
    with pytest.raises(InputError, match="unknown run id 9"):
        check_runs(d, [1, 9])


def test_preset_file_round_trip_and_what_it_refuses(tmp_path):
    p = resolve_preset(STUDY, "paper")
    path, before = write_preset_file(str(tmp_path), p)
    assert path == preset_file_path(str(tmp_path), "paper") == str(tmp_path / "runs" / "paper" / "preset.json")
    assert before is None and not list((tmp_path / "runs" / "paper").glob("*.tmp*"))
    rec = json.loads((tmp_path / "runs" / "paper" / "preset.json").read_text())
    assert rec["digest"] == p.digest and rec["settings"] == p.as_dict() and rec["preset"] == "paper"
    assert read_preset_file(str(tmp_path), "paper", p.digest) == p
    # a table of other settings: refused in one line naming both digests
    other = resolve_preset(STUDY, "paper_eq7")
    with pytest.raises(InputError) as e:
        read_preset_file(str(tmp_path), "paper", other.digest)
    msg = str(e.value)
    assert "\n" not in msg and p.digest[:12] in msg and other.digest[:12] in msg
    with pytest.raises(InputError, match=r"\(none\)"):
        read_preset_file(str(tmp_path), "paper", "")
    # settings edited by hand in the file no longer hash to its digest
    rec["settings"]["n_particles"] = 10
    (tmp_path / "runs" / "paper" / "preset.json").write_text(json.dumps(rec))
    with pytest.raises(InputError, match="edited by hand"):
        read_preset_file(str(tmp_path), "paper", p.digest)
    # another preset's file, a missing file, a damaged one
    with pytest.raises(InputError, match="holds preset 'paper'"):
        (tmp_path / "runs" / "x").mkdir()
        (tmp_path / "runs" / "x" / "preset.json").write_text(json.dumps(rec))
        read_preset_file(str(tmp_path), "x", p.digest)
    with pytest.raises(InputError, match="cannot read"):
        read_preset_file(str(tmp_path), "paper_eq7", other.digest)
    (tmp_path / "runs" / "x" / "preset.json").write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        read_preset_file(str(tmp_path), "x", p.digest)


def test_rewriting_with_other_settings_reports_the_old_digest(tmp_path):
    p = resolve_preset(STUDY, "paper")
    write_preset_file(str(tmp_path), p)
    assert write_preset_file(str(tmp_path), p)[1] is None
    changed = Preset.of("paper", {**p.as_dict(), "n_particles": 300})
    assert write_preset_file(str(tmp_path), changed)[1] == p.digest
    assert read_preset_file(str(tmp_path), "paper", changed.digest) == changed


def test_the_committed_runs_cover_every_studys_presets_they_are_of():
    """Every committed run folder is of a preset its study still defines (the next test resolves each), in every
    study folder that has committed runs."""
    studies = sorted({s for s, _ in COMMITTED})
    assert {"acerola_ccd", "acerola_material_b"} <= set(studies)
    presets = {name: set(load_study(ROOT / "studies" / name).presets) for name in studies}
    assert all(p in presets[s] for s, p in COMMITTED)


@pytest.mark.parametrize("study_name, preset", sorted(COMMITTED))
def test_every_committed_run_is_of_its_preset_as_resolved(study_name, preset):
    """The settings digest is that of the resolved settings (like chains followed, defaults filled in), so a
    study.toml written otherwise but resolving to the same settings leaves every committed run current: a run's
    recorded preset_digest (runs made since the digest exists) is its preset's, and the settings it recorded agree
    with the resolved ones on every key both hold (what pipeline._stale_reason compares), but for the measuring
    window of a confirmation, calibration or speed run (with_measure_time; CCD runs runNN keep the preset's)."""
    study = load_study(ROOT / "studies" / study_name)
    resolved = resolve_preset(study, preset)
    for path in COMMITTED[(study_name, preset)]:
        rec = json.loads((ROOT / path).read_text())
        assert rec.get("preset_digest") in (None, resolved.digest), path
        ran_with = rec["preset_settings"]
        own_window = path.split("/")[-2].startswith("run")
        changed = sorted(k for k in resolved.settings if k in ran_with and ran_with[k] != resolved.settings[k]
                         and (own_window or k not in MEASURING_WINDOW))
        assert not changed, (path, changed)


def test_a_key_added_later_leaves_the_digest_alone_at_its_default_only():
    """tangential_damping came after runs were committed: at its default ('stick', YADE's law alone, what those runs
    ran) the digest is the one without the key; the other value ('always') is another digest."""
    s = preset_settings(STUDY, "paper_eq7")
    assert s["tangential_damping"] == "stick"
    without = {k: v for k, v in s.items() if k != "tangential_damping"}
    assert digest_of(s) == digest_of(without)
    assert len({digest_of({**s, "tangential_damping": v}) for v in ("stick", "always", "capped")}) == 3
    assert preset_settings(STUDY, "paper_eq7_slipdamp")["tangential_damping"] == "always"
    assert preset_settings(STUDY, "paper_eq7_lammps")["tangential_damping"] == "capped"


def test_the_cap_normal_force_key_leaves_the_digest_alone_at_its_default_only():
    """cap_normal_force came after runs were committed: at 'total' (YADE's law) the digest is the one without the
    key; 'elastic' (the normal damping out of the cap) is another digest."""
    s = preset_settings(STUDY, "paper_eq7")
    assert s["cap_normal_force"] == "total"
    assert digest_of(s) == digest_of({k: v for k, v in s.items() if k != "cap_normal_force"})
    assert digest_of({**s, "cap_normal_force": "elastic"}) != digest_of(s)
    assert preset_settings(STUDY, "paper_eq7_capel")["cap_normal_force"] == "elastic"
