"""Union-of-spheres geometry against closed forms, and the committed acerola clump template."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from analysis.model import clump_shape as cs
from analysis.paths import ROOT

STUDY = ROOT / "studies" / "acerola_ccd"
TEMPLATE = STUDY / "clump_template.json"
R = 2.0e-3  # m
RHO = 1344.85  # kg/m^3


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q


def _lens(d: float, r: float) -> tuple[float, float]:
    """Union volume and area of two spheres of radius r at distance d < 2r (spherical caps)."""
    h = r - d / 2.0
    cap_v = np.pi * h * h * (3.0 * r - h) / 3.0
    return 2.0 * (4.0 / 3.0 * np.pi * r ** 3 - cap_v), 2.0 * (4.0 * np.pi * r * r - 2.0 * np.pi * r * h)


# ---------------------------------------------------------------- single sphere
def test_single_sphere_volume_area_inertia():
    c = np.array([[1e-3, -2e-3, 0.5e-3]])
    mp = cs.mass_properties(c, [R], RHO)
    v = 4.0 / 3.0 * np.pi * R ** 3
    assert mp["volume"] == pytest.approx(v, rel=2e-4)
    assert mp["centre_of_mass"] == pytest.approx(c[0], abs=1e-8)
    np.testing.assert_allclose(np.diag(mp["inertia"]), 0.4 * RHO * v * R * R, rtol=5e-4)
    assert np.max(np.abs(mp["inertia"] - np.diag(np.diag(mp["inertia"])))) < 1e-6 * mp["inertia"][0, 0]
    s = cs.surface_area(c, [R])
    assert s == pytest.approx(4.0 * np.pi * R * R, rel=1e-12)
    assert cs.wadell_sphericity(v, s) == pytest.approx(1.0, rel=1e-12)


def test_single_sphere_silhouette_is_a_circle():
    a, p = cs.projected_area_perimeter(np.zeros((1, 3)), [R], cs.view_directions(7))
    np.testing.assert_allclose(a, np.pi * R * R, rtol=1e-12)
    np.testing.assert_allclose(p, 2.0 * np.pi * R, rtol=1e-12)
    np.testing.assert_allclose(cs.form_factor(a, p), 1.0, rtol=1e-12)


# ---------------------------------------------------------------- two spheres
@pytest.mark.parametrize("d_over_r", [0.3, 1.0, 1.7])
def test_two_spheres_union_volume_and_area_lens_formula(d_over_r):
    d = d_over_r * R
    c = np.array([[0.0, 0.0, 0.0], [d, 0.0, 0.0]]) @ _rotation(3).T
    v, s = _lens(d, R)
    assert cs.union_volume(c, [R, R]) == pytest.approx(v, rel=1e-4)
    assert cs.surface_area(c, [R, R]) == pytest.approx(s, rel=1e-4)
    assert cs.sphere_volumes_sum([R, R]) > v


def test_union_volume_converges_below_0p2_percent():
    c = np.array([[0.0, 0.0, 0.0], [1.1 * R, 0.3 * R, 0.2 * R]])
    v, _ = _lens(float(np.linalg.norm(c[1])), R)
    errors = [abs(cs.union_volume(c, [R, R], n) / v - 1.0) for n in (50, 100, 400)]
    assert errors[-1] < 2e-4 and errors[-1] < errors[0]


def test_disjoint_spheres_inertia_parallel_axis():
    c = np.array([[-3e-3, 0.0, 0.0], [3e-3, 0.0, 0.0]])
    mp = cs.mass_properties(c, [R, R], RHO)
    m1 = RHO * 4.0 / 3.0 * np.pi * R ** 3
    assert mp["mass"] == pytest.approx(2 * m1, rel=2e-4)
    expected = np.diag([2 * 0.4 * m1 * R * R, 2 * (0.4 * m1 * R * R + m1 * 9e-6), 2 * (0.4 * m1 * R * R + m1 * 9e-6)])
    np.testing.assert_allclose(mp["inertia"], expected, rtol=5e-4, atol=1e-6 * expected[1, 1])


def test_sphere_inside_sphere_counts_once():
    c = np.array([[0.0, 0.0, 0.0], [0.5e-3, 0.0, 0.0]])
    radii = [R, 1.0e-3]
    assert cs.union_volume(c, radii) == pytest.approx(4.0 / 3.0 * np.pi * R ** 3, rel=2e-4)
    assert cs.surface_area(c, radii) == pytest.approx(4.0 * np.pi * R * R, rel=1e-12)


def test_principal_frame_diagonalises_and_centres():
    c = np.array([[0.0, 0.0, 0.0], [1.5 * R, 0.0, 0.0], [0.0, 1.2 * R, 0.0]]) @ _rotation(5).T + 1e-3
    new, moments, _ = cs.principal_frame(c, [R, R, R], RHO)
    mp = cs.mass_properties(new, [R, R, R], RHO)
    assert np.linalg.norm(mp["centre_of_mass"]) < 1e-3 * R
    np.testing.assert_allclose(np.diag(mp["inertia"]), moments, rtol=1e-4)
    assert np.max(np.abs(mp["inertia"] - np.diag(moments))) < 1e-4 * moments[0]
    assert list(moments) == sorted(moments)


# ---------------------------------------------------------------- circles
@pytest.mark.parametrize("d_over_r", [0.2, 1.0, 1.9])
def test_two_circles_area_and_perimeter_closed_form(d_over_r):
    d = d_over_r * R
    theta = np.arccos(d / (2.0 * R))  # half-angle of each circle's covered arc
    area = 2.0 * np.pi * R * R - (2.0 * theta - np.sin(2.0 * theta)) * R * R
    perim = 2.0 * (2.0 * np.pi - 2.0 * theta) * R
    u = np.array([0.6, 0.8])
    c2 = np.array([[1e-3, -2e-3], [1e-3, -2e-3] + d * u])
    a, p = cs.circles_union_area_perimeter(c2, np.array([R, R]))
    assert a == pytest.approx(area, rel=1e-12)
    assert p == pytest.approx(perim, rel=1e-12)


def test_circles_disjoint_and_nested():
    a, p = cs.circles_union_area_perimeter(np.array([[0.0, 0.0], [5e-3, 0.0]]), np.array([R, 1e-3]))
    assert a == pytest.approx(np.pi * (R * R + 1e-6), rel=1e-12)
    assert p == pytest.approx(2.0 * np.pi * (R + 1e-3), rel=1e-12)
    a, p = cs.circles_union_area_perimeter(np.array([[0.0, 0.0], [0.5e-3, 0.0]]), np.array([R, 1e-3]))
    assert (a, p) == (pytest.approx(np.pi * R * R, rel=1e-12), pytest.approx(2.0 * np.pi * R, rel=1e-12))


def test_circle_union_area_matches_raster_including_a_hole():
    t = np.linspace(0.0, 2.0 * np.pi, 9)[:-1]
    ring = 3.0 * R * np.stack([np.cos(t), np.sin(t)], axis=1)  # 8 circles around an uncovered hole
    radii = np.full(8, 1.3 * R)
    a, _ = cs.circles_union_area_perimeter(ring, radii)
    mask, pixel = cs.silhouette_mask(ring, radii, 1200)
    assert a == pytest.approx(mask.sum() * pixel, rel=2e-3)


def test_view_directions_uniform_on_half_sphere():
    d = cs.view_directions(2000)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-12)
    assert np.mean(d[:, 2]) == pytest.approx(0.5, abs=1e-3)      # E[cos] on a hemisphere
    assert np.mean(d[:, 2] ** 2) == pytest.approx(1.0 / 3.0, abs=1e-3)
    assert np.abs(np.mean(d[:, :2], axis=0)).max() < 1e-2


# ---------------------------------------------------------------- committed template
@pytest.fixture(scope="module")
def template():
    return json.loads(TEMPLATE.read_text(encoding="utf-8"))


def test_template_meets_paper_targets(template):
    s = np.array(template["spheres"])
    centres, radii = s[:, :3], s[:, 3]
    assert len(radii) == 12                                   # paper sec. 3.2
    v = cs.union_volume(centres, radii)
    assert v == pytest.approx(3.24e-7, rel=0.01)              # paper sec. 3.2
    assert cs.mean_form_factor(centres, radii, 300) == pytest.approx(0.68, abs=0.02)  # paper Table 1
    assert radii.min() == radii.max() and radii.min() >= 2.0e-3


def test_template_is_in_its_principal_frame(template):
    s = np.array(template["spheres"])
    mp = cs.mass_properties(s[:, :3], s[:, 3], template["density"])
    assert np.linalg.norm(mp["centre_of_mass"]) < 1e-3 * s[0, 3]
    off = mp["inertia"] - np.diag(np.diag(mp["inertia"]))
    assert np.max(np.abs(off)) < 1e-3 * np.min(np.diag(mp["inertia"]))
    np.testing.assert_allclose(np.diag(mp["inertia"]), template["principal_inertia"], rtol=2e-3)


def test_template_mass_is_density_times_union_volume(template):
    s = np.array(template["spheres"])
    assert template["density"] == pytest.approx(1344.85)       # paper Table 1 real density
    assert template["mass"] == pytest.approx(template["density"] * template["union_volume"], rel=1e-12)
    assert template["union_volume"] == pytest.approx(cs.union_volume(s[:, :3], s[:, 3]), rel=2e-3)
    naive = float(np.sum(4.0 / 3.0 * np.pi * s[:, 3] ** 3))
    assert template["sphere_volume_sum"] == pytest.approx(naive, rel=1e-12)
    assert naive > 1.2 * template["union_volume"]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "analysis", "clump", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_cli_regenerates_the_committed_template(tmp_path, template):
    """The committed template is what the command makes, on any x86-64 CPU: the same 12 spheres, each centre and
    radius within 1e-12 m (a picometre; the spheres are ~2 mm). Not byte-identical: the fit's last bit differs
    between CPUs (AMD EPYC vs the machine that made it: 0.006717315049069137 vs ...138)."""
    from analysis.cli.main import main
    out = tmp_path / "t.json"
    assert main(["clump", "--study", str(STUDY), "--out", str(out), "--png", "none"]) == 0
    made, committed = np.array(json.loads(out.read_text())["spheres"]), np.array(template["spheres"])
    assert made.shape == committed.shape == (12, 4)
    assert np.abs(made - committed).max() <= 1e-12


def test_the_template_shape_is_the_study_data(template):
    """The ribbon's taper, bend, jitter and flatness are the study's [clump] table, not code constants."""
    from analysis.study.definition import load_study
    clump, gen = load_study(STUDY).clump, template["generator"]
    assert (gen["taper"], gen["bend_per_r"], gen["jitter_over_r"], gen["width_over_thickness_target"]) == \
        (clump["taper"], clump["bend_per_r"], clump["jitter_over_r"], clump["width_over_thickness"])


def test_a_study_without_the_shape_is_refused_in_one_line(tmp_path, capsys):
    from analysis.cli.main import main
    study = tmp_path / "study"
    study.mkdir()
    text = (STUDY / "study.toml").read_text(encoding="utf-8")
    (study / "study.toml").write_text(text.replace("\nbend_per_r = 0.03", "\n", 1), encoding="utf-8")
    assert main(["clump", "--study", str(study), "--png", "none"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[clump] bend_per_r missing (needed for the clump template)" in err
    assert not (study / "clump_template.json").exists()


def test_unreachable_sphericity_is_refused_in_one_line(tmp_path, capsys):
    from analysis.cli.main import main
    out = tmp_path / "x.json"
    assert main(["clump", "--study", str(STUDY), "--sphericity", "0.2", "--out", str(out), "--png", "none"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--sphericity = 0.2: not reachable" in err
    assert not out.exists()


@pytest.mark.parametrize("args", [["--study", "no/such/study"],
                                  ["--study", str(STUDY), "--volume", "-1", "--png", "none"]])
def test_cli_refuses_bad_input_with_one_line(args, tmp_path):
    res = _cli(*args, "--out", str(tmp_path / "x.json"))
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("error:")
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "x.json").exists()


def test_mean_surface_lever_closed_forms():
    from analysis.model.clump_shape import mean_surface_lever
    r = 2e-3
    # one sphere about its centre: every surface point is at r
    assert mean_surface_lever(np.array([[0.0, 0, 0]]), np.array([r])) == pytest.approx(r, rel=1e-12)
    # two tangent spheres at +-r about the contact point: mean of r sqrt(2 + 2 cos t) = 4/3 r
    two = mean_surface_lever(np.array([[r, 0, 0], [-r, 0, 0]]), np.array([r, r]), n_per_sphere=200000)
    assert two == pytest.approx(4 / 3 * r, rel=3e-3)
