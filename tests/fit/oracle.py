"""An independent brute-force placement oracle for the tests.

It shares no code with :mod:`pkmcheck.fit` beyond the interpreter and the kinematics
module: its own dense sampling of lines and XY arcs, the postures of
:meth:`pkmcheck.mechanisms.Prr2Mechanism.postures` (joints, leg/rail cosines, det A, λ),
and an exhaustive search over a grid of shifts refined around its best cells.

Which points move with the G54 offset is read off two interpretations (at offsets 0 and
(100, 100, 0)); lines between a point that moves and one that does not stretch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.kinematics import MachineDescription
from pkmcheck.mechanisms import kinematics_for

FloatArray = npt.NDArray[np.float64]

STEP_MM = 0.5  # sampling of the path


def dense_points(motions: Motions, moved: Motions) -> tuple[FloatArray, FloatArray]:
    """Machine XY points ``(K, 2)`` along every motion and their weights (1: moves with
    the offset, 0: does not), from the motions at offset 0 and at offset (100, 100, 0)."""
    ws = (moved.start[:, 0] - motions.start[:, 0]) / 100.0
    we = (moved.end[:, 0] - motions.end[:, 0]) / 100.0
    pts: list[FloatArray] = []
    wts: list[FloatArray] = []
    for i in range(len(motions)):
        s, e = motions.start[i, :2], motions.end[i, :2]
        if motions.kind[i] == MotionKind.ARC:
            assert motions.plane[i] == 0, "the oracle samples XY arcs only"
            c = motions.center[i, :2]
            a0 = np.arctan2(*(s - c)[::-1])
            a1 = np.arctan2(*(e - c)[::-1])
            d = int(motions.direction[i])
            sweep = (a1 - a0) % (2 * np.pi) if d > 0 else -((a0 - a1) % (2 * np.pi))
            if sweep == 0.0:
                sweep = 2 * np.pi * d
            r = float(np.hypot(*(s - c)))
            n = max(2, int(abs(sweep) * r / STEP_MM) + 2)
            ang = a0 + sweep * np.linspace(0.0, 1.0, n)
            p = c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        else:
            n = max(2, int(np.hypot(*(e - s)) / STEP_MM) + 2)
            u = np.linspace(0.0, 1.0, n)
            p = s + u[:, None] * (e - s)
        pts.append(p)
        wts.append(np.linspace(ws[i], we[i], p.shape[0]))
    return np.concatenate(pts), np.concatenate(wts)


@dataclass
class Oracle:
    """Margins of shifted programs on a resolved machine."""

    machine: MachineDescription
    points: FloatArray
    weights: FloatArray

    def margins(self, deltas: FloatArray) -> FloatArray:
        """XY margin of each shift ``(M, 2)`` (mm), ``-inf`` where the program is not
        valid (unreachable, singular, outside the λ bounds)."""
        kin = kinematics_for(self.machine)
        origin = np.asarray(self.machine.table_origin)
        sign = -1.0 if self.machine.carrier == "table" else 1.0
        lo, hi = np.asarray(self.machine.joint_limits).T
        lam_lo, lam_hi = self.machine.lambda_bounds
        out = np.empty(deltas.shape[0])
        k = self.points.shape[0]
        chunk = max(1, 400_000 // k)
        for c0 in range(0, deltas.shape[0], chunk):
            d = deltas[c0 : c0 + chunk]
            xy = self.points[None, :, :] + self.weights[None, :, None] * d[:, None, :]
            post = kin.postures((origin + sign * xy).reshape(-1, 2))
            rho = post.joints.reshape(d.shape[0], k, 2)
            m = np.min(np.minimum(rho - lo, hi - rho), axis=(1, 2))
            lam = post.amplification_factors
            ok_pt = (
                post.reachable
                & np.all(np.abs(post.leg_rail_cosines) >= 0.01, axis=1)
                & (self.machine.assembly_mode * post.normalized_det_a >= 0.01)
                & (lam[:, 0] > lam_lo)
                & (lam[:, 1] < lam_hi)
            )
            ok = ok_pt.reshape(d.shape[0], k).all(axis=1) & np.isfinite(m)
            out[c0 : c0 + chunk] = np.where(ok, m, -np.inf)
        return out

    def best(self, lo: FloatArray, hi: FloatArray, step: float) -> tuple[FloatArray, float]:
        """The best shift on a grid of ``step`` over the box ``[lo, hi]``, then on grids
        of 1/8 and 1/64 of it around the best three cells."""
        xs = np.arange(lo[0], hi[0] + step, step)
        ys = np.arange(lo[1], hi[1] + step, step)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        cands = grid
        values = self.margins(cands)
        for scale in (step / 8.0, step / 64.0):
            top = cands[np.argsort(values)[-3:]]
            local = np.arange(-8, 9) * scale
            around = np.stack(np.meshgrid(local, local), axis=-1).reshape(-1, 2)
            cands = np.concatenate([c + around for c in top])
            values = self.margins(cands)
        k = int(np.argmax(values))
        return cands[k], float(values[k])
