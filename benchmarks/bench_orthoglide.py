"""Benchmark: the Orthoglide's kinematics, its certified enclosures and its useful zone.

Run by hand: ``python benchmarks/bench_orthoglide.py``. Prints its figures: IK and the
postures (``J⁻¹``, λ, ``det A``) of 10⁶ points, ``box_bounds`` of 10⁵ boxes, and the
preset's useful zone computed from scratch (no shipped file, no cache).
"""

from __future__ import annotations

import time

import numpy as np

from pkmcheck.kinematics import preset
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.zone import compute_spatial_zone, geometry_key

N = 1_000_000
BOXES = 100_000


def _best(run: object, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    machine = preset("orthoglide")
    kin = OrthoglideMechanism.from_description(machine)
    rng = np.random.default_rng(0)
    points = rng.uniform(-60.0, 120.0, size=(N, 3))
    kin.postures(points[:1000])  # warm up
    ik = _best(lambda: kin.inverse_kinematics(points))
    post = _best(lambda: kin.postures(points))
    print(f"inverse kinematics, {N:,} points: {ik * 1e3:.1f} ms ({N / ik:,.0f} points/s)")
    print(f"IK + J⁻¹ + λ + det A, {N:,} points: {post * 1e3:.1f} ms ({N / post:,.0f} points/s)")
    lo = rng.uniform(-60.0, 120.0, size=(BOXES, 3))
    hi = lo + rng.uniform(0.0, 5.0, size=(BOXES, 3))
    boxes = _best(lambda: kin.box_bounds(lo, hi, (0.01, 0.01)))
    print(f"box_bounds, {BOXES:,} boxes: {boxes * 1e3:.1f} ms ({BOXES / boxes:,.0f} boxes/s)")
    key = geometry_key(machine)
    t0 = time.perf_counter()
    zone = compute_spatial_zone(key)
    dt = time.perf_counter() - t0
    print(
        f"useful zone of orthoglide from scratch: {dt:.2f} s (joint cube {zone.zone.side:.3f} mm,"
        f" verified {zone.verified}; inscribed cube {zone.inscribed_cube.side:.3f} mm)"
    )


if __name__ == "__main__":
    main()
