"""Per-step instruction counts from two callgrind_annotate --inclusive=yes listings (N1 and N2 steps).

    callgrind_summary.py A.txt N1 B.txt N2  -> JSON on stdout

(cost(N2) - cost(N1)) / (N2 - N1) per function: the steady per-step cost, without loading and the
collider's first full sort. Shares are of Scene::moveToNextTimeStep (one whole step).
"""
import json
import re
import sys

WANT = {
    "step": "yade::Scene::moveToNextTimeStep()",
    "InteractionLoop": "yade::InteractionLoop::action()",
    "collider": "yade::InsertionSortCollider::action()",
    "NewtonIntegrator": "yade::NewtonIntegrator::action()",
    "Clump::moveMembers": "yade::Clump::moveMembers",
    "Law2_ScGeom_MindlinPhys_Mindlin": "yade::Law2_ScGeom_MindlinPhys_Mindlin::go(",
    "Ig2_Sphere_Sphere_ScGeom": "yade::Ig2_Sphere_Sphere_ScGeom::go(",
    "Ig2_Facet_Sphere_ScGeom": "yade::Ig2_Facet_Sphere_ScGeom::go(",
    "Ip2_FrictMat_FrictMat_MindlinPhys": "yade::Ip2_FrictMat_FrictMat_MindlinPhys::go(",
    "RotationEngine": "yade::RotationEngine::apply(",
    "ForceResetter": "yade::ForceResetter::action()",
}
LINE = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.*)$")


def costs(path: str) -> dict[str, int]:
    """Inclusive Ir per wanted function (the non-thunk entry; 0 if absent)."""
    out = {k: 0 for k in WANT}
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = LINE.match(line)
            if not m or "thunk" in m.group(2):
                continue
            for k, name in WANT.items():
                if name in m.group(2):
                    out[k] = max(out[k], int(m.group(1).replace(",", "")))
    return out


def main(a: str, n1: str, b: str, n2: str) -> dict:
    c1, c2, d = costs(a), costs(b), int(n2) - int(n1)
    per = {k: (c2[k] - c1[k]) / d for k in WANT}
    step = per["step"] or 1.0
    return {"what": "callgrind instructions per step of the paper drum (centre point, steady rotation, 1 thread), "
                    f"(cost at {n2} steps - cost at {n1}) / {d}", "per_step_instructions": {k: round(v) for k, v in per.items()},
            "share_of_step": {k: round(v / step, 4) for k, v in per.items() if k != "step"}}


if __name__ == "__main__":
    print(json.dumps(main(*sys.argv[1:5]), indent=1))
