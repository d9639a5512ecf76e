"""The free-surface angle's cost per frame on a paper-sized bed (7524 spheres): the median of 7 calls, printed.
A benchmark, not a test (the time depends on the machine and its load).

    /usr/bin/python3 bench/speed/angle_cost.py
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from analysis.model.angle import free_surface_angle  # noqa: E402
from tests.synthetic.synthetic_bed import paper_like_bed  # noqa: E402


def main() -> int:
    b = paper_like_bed(52.6, seed=1)
    free_surface_angle(b.points, b.radii, 0.05)
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        free_surface_angle(b.points, b.radii, 0.05)
        times.append(time.perf_counter() - t0)
    print(f"free_surface_angle, {len(b.radii)} spheres: median {1e3 * statistics.median(times):.1f} ms a frame")
    return 0


if __name__ == "__main__":
    sys.exit(main())
