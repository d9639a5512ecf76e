"""``runs/<preset>/slurm/submissions.jsonl``: one JSON line per submission (array and collect job ids, the
array task of each run, threads, partition, account, table), appended, never rewritten."""
from __future__ import annotations

import json
import os


def _path(runs_dir: str) -> str:
    return os.path.join(runs_dir, "slurm", "submissions.jsonl")


def submissions(runs_dir: str) -> list[dict]:
    """The recorded submissions of this study/preset, oldest first."""
    out = []
    try:
        with open(_path(runs_dir), encoding="utf-8") as f:
            for ln in f:
                try:
                    out.append(json.loads(ln))
                except ValueError:
                    continue
    except OSError:
        pass
    return out


def record(runs_dir: str, entry: dict) -> None:
    """Append one submission."""
    with open(_path(runs_dir), "a", encoding="utf-8") as f:
        f.write(json.dumps(entry, sort_keys=True) + "\n")


def job_ids(subs: list[dict]) -> set[str]:
    """Every array and collect job id of ``subs``."""
    return {j for s in subs for j in (s.get("array_job"), s.get("collect_job")) if j}
