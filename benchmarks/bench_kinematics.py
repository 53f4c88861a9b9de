"""Benchmark: inverse kinematics and amplification factors of 10⁶ points, and the zones.

Run by hand: ``python benchmarks/bench_kinematics.py``. Prints its figures.
"""

from __future__ import annotations

import time

import numpy as np

from pkmcheck.kinematics import preset
from pkmcheck.mechanisms import kinematics_for
from pkmcheck.zone import useful_zone

N = 1_000_000


def main() -> None:
    kin = kinematics_for(preset("isotropic"))
    rng = np.random.default_rng(0)
    points = rng.uniform([150.0, -100.0], [650.0, 300.0], size=(N, 2))
    kin.postures(points[:1000])  # warm up
    best_ik = best_postures = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        kin.inverse_kinematics(points)
        t1 = time.perf_counter()
        kin.postures(points)
        t2 = time.perf_counter()
        best_ik, best_postures = min(best_ik, t1 - t0), min(best_postures, t2 - t1)
    print(f"inverse kinematics, {N:,} points: {best_ik * 1e3:.1f} ms ({N / best_ik:,.0f} points/s)")
    print(
        f"IK + J⁻¹ + λ + det A, {N:,} points: {best_postures * 1e3:.1f} ms"
        f" ({N / best_postures:,.0f} points/s)"
    )
    for name in ("isotropic", "biglide", "ppp"):
        machine = preset(name)
        t0 = time.perf_counter()
        zone = useful_zone(machine)
        dt = time.perf_counter() - t0
        print(f"useful zone of {name}: {dt:.2f} s (side {zone.zone.side:.3f} mm)")


if __name__ == "__main__":
    main()
