"""analysis.report.animation: GIF and MP4 of a run's frames, read back (PIL, ffprobe); frame choice; where the
drum's reference mark is drawn (the drum turns clockwise on the picture: x right, z up, seen from -y)."""
from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from analysis.report.animation import pick_frames, write_animation
from analysis.errors import InputError
from tests.synthetic.synthetic_flow import shear_bed_frames

R = 0.05
OFFSETS = np.array([[-3e-3, 0, 0], [0, 0, 0], [3e-3, 0, 0]])      # a three-sphere rod clump
RADII = np.full(3, 2.242e-3)


def small_frames(n_frames=5, phases=None):
    return shear_bed_frames(n_clumps=60, n_frames=n_frames, layer_depth=0.015, surface_speed=0.2, advect=True,
                            member_offsets=OFFSETS, member_radii=RADII, phases=phases, seed=1)


def _with_drum_angles(frames, angles):
    """The same frames with the drum turned by ``angles`` [rad] about +y."""
    a = 0.5 * np.asarray(angles, float)
    q = np.column_stack([np.cos(a), np.zeros(len(a)), np.sin(a), np.zeros(len(a))])
    return dataclasses.replace(frames, drum_quat=q)


def _red_centroid(img: Image.Image) -> np.ndarray:
    """Centroid (column, row) of the reference mark's red pixels."""
    rgb = np.asarray(img.convert("RGB")).astype(int)
    red = (rgb[..., 0] > 170) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)
    assert red.sum() > 10
    rows, cols = np.nonzero(red)
    return np.array([cols.mean(), rows.mean()])


def test_gif_has_every_frame_at_its_size_and_rate(tmp_path):
    f = small_frames(5)
    info = write_animation(f, tmp_path / "a.gif", R, size_px=160, fps=8)
    with Image.open(info.path) as im:
        assert im.format == "GIF" and im.size == (160, 160) and im.n_frames == 5
        assert im.info["duration"] in (120, 130) and im.info.get("loop") == 0     # 1/8 s in GIF's 1/100 s
        assert info.fps == pytest.approx(1000.0 / im.info["duration"])
    assert info.n_frames == 5 and info.bytes == info.path.stat().st_size and info.bytes_per_frame > 0
    assert (info.width, info.height, info.format) == (160, 160, "gif")


def test_the_reference_mark_turns_clockwise_with_the_drum(tmp_path):
    # drum body +x at angles 0, pi/2 and pi about +y: right of the axis, below it, left of it
    f = _with_drum_angles(small_frames(3), [0.0, 0.5 * math.pi, math.pi])
    info = write_animation(f, tmp_path / "m.gif", R, size_px=200)
    centre = np.array([100.0, 100.0])
    where = []
    with Image.open(info.path) as im:
        for k in range(3):
            im.seek(k)
            where.append(_red_centroid(im) - centre)            # (right, down) in pixels
    assert where[0][0] > 70 and abs(where[0][1]) < 10              # at +x
    assert where[1][1] > 70 and abs(where[1][0]) < 10              # at -z (rows grow downwards)
    assert where[2][0] < -70 and abs(where[2][1]) < 10             # at -x


def test_frames_differ_and_show_the_bed(tmp_path):
    info = write_animation(small_frames(3), tmp_path / "b.gif", R, size_px=200)
    pics = []
    with Image.open(info.path) as im:
        for k in range(3):
            im.seek(k)
            pics.append(np.asarray(im.convert("RGB")).astype(int))
    assert np.abs(pics[1] - pics[0]).sum() > 0
    # the bed lies below the axis: the lower half has far more non-white pixels than the upper half
    ink = (pics[0].sum(axis=2) < 600)
    assert ink[110:, :].sum() > 3 * ink[:90, 40:160].sum()


@pytest.mark.skipif(shutil.which("ffprobe") is None, reason="ffmpeg not installed")
def test_mp4_has_every_frame(tmp_path):
    info = write_animation(small_frames(6), tmp_path / "a.mp4", R, size_px=128, fps=12)
    out = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                          "stream=codec_name,width,height,nb_read_frames", "-of", "json", str(info.path)],
                         capture_output=True, text=True, check=True)
    stream = json.loads(out.stdout)["streams"][0]
    assert stream["codec_name"] == "h264" and (stream["width"], stream["height"]) == (128, 128)
    assert int(stream["nb_read_frames"]) == 6 and info.n_frames == 6


def test_frame_choice_by_phase_and_thinning():
    f = small_frames(10, phases=["settle"] * 3 + ["spinup"] * 3 + ["measure"] * 4)
    assert list(pick_frames(f, ("measure",))) == [6, 7, 8, 9]
    assert list(pick_frames(f, ("settle", "measure"), max_frames=100)) == [0, 1, 2, 6, 7, 8, 9]
    thin = pick_frames(f, None, max_frames=4)
    assert len(thin) == 4 and thin[0] == 0 and thin[-1] == 9 and np.all(np.diff(thin) > 0)
    with pytest.raises(InputError):
        pick_frames(dataclasses.replace(f, phase=np.zeros(10, np.int8)), ("measure",))


def test_bad_format_or_size_is_one_clear_error(tmp_path):
    f = small_frames(2)
    with pytest.raises(InputError, match="format"):
        write_animation(f, tmp_path / "a.avi", R)
    with pytest.raises(InputError, match="even"):
        write_animation(f, tmp_path / "a.mp4", R, size_px=201)
