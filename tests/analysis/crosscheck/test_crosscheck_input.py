"""The LIGGGHTS input generator (analysis.crosscheck.liggghts_input) against the study, from first principles.

Every expected number is computed here from study.toml, the clump template and the formulas they name
(E = 2 G (1 + nu); Rayleigh time pi r sqrt(rho/G) / (0.1631 nu + 0.8766); Eq. 12's pull-off 3/2 pi gamma R*),
never read back from the generator.
"""
import json
import math
import re

import numpy as np
import pytest

from analysis.crosscheck import liggghts_input as li
from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.study.definition import load_study

STUDY = ROOT / "studies" / "acerola_ccd"


@pytest.fixture(scope="module")
def study():
    return load_study(STUDY)


@pytest.fixture(scope="module")
def template():
    return json.loads((STUDY / "clump_template.json").read_text())


def _values(text: str, key: str) -> list[float]:
    """The numbers after ``key`` on its (single) line of the input."""
    pat = re.compile(r"(^|\s)" + re.escape(key.strip()) + r"(\s|$)")
    lines = [ln for ln in text.splitlines() if pat.search(ln) and not ln.startswith("#")]
    assert len(lines) == 1, (key, lines)
    tail = pat.split(lines[0], 1)[-1].split()
    out = []
    for tok in tail:
        try:
            out.append(float(tok))
        except ValueError:
            break
    return out


def _fill(case):
    return li.segment_input(case, restart_in=None, rotate=False, max_steps=case.sample_steps,
                            restart_every=case.sample_steps)


# design runs of the study (Table 3 levels, paper run order): physical values of G, e, mu_s, mu_r, gamma. The
# axial points sit at the exact orthogonal alpha of a 16 + 10 + 2 run CCD, sqrt((sqrt(16 * 28) - 16) / 2) =
# 1.6072 (printed 1.607 in Table 3), as the YADE runs' own parameters do
ALPHA = math.sqrt((math.sqrt(16 * 28) - 16) / 2)
RUNS = {27: (6.0e6, 0.5, 0.5, 0.125, 0.06), 23: (6.0e6, 0.5, 0.5, 0.125 - ALPHA * 0.075, 0.06),
        24: (6.0e6, 0.5, 0.5, 0.125 + ALPHA * 0.075, 0.06), 21: (6.0e6, 0.5, 0.5 - ALPHA * 0.3, 0.125, 0.06),
        2: (3.0e6, 0.2, 0.2, 0.2, 0.024), 4: (3.0e6, 0.2, 0.8, 0.2, 0.096)}


@pytest.mark.parametrize("run", sorted(RUNS))
def test_material_numbers_written_are_the_study_run(study, run):
    g, e, mu, mur, _ = RUNS[run]
    text = _fill(li.make_case(study, run))
    young = 2 * g * (1 + 0.25)
    assert _values(text, "youngsModulus peratomtype") == pytest.approx([young, young], rel=1e-8)
    assert _values(text, "poissonsRatio peratomtype") == [0.25, 0.25]
    # peratomtypepair 2: particle-particle, particle-wall, wall-particle, wall-wall
    assert _values(text, "coefficientRestitution peratomtypepair") == pytest.approx([2, e, e, e, e])
    assert _values(text, "coefficientFriction peratomtypepair") == pytest.approx([2, mu, mu, mu, mu])
    assert _values(text, "coefficientRollingFriction peratomtypepair") == pytest.approx([2, mur, mur, mur, mur])
    assert "rolling_friction cdt" in text and "model hertz tangential history" in text


@pytest.mark.parametrize("run", [27, 2])
def test_time_step_is_a_fifth_of_the_member_spheres_rayleigh_time(study, template, run):
    g = RUNS[run][0]
    r, rho, nu = template["radius"], 1344.85, 0.25
    t_r = math.pi * r * math.sqrt(rho / g) / (0.1631 * nu + 0.8766)
    case = li.make_case(study, run)
    text = _fill(case)
    assert _values(text, "timestep")[0] == pytest.approx(0.2 * t_r, rel=1e-8)
    assert case.sample_steps == round(0.04 / (0.2 * t_r))
    assert _values(text, "dump dmp all custom")[0] == case.sample_steps
    if run == 27:      # G = 6 MPa: 2.30e-5 s (README), 1740 steps per 0.04 s sample
        assert 0.2 * t_r == pytest.approx(2.30e-5, rel=2e-3)


def test_counts_clump_and_drum_are_the_studys(study, template):
    case = li.make_case(study, 27)
    text = _fill(case)
    assert _values(text, "nparticles")[0] == 627
    assert _values(text, "nspheres")[0] == 12
    assert _values(text, "density constant")[0] == pytest.approx(1344.85)
    assert _values(text, "mass")[0] == pytest.approx(template["mass"], rel=1e-8)
    ixx, iyy, izz = template["principal_inertia"]
    assert _values(text, "inertia_tensor") == pytest.approx([ixx, 0, 0, iyy, 0, izz], rel=1e-8)
    rows = np.loadtxt(li.case_files(case)["clump.txt"].splitlines())
    assert rows.shape == (12, 4)
    assert rows == pytest.approx(np.asarray(template["spheres"]), abs=1e-12)
    # no rotation while filling; the whole-sample chain: insertion ends on a multiple of the sample
    assert "move/mesh" not in text
    assert case.insert_steps % case.sample_steps == 0


