"""Animation of a run's cross-section from its raw frames (no YADE): GIF (default) or MP4.

Each picture shows the member spheres of every clump, rebuilt with :func:`analysis.study.frames.frame_spheres`
and projected on the x-z plane (the whole drum length, seen from -y: x to the right, z up, so the drum
turns clockwise), drawn as discs to scale, nearest (smallest y) on top and coloured by their clump's
speed |v| [m/s]; the drum circle with a red reference mark and grey ticks every 45 deg that turn with the
drum (from ``drum_quat``: the drum body's +x point and its rotations); the time [s] and phase in the top
left corner, the speed scale in the bottom right.

Formats (by the file's extension): ``.gif`` written with PIL (one 128-colour palette shared by all
pictures, built from three of them and the colour map, no dithering); ``.mp4`` piped to ffmpeg (H.264,
yuv420p, CRF 23, one thread).  Measured at 400 px on a synthetic bed of 627 study clumps (7,524
spheres, tests.synthetic.synthetic_flow, 80 pictures): GIF 1.56 MB (19.5 kB per picture), MP4 0.53 MB (6.7 kB
per picture); drawing ~0.19 s per picture.
"""
from __future__ import annotations

import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from analysis.errors import InputError  # noqa: E402
from analysis.study.frames import PHASES, Frames, frame_spheres, quat_to_matrix  # noqa: E402

FORMATS = (".gif", ".mp4")
GIF_COLOURS = 128   # palette size of a GIF (4 fixed: black, white, the mark's red, the ticks' grey)


@dataclass(frozen=True)
class AnimationInfo:
    """What was written: path, format ('gif'/'mp4'), pictures, pixel size, frame rate [1/s] as stored
    (a GIF's is rounded to whole 1/100 s per picture), bytes."""
    path: Path
    format: str
    n_frames: int
    width: int
    height: int
    fps: float
    bytes: int

    @property
    def bytes_per_frame(self) -> float:
        return self.bytes / self.n_frames


def pick_frames(frames: Frames, phases: tuple[str, ...] | None = None, max_frames: int = 120) -> np.ndarray:
    """Indices of the frames of ``phases`` (None: all), evenly thinned to at most ``max_frames``."""
    idx = np.arange(frames.n_frames) if phases is None else np.flatnonzero(
        np.isin(frames.phase, [PHASES.index(p) for p in phases]))
    if idx.size == 0:
        raise InputError(f"animation: no frames in phases {phases!r}")
    if idx.size > max_frames:
        idx = idx[np.unique(np.round(np.linspace(0, idx.size - 1, max_frames)).astype(int))]
    return idx


def speed_scale(frames: Frames, indices: np.ndarray) -> float:
    """Default top of the colour scale [m/s]: the 99th percentile of the clumps' speeds over the
    measuring frames among ``indices`` (all of ``indices`` if none is; the fill's fall would set it)."""
    meas = indices[frames.phase[indices] == PHASES.index("measure")]
    v = np.linalg.norm(frames.vel[meas if meas.size else indices].astype(float), axis=-1)
    return max(float(np.percentile(v, 99)), 1e-6)


class _Canvas:
    """One matplotlib figure reused for every picture (the discs are replaced each time)."""

    def __init__(self, drum_radius: float, size_px: int, vmax: float, cmap: str):
        self.big_r, self.vmax = float(drum_radius), float(vmax)
        self.cmap = plt.get_cmap(cmap)
        self.fig = plt.figure(figsize=(size_px / 100.0, size_px / 100.0), dpi=100)
        ax = self.ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))
        lim = 1.09 * self.big_r
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.add_patch(Circle((0, 0), self.big_r, fill=False, edgecolor="black", linewidth=1.6, zorder=3))
        ax.plot([0], [0], "k+", markersize=6, zorder=3)
        self.ticks = [ax.plot([], [], "-", color="#d62728" if i == 0 else "#737373", linewidth=3.0 if i == 0 else 1.2,
                              solid_capstyle="butt", zorder=4)[0] for i in range(8)]
        self.text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=9,
                            family="monospace")
        cax = self.fig.add_axes((0.72, 0.055, 0.25, 0.018))   # bottom right corner, outside the drum
        cax.set_zorder(5)                                      # above the drum's outline
        sm = plt.cm.ScalarMappable(cmap=self.cmap, norm=plt.Normalize(0.0, self.vmax))
        cb = self.fig.colorbar(sm, cax=cax, orientation="horizontal")
        cb.ax.tick_params(labelsize=7, length=2, pad=1)
        cb.ax.xaxis.set_label_position("top")
        cb.set_label("speed [m/s]", fontsize=7, labelpad=2)
        self.discs = None

    def draw(self, frames: Frames, k: int, label: str) -> np.ndarray:
        """RGB picture (H, W, 3) uint8 of frame ``k``."""
        pts, rad = frame_spheres(frames, k)
        speed = np.repeat(np.linalg.norm(frames.vel[k].astype(float), axis=1), frames.member_radii.shape[1])
        order = np.argsort(-pts[:, 1], kind="stable")      # far (large y) first, nearest on top
        if self.discs is not None:
            self.discs.remove()
        self.discs = EllipseCollection(2 * rad[order], 2 * rad[order], np.zeros(len(order)), units="xy",
                                       offsets=pts[order][:, [0, 2]], offset_transform=self.ax.transData,
                                       facecolors=self.cmap(np.clip(speed[order] / self.vmax, 0.0, 1.0)),
                                       edgecolors=(0.1, 0.1, 0.1, 0.6), linewidths=0.2, zorder=2)
        self.ax.add_collection(self.discs)
        rot = quat_to_matrix(frames.drum_quat[k])
        for i, line in enumerate(self.ticks):
            a = i * math.pi / 4.0
            d = rot @ np.array([math.cos(a), 0.0, math.sin(a)])
            inner, outer = (0.90, 1.07) if i == 0 else (0.95, 1.03)
            line.set_data([inner * self.big_r * d[0], outer * self.big_r * d[0]],
                          [inner * self.big_r * d[2], outer * self.big_r * d[2]])
        self.text.set_text(label)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        plt.close(self.fig)


