"""The numeric machinery of the placement search: margins of table points, rasters, erosion.

Everything is in *machine* XY coordinates (mm). A machine point ``x`` puts the table
point at ``P = T + c x`` (``T`` the table origin, ``c = −1`` when the mechanism carries the
table, ``+1`` when it carries the tool). :class:`TableModel` gives, at any machine points,

- the **joint margin** ``min_i min(ρ_i − lo_i, hi_i − ρ_i)`` (mm of joint travel, negative
  outside the limits; where a leg cannot reach, ρ is taken at the reach limit and the
  excess distance is subtracted, so the value stays graded for the "least bad" search);
- **feasibility**: reach, the serial and parallel singularity thresholds and the λ bounds
  of the validator (:mod:`pkmcheck.validate`), the same closed forms.

A program placed with XY shift ``Δ`` passes through ``A_k + w_k Δ`` for its sampled points
(``w = 1`` for points that move with the work offset, ``0`` for points that do not, and in
between on a line from one to the other). For the points with ``w = 1`` the shifted
program is valid iff ``Δ`` lies in the *erosion* of the valid machine set by the sampled
footprint: :func:`erode` computes the minimum of a margin raster over the footprint's
cells, shifted, on a lattice of spacing ``h``. Lines from a point that does not move (the
initial position, G53/G28/G30 targets) to one that does are handled by
:class:`RayTable`: the running minimum of the margin along rays from the fixed point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.parsed import Machine, machine_of

__all__ = [
    "BAD",
    "Lattice",
    "RayTable",
    "TableModel",
    "boundary_cells",
    "erode",
    "runs",
    "unique_cells",
    "valid_margin",
]


#: Margin given to infeasible points in the "valid" field (mm): far below any real one.
BAD = -1.0e9
#: Valid margin of an infeasible point whose joints are inside their limits, mm: just
#: below zero, so that the zero contour between it and a valid neighbour stays near the
#: valid one (with a joint margin below it, the joint margin is kept: graded, it puts the
#: contour where the limit is crossed).
INFEASIBLE = -1.0


def valid_margin(margin: FloatArray, feasible: BoolArray) -> FloatArray:
    """The margin where the mechanism is feasible, at most :data:`INFEASIBLE` elsewhere."""
    out: FloatArray = np.where(feasible, margin, np.minimum(margin, INFEASIBLE))
    return out


@dataclass(frozen=True, eq=False)
class TableModel:
    """Margins and feasibility of machine XY points on a resolved machine, by its
    mechanism (:meth:`pkmcheck.mechanisms.base.Mechanism.placement_margins`)."""

    machine: Machine
    explicit: bool

    @staticmethod
    def of(machine: MachineDescription | Machine, *, explicit: bool) -> TableModel:
        """The model of a machine whose joint limits and table origin are resolved."""
        return TableModel(machine=machine_of(machine), explicit=explicit)

    @property
    def lam_bounds(self) -> tuple[float, float]:
        """``(λ_min, λ_max)``."""
        return self.machine.lambda_bounds

    def evaluate(self, xy: FloatArray) -> tuple[FloatArray, BoolArray]:
        """Joint margin ``(N,)`` (mm) and feasibility ``(N,)`` at machine points ``xy``.

        Feasible: the validator's position checks other than the joint limits (for the
        2-PRR: both legs reach, ``|cos(θ_i − α_i)| ≥`` the serial threshold,
        ``τ det A / (L_1 L_2) ≥`` the parallel threshold and ``λ_min < λ_1 ≤ λ_2 < λ_max``).
        """
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        m = self.machine
        # column-major: the mechanism reads whole columns, contiguous so
        p = np.empty(xy.shape, order="F")
        p[:, 0] = m.table_origin[0] + m.carrier * xy[:, 0]
        p[:, 1] = m.table_origin[1] + m.carrier * xy[:, 1]
        return m.mechanism.placement_margins(
            p, m.limits[:2], m.lambda_bounds, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD)
        )

    def domain(self) -> tuple[FloatArray, FloatArray]:
        """A box ``(lo (2,), hi (2,))`` of machine XY holding every point with a
        non-negative joint margin where the mechanism reaches."""
        m = self.machine
        p_lo, p_hi = m.mechanism.reach_box(m.limits[:2])
        a = (p_lo - m.table_origin) * m.carrier
        b = (p_hi - m.table_origin) * m.carrier
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        # shrink the box to the valid points of a 256 × 256 raster (plus two cells)
        n = 256
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        margin, feasible = self.evaluate(pts)
        ok = feasible & (margin >= 0.0)
        if not ok.any():
            return lo, hi
        cell = (hi - lo) / (n - 1)
        return pts[ok].min(axis=0) - 2 * cell, pts[ok].max(axis=0) + 2 * cell


@dataclass(frozen=True)
class Lattice:
    """Nodes ``k h`` (``k`` integer, per axis) of machine XY, mm."""

    h: float

    def index(self, xy: FloatArray) -> IntArray:
        """Nearest node index ``(N, 2)`` of points ``xy (N, 2)``."""
        return np.rint(np.asarray(xy) / self.h).astype(np.int64)

    def nodes(self, lo: IntArray, shape: tuple[int, int]) -> FloatArray:
        """Node coordinates ``(ny, nx, 2)`` of the block of ``shape`` (rows y, columns x)
        starting at index ``lo = (ix, iy)``."""
        ix = (lo[0] + np.arange(shape[1])) * self.h
        iy = (lo[1] + np.arange(shape[0])) * self.h
        gx, gy = np.meshgrid(ix, iy)
        return np.stack([gx, gy], axis=-1)


def unique_cells(cells: IntArray) -> IntArray:
    """The distinct rows of lattice indices ``(K, 2)`` (sorted by y then x)."""
    if cells.shape[0] == 0:
        return cells
    lo = cells.min(axis=0)
    c = cells - lo
    width = int(c[:, 0].max()) + 1
    keys = np.unique(c[:, 1] * width + c[:, 0])
    out: IntArray = np.stack([keys % width, keys // width], axis=1) + lo
    return out


def boundary_cells(cells: IntArray) -> IntArray:
    """The cells of a footprint ``(K, 2)`` (unique lattice indices) with a 4-neighbour
    outside it: its outline, outer and inner. Eroding by the outline alone is eroding by
    the whole footprint wherever the valid set has no hole smaller than the part."""
    if cells.shape[0] <= 4:
        return cells
    lo = cells.min(axis=0)
    span = cells.max(axis=0) - lo + 3
    img = np.zeros((int(span[1]), int(span[0])), dtype=bool)
    c = cells - lo + 1
    img[c[:, 1], c[:, 0]] = True
    inner = img[1:-1, 1:-1] & img[:-2, 1:-1] & img[2:, 1:-1] & img[1:-1, :-2] & img[1:-1, 2:]
    keep = ~inner[c[:, 1] - 1, c[:, 0] - 1]
    out: IntArray = cells[keep]
    return out


def runs(cells: IntArray) -> list[tuple[int, int, int, int]]:
    """Cover footprint cells ``(K, 2)`` by straight runs ``(x, y, length, axis)``:
    horizontal runs (axis 1, along x) of at least 3 cells, the rest by vertical runs
    (axis 0, along y)."""
    out: list[tuple[int, int, int, int]] = []
    if cells.shape[0] == 0:
        return out
    rest: list[list[int]] = []
    for first, second, axis in ((1, 0, 1), (0, 1, 0)):
        src = cells if axis == 1 else np.asarray(rest, dtype=np.int64).reshape(-1, 2)
        if src.shape[0] == 0:
            break
        order = np.lexsort((src[:, second], src[:, first]))
        c = src[order]
        new = np.ones(c.shape[0], dtype=bool)
        new[1:] = (c[1:, first] != c[:-1, first]) | (c[1:, second] != c[:-1, second] + 1)
        starts = np.flatnonzero(new)
        lengths = np.diff(np.r_[starts, c.shape[0]])
        for st, ln in zip(starts.tolist(), lengths.tolist(), strict=True):
            if axis == 1 and ln < 3:
                rest.extend(c[st : st + ln].tolist())
            else:
                out.append((int(c[st, 0]), int(c[st, 1]), int(ln), axis))
    return out


def erode(field: FloatArray, origin: IntArray, cells: IntArray, lo: IntArray,
          shape: tuple[int, int]) -> FloatArray:
    """``E[Δ] = min over footprint cells s of field[Δ + s]`` on a block of Δ nodes.

    Parameters
    ----------
    field : (my, mx)
        Margin raster on lattice nodes, its node ``[0, 0]`` at index ``origin = (ix, iy)``.
    cells : (K, 2) int
        Footprint cells (lattice indices, x then y).
    lo : (2,) int
        Index ``(ix, iy)`` of the first Δ node; ``shape`` = (rows, columns) of Δ nodes.

    Every ``Δ + s`` must lie inside ``field``. The cells are covered by straight runs
    (:func:`runs`); a run is a few slices of minima of ``field`` over power-of-two
    stretches, each built once from the previous one (a sparse table).
    """
    out = np.full(shape, np.inf)
    ny, nx = shape
    # levels[axis][k]: minimum of field over 2**k consecutive nodes along axis (a run of
    # length L is the union of the power-of-two pieces of L's binary digits)
    levels: dict[int, list[FloatArray]] = {0: [field], 1: [field]}
    for x, y, length, axis in runs(cells):
        ox, oy = x + lo[0] - origin[0], y + lo[1] - origin[1]
        lev = levels[axis]
        pos = 0
        for k in range(length.bit_length() - 1, -1, -1):
            if not length >> k & 1:
                continue
            while len(lev) <= k:
                prev, half = lev[-1], 1 << (len(lev) - 1)
                if axis == 1:
                    lev.append(np.minimum(prev[:, :-half], prev[:, half:]))
                else:
                    lev.append(np.minimum(prev[:-half, :], prev[half:, :]))
            px, py = (ox + pos, oy) if axis == 1 else (ox, oy + pos)
            np.minimum(out, lev[k][py : py + ny, px : px + nx], out=out)
            pos += 1 << k
    return out


@dataclass(frozen=True, eq=False)
class RayTable:
    """Running minimum of a margin along rays from a fixed machine point ``f``.

    ``table[i, j]`` is the least margin on the segment from ``f`` to ``f + r_j (cos θ_i,
    sin θ_i)``, ``r_j = j dr``; rays every ``dθ`` over ``[θ_0, θ_0 + len·dθ)``.
    """

    f: FloatArray
    theta0: float
    dtheta: float
    dr: float
    table: FloatArray

    @staticmethod
    def build(model: TableModel, f: FloatArray, targets: FloatArray, h: float,
              valid: bool, *, around: bool = False,
              box: tuple[FloatArray, FloatArray] | None = None,
              max_points: int | None = None) -> RayTable | None:
        """The table from ``f`` covering the machine points ``targets (K, 2)`` (the
        corners of the areas to cover; ``around``: they surround ``f``, all directions),
        with position resolution about ``h`` (mm); ``valid``: infeasible points count as
        their :func:`valid_margin`; ``box``: the machine points beyond it are never valid,
        rays stop there. ``None`` when the table would have more than ``max_points``
        points."""
        d = targets - f
        r = np.hypot(d[:, 0], d[:, 1])
        rmax = float(r.max())
        if box is not None:
            corners = np.array([[x, y] for x in (box[0][0], box[1][0])
                                for y in (box[0][1], box[1][1])])
            rmax = min(rmax, float(np.hypot(*(corners - f).T).max()))
        rmax += 2.0 * h
        ang = np.arctan2(d[:, 1], d[:, 0])
        mid = math.atan2(float(np.sin(ang).sum()), float(np.cos(ang).sum()))
        rel = np.angle(np.exp(1j * (ang - mid)))
        far = r > 4.0 * h
        if not around and far.any() and float(np.abs(rel[far]).max()) < 3.0:
            half = float(np.abs(rel[far]).max())
            # points near f may be in any direction, but there r is small
            a0, a1 = mid - half, mid + half
        else:
            a0, a1 = -math.pi, math.pi
        dtheta = max(h / rmax, 1e-5)
        n_rays = math.ceil((a1 - a0) / dtheta) + 3
        theta0 = a0 - dtheta
        dr = h / 2.0
        n_r = math.ceil(rmax / dr) + 2
        if max_points is not None and n_rays * n_r > max_points:
            return None
        th = theta0 + dtheta * np.arange(n_rays)
        rr = dr * np.arange(n_r)
        pts = f + np.stack(
            [np.cos(th)[:, None] * rr[None, :], np.sin(th)[:, None] * rr[None, :]], axis=-1
        ).reshape(-1, 2)
        margin, feasible = model.evaluate(pts)
        if valid:
            margin = valid_margin(margin, feasible)
        table = np.minimum.accumulate(margin.reshape(n_rays, n_r), axis=1)
        return RayTable(f, theta0, dtheta, dr, table)

    def lookup(self, y: FloatArray) -> FloatArray:
        """Least margin on the segments from ``f`` to each of ``y (..., 2)``, interpolated
        bilinearly in angle and radius."""
        d = y - self.f
        r = np.hypot(d[..., 0], d[..., 1]) / self.dr
        ang = np.arctan2(d[..., 1], d[..., 0])
        rel = np.mod(ang - self.theta0, 2.0 * math.pi) / self.dtheta
        n_rays, n_r = self.table.shape
        i0 = np.clip(np.floor(rel).astype(np.int64), 0, n_rays - 2)
        j0 = np.clip(np.floor(r).astype(np.int64), 0, n_r - 2)
        a = np.clip(rel - i0, 0.0, 1.0)
        b = np.clip(r - j0, 0.0, 1.0)
        t = self.table
        out: FloatArray = (1 - a) * ((1 - b) * t[i0, j0] + b * t[i0, j0 + 1]) + a * (
            (1 - b) * t[i0 + 1, j0] + b * t[i0 + 1, j0 + 1]
        )
        return out
