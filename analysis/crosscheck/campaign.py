"""``python3 -m analysis crosscheck``: its four actions on a study's design points (docs/crosscheck.md):
``input`` writes a point's LIGGGHTS input files, ``status`` says which points are done, ``run`` runs (or resumes,
or skips) each point in turn (analysis.crosscheck.runner) and rewrites the table, ``table`` the table and figure
alone (analysis.crosscheck.table)."""
from __future__ import annotations

import os

from analysis.crosscheck import liggghts_input as li
from analysis.crosscheck import runner, table
from analysis.errors import InputError
from analysis.study.definition import load_study


def parse_points(text: str | None, default: list[int]) -> list[int]:
    """'27,28,21-24' -> [27, 28, 21, 22, 23, 24], ``default`` for none; InputError on anything else."""
    if text is None or not str(text).strip():
        return list(default)
    out: list[int] = []
    for tok in str(text).split(","):
        tok = tok.strip()
        try:
            if "-" in tok:
                a, b = (int(v) for v in tok.split("-", 1))
                if b < a:
                    raise ValueError
                out += range(a, b + 1)
            else:
                out.append(int(tok))
        except ValueError:
            raise InputError(f"points: {tok!r} is not a run number or range (e.g. 1,2,5-8)") from None
    return out


def crosscheck(action: str, study_dir: str, points: str | None = None, preset: str | None = None,
               cohesion: str = "matched", lever: str = "rstar", insert_floor: float = li.INSERT_FLOOR,
               liggghts: str = runner.LIGGGHTS, nice: int = 19, root: str | None = None, out: str | None = None) -> int:
    """Do ``action`` on the design runs ``points`` names (default: the study's [crosscheck] points) with the drum
    of ``preset`` (default: the [crosscheck] preset); 0, or 1 when a run failed. ``root``: where the point folders
    go (default ``<study>/crosscheck/liggghts_cdt``); ``out``: the input files' folder (action ``input``)."""
    study = load_study(study_dir)
    rules = li.rules(study)           # a study without [crosscheck] is refused here, in one line
    points = parse_points(points, rules["points"])
    preset = preset or rules["preset"]
    cases = [li.make_case(study, p, preset, cohesion, lever=lever, insert_floor=insert_floor)
             for p in points]   # unknown points fail here
    folders = root or os.path.join(str(study.directory), "crosscheck", runner.CODE)
    if action == "input":
        out = out or "."
        for c in cases:
            folder = os.path.join(out, c.label) if len(cases) > 1 else out
            os.makedirs(folder, exist_ok=True)
            files = dict(li.case_files(c))
            s = c.settings
            files["in.seg00"] = li.segment_input(
                c, restart_in=None, rotate=False, restart_every=c.sample_steps,
                max_steps=int(s["settle_max_time"] / c.dt / c.sample_steps + 2) * c.sample_steps)
            for name, text in files.items():
                with open(os.path.join(folder, name), "w", encoding="utf-8") as f:
                    f.write(text)
            print(f"{folder}: {', '.join(sorted(files))} (dt {c.dt:.4g} s, E {c.young:.4g} Pa, mu_r "
                  f"{c.params['rolling_friction']}, k_pp {c.k_pp:.4g} J/m^3)")
        return 0
    if action == "status":
        for c in cases:
            folder = runner.point_folder(folders, c)
            state = ("done" if os.path.isfile(os.path.join(folder, "summary.json"))
                     else "partial" if os.path.isdir(folder + ".partial") else "pending")
            print(f"{c.label}: {state}")
        return 0
    if action == "run":
        exe = runner.find_liggghts(liggghts)
        failed = []
        for c in cases:
            s = runner.run_point(c, folders, exe, nice=nice)
            a = s.get("angle") or {}
            print(f"crosscheck: {c.label}: {s['status']}, angle {a.get('mean_deg')} +- SE {a.get('se_deg')} deg, "
                  f"flags {s.get('flags')}", flush=True)
            if s["status"] == "failed":
                failed.append(c.label)
        if preset == rules["preset"] and root is None:
            paths = table.write_table(study)
            print(f"crosscheck: table {paths['md']}")
        if failed:
            print(f"crosscheck: failed: {', '.join(failed)}")
            return 1
        return 0
    paths = table.write_table(study)
    print(f"crosscheck: {paths['md']}, {paths['csv']}, {paths['png']}")
    return 0