def _label(frames: Frames, k: int, i: int, n: int) -> str:
    return f"t = {frames.time[k]:6.3f} s\n{PHASES[int(frames.phase[k])]:<7s} {i + 1}/{n}"


def gif_duration_ms(fps: float) -> int:
    """Display time of a GIF picture [ms] for ``fps``: GIF counts in 1/100 s (at least 2: browsers slow
    shorter delays down)."""
    return 10 * max(int(round(100.0 / fps)), 2)


def _write_gif(pictures: list[np.ndarray], path: Path, fps: float, strip: np.ndarray) -> None:
    """GIF of ``pictures``; one palette for all, from three of them and ``strip`` (the colour map's
    colours, (k, 3) uint8), plus black, white and the marks' colours."""
    from PIL import Image

    imgs = [Image.fromarray(p) for p in pictures]
    sample = [imgs[i] for i in sorted({0, len(imgs) // 2, len(imgs) - 1})]
    w, h = imgs[0].size
    montage = Image.new("RGB", (w, h * len(sample) + 2 * len(strip)))
    for j, im in enumerate(sample):
        montage.paste(im, (0, j * h))
    montage.paste(Image.fromarray(np.repeat(strip[None], 2 * len(strip), axis=0)[:, :w]), (0, h * len(sample)))
    fixed = [(0, 0, 0), (255, 255, 255), (214, 39, 40), (115, 115, 115)]    # ink, paper, mark, ticks
    colours = montage.quantize(colors=GIF_COLOURS - len(fixed), method=Image.Quantize.MEDIANCUT).getpalette()
    palette = Image.new("P", (1, 1))
    palette.putpalette([c for rgb in fixed for c in rgb] + colours[:3 * (GIF_COLOURS - len(fixed))])
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in imgs]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=gif_duration_ms(fps), loop=0,
                   optimize=False)


def _write_mp4(pictures: list[np.ndarray], path: Path, fps: float, strip: np.ndarray | None = None) -> None:
    exe = shutil.which("ffmpeg")
    if exe is None:
        raise InputError(f"{path}: MP4 needs ffmpeg (apt-get install -y ffmpeg), or write a .gif")
    h, w = pictures[0].shape[:2]
    cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", f"{fps:g}", "-i", "-", "-c:v", "libx264", "-threads", "1", "-pix_fmt", "yuv420p", "-crf", "23",
           "-movflags", "+faststart", str(path)]
    res = subprocess.run(cmd, input=b"".join(p.tobytes() for p in pictures), capture_output=True)
    if res.returncode != 0:
        raise InputError(f"{path}: ffmpeg failed ({res.stderr.decode(errors='replace').strip()[-300:]})")


def write_animation(frames: Frames, path: str | Path, drum_radius: float, phases: tuple[str, ...] | None = None,
                    max_frames: int = 120, size_px: int = 400, fps: float = 10.0, vmax: float | None = None,
                    cmap: str = "viridis") -> AnimationInfo:
    """Animate the frames of ``phases`` (None: all, in time order; thinned to ``max_frames``) into
    ``path`` (.gif or .mp4), pictures ``size_px`` square (even, for MP4), ``fps`` pictures per second,
    colour scale 0..``vmax`` m/s (default :func:`speed_scale`).  Returns what was written."""
    path = Path(path)
    fmt = path.suffix.lower()
    if fmt not in FORMATS:
        raise InputError(f"{path}: unknown animation format {fmt!r} (allowed {', '.join(FORMATS)})")
    if not (size_px >= 64 and size_px % 2 == 0 and fps > 0):
        raise InputError(f"size {size_px!r} px, fps {fps!r}: expected an even size >= 64 and fps > 0")
    idx = pick_frames(frames, phases, max_frames)
    canvas = _Canvas(drum_radius, size_px, speed_scale(frames, idx) if vmax is None else vmax, cmap)
    try:
        pictures = [canvas.draw(frames, int(k), _label(frames, int(k), i, len(idx))) for i, k in enumerate(idx)]
    finally:
        canvas.close()
    strip = (255 * plt.get_cmap(cmap)(np.linspace(0.0, 1.0, min(size_px, 256)))[:, :3]).astype(np.uint8)
    (_write_gif if fmt == ".gif" else _write_mp4)(pictures, path, fps, strip)
    h, w = pictures[0].shape[:2]
    rate = 1000.0 / gif_duration_ms(fps) if fmt == ".gif" else float(fps)
    return AnimationInfo(path, fmt[1:], len(pictures), w, h, rate, path.stat().st_size)