def test_drum_mesh_is_the_closed_48_segment_cylinder(study):
    case = li.make_case(study, 27)
    stl = li.case_files(case)["drum.stl"]
    verts = np.array([[float(v) for v in ln.split()[1:]] for ln in stl.splitlines() if ln.strip().startswith("vertex")])
    assert len(verts) == 3 * 4 * 48                      # 2 wall triangles + 2 cap triangles per segment
    rho = np.hypot(verts[:, 0], verts[:, 2])
    wall = np.isclose(rho, 0.05, atol=1e-9)
    assert np.all(wall | np.isclose(rho, 0.0, atol=1e-12))
    assert np.allclose(np.abs(verts[:, 1]), 0.05)        # L = 0.1 m, centred on the origin


def test_turning_segment_continues_from_its_restart_at_25_rpm(study):
    case = li.make_case(study, 24)
    text = li.segment_input(case, restart_in="restart/r.26100.bin", rotate=True, max_steps=10 * case.sample_steps,
                            restart_every=5 * case.sample_steps)
    assert "read_restart restart/r.26100.bin" in text
    assert "create_box" not in text and "insert/rate/region" not in text and "particletemplate" not in text
    assert re.search(r"move/mesh mesh cad rotate origin 0\. 0\. 0\. axis 0\. 1\. 0\. period 2\.4\b", text)
    assert _values(text, "restart")[0] == 5 * case.sample_steps


def _sjkr_pull_off_brute(k, e_star, r1, r2):
    """Largest net pull of SJKR (F = k A, A = the exact intersection circle of two spheres, or of a sphere and a
    plane when r2 is inf) against Hertz (4/3 E* sqrt(R*) delta^1.5), by a dense scan of the overlap."""
    rs = r1 if math.isinf(r2) else r1 * r2 / (r1 + r2)
    delta = np.linspace(1e-12, 1e-2 * r1, 400_000)
    if math.isinf(r2):
        area = math.pi * (r1 ** 2 - (r1 - delta) ** 2)
    else:
        d = r1 + r2 - delta
        area = math.pi / 4 * (-(d - r1 - r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)) / d ** 2
    net = k * area - 4 / 3 * e_star * math.sqrt(rs) * delta ** 1.5
    return float(net.max())


@pytest.mark.parametrize("run", [27, 4])
def test_matched_cohesion_pulls_off_at_eq12(study, template, run):
    g, gamma = RUNS[run][0], RUNS[run][4]
    r = template["radius"]
    e_star = 2 * g * 1.25 / (2 * (1 - 0.25 ** 2))
    case = li.make_case(study, run, cohesion="matched")
    k_pp, k_pw = _values(_fill(case), "cohesionEnergyDensity peratomtypepair")[1:3]
    # the generator's closed form takes A = 2 pi R* delta (small overlap); the exact area is smaller by
    # delta/(2 r) at the pull-off overlap delta ~ 1e-3 r: 0.1 % here
    assert _sjkr_pull_off_brute(k_pp, e_star, r, r) == pytest.approx(1.5 * math.pi * gamma * r / 2, rel=3e-3)
    assert _sjkr_pull_off_brute(k_pw, e_star, r, math.inf) == pytest.approx(1.5 * math.pi * gamma * r, rel=3e-3)
    off = li.make_case(study, run, cohesion="off")
    assert _values(_fill(off), "cohesionEnergyDensity peratomtypepair") == [2, 0, 0, 0, 0]


def test_seeds_are_distinct_primes_above_10000():
    for seed in (20260640, 20260641, 1):
        s = li.insertion_seeds(seed)
        assert len(set(s)) == 3
        assert all(n > 10000 and all(n % f for f in range(2, int(n ** 0.5) + 1)) for n in s)


def test_unknown_point_and_cohesion_are_input_errors(study):
    with pytest.raises(InputError, match="no design run 29"):
        li.make_case(study, 29)
    with pytest.raises(InputError, match="cohesion"):
        li.make_case(study, 27, cohesion="jkr")


def test_yade_lever_scales_the_rolling_coefficient_to_yades_cap(study, template):
    # YADE's law caps the rolling moment at mu_r r Fn between spheres and mu_r 1.5 r Fn on the wall; cdt's
    # torque is rmu R* Fn with R* = r r / (r + r) = r/2 between spheres and R* = r on a wall
    r = template["radius"]
    mu_r = RUNS[24][3]
    case = li.make_case(study, 24, lever="yade")
    rmu = _values(_fill(case), "coefficientRollingFriction peratomtypepair")
    assert rmu[1] * (r / 2) == pytest.approx(mu_r * r)
    assert rmu[2] * r == pytest.approx(mu_r * 1.5 * r)
    assert case.label == "run24_leveryade"
    with pytest.raises(InputError, match="lever"):
        li.make_case(study, 24, lever="edem")


def test_insertion_box_lies_inside_the_drum_and_its_floor_can_be_raised(study, template):
    for floor in (-0.05, 0.25):
        case = li.make_case(study, 4, insert_floor=floor)
        box = _values(_fill(case), "region ins block")
        x0, x1, y0, y1, z0, z1 = box
        assert z0 == pytest.approx(floor * 0.05)
        # all_in: a clump (bounding radius rb) inserted anywhere in the box stays inside the drum
        assert math.hypot(max(abs(x0), abs(x1)), max(abs(z0), abs(z1))) < 0.05
        assert max(abs(y0), abs(y1)) < 0.05
    with pytest.raises(InputError, match="insert floor"):
        li.make_case(study, 4, insert_floor=0.9)
