"""analysis.study.schema: every key of the committed study files is in the schema; the checker's wording."""
import subprocess
import sys
import tomllib

import pytest

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.study import schema

STUDIES = sorted((ROOT / "studies").glob("*/study.toml"))


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.parent.name)
def test_committed_study_keys_in_schema(path):
    assert schema.unknown_keys(tomllib.loads(path.read_text())) == []


def test_unknown_key_found_at_any_depth():
    data = tomllib.loads(STUDIES[0].read_text())
    data["drum"]["length"] = 0.1
    data.setdefault("presets", {})["p"] = {"t_end": 1.0}
    data["factors"]["x1"]["units"] = "Pa"
    assert schema.unknown_keys(data) == ["drum.length", "factors.x1.units", "presets.p.t_end"]


def test_lint_command_fails_on_unknown_key(tmp_path):
    bad = tmp_path / "study.toml"
    bad.write_text(STUDIES[0].read_text() + "\n[presets.extra]\nt_end = 0.5\n")
    r = subprocess.run([sys.executable, "-m", "analysis.study.schema", str(bad)], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 1 and r.stdout.strip() == f"{bad}: key presets.extra.t_end is not in the study schema " \
        "(analysis/study/schema.py)"
    ok = subprocess.run([sys.executable, "-m", "analysis.study.schema", *map(str, STUDIES)], capture_output=True,
                        text=True, cwd=ROOT)
    assert ok.returncode == 0 and ok.stdout == ""


def test_rule_wording():
    sec = schema.Section({"n": schema.key(schema.integer(1, 6), default=1)})
    assert schema.check_table("f: [s]", {}, sec) == {"n": 1}
    with pytest.raises(InputError, match=r"^f: \[s\] n = 0 must be an integer in 1\.\.6$"):
        schema.check_table("f: [s]", {"n": 0}, sec)
    with pytest.raises(InputError, match=r"^f: \[s\] unknown key 'm' \(allowed: n\)$"):
        schema.check_table("f: [s]", {"m": 0}, sec)
