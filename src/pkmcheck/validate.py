"""Certified validation of every motion of a program (DESIGN §4-§5, ISSUE 4).

What is checked
---------------
For every motion (rapids and canned-cycle moves included), the *whole continuum* of its
exact curve (:mod:`pkmcheck.curves`: lines, circles, helices, never chords) is mapped to
the mechanism (DESIGN §4): machine coordinates ``M = program + work offset``, table point
``P = table_origin − (X, Y)`` (``carrier: table``) or ``+ (X, Y)`` (``carrier: tool``),
``ρ_3 = z = M_z``. With, for leg ``i``, ``ν_i = n_i / L_i = u_i × (P − O_i) / L_i`` and
``t_i = u_i·(P − O_i)``, DESIGN §1 gives everything in closed form:

- ``u_i·v_i = σ_i L_i β_i`` with ``β_i = σ_i √(1 − ν_i²)`` (the signed leg/rail cosine;
  ``σ_i`` the working mode), ``ρ_i = t_i − σ_i L_i √(1 − ν_i²)``;
- ``J⁻¹`` has rows ``m_i = u_i + q_i u_i^⊥`` with ``q_i = ν_i / β_i`` (``u^⊥`` = ``u``
  turned +90°), so ``S = ‖J⁻¹‖_F² = 2 + q_1² + q_2²`` and
  ``D = det J⁻¹ = s₁₂ (1 + q_1 q_2) + c₁₂ (q_2 − q_1)`` (``s₁₂ = u_1 × u_2``,
  ``c₁₂ = u_1·u_2``); ``δ = det A / (L_1 L_2) = β_1 β_2 D`` (its sign is the assembly mode
  ``τ``);
- the squared singular values of ``J⁻¹`` are the roots of ``x² − S x + D²``:
  ``σ_max² = (S + √(S² − 4D²))/2`` (increasing in ``S``, decreasing in ``D²``) and
  ``σ_min² = 2D²/(S + √(S² − 4D²))`` (the reverse), so ``λ_1 = 1/σ_max`` and
  ``λ_2 = 1/σ_min``; ``λ_1 > λ_min`` ⟺ ``1 − λ_min² σ_max² > 0`` and ``λ_2 < λ_max`` ⟺
  ``λ_max² σ_min² − 1 > 0``. These margins are O(1) near the bound whatever the bounds
  (the expanded quadratic ``c² − cS + D²`` is not: with ``λ_max = 1000`` its two terms are
  1e6 times the margin and interval enclosures lose the µm);
- joint speeds ``ρ̇_i = m_i·ṗ = (t_i' + q_i n_i') · F / ℓ`` (``'`` = d/ds, ``F`` the feed,
  ``ℓ`` the path length), ``ρ̇_3 = z' F / ℓ``.

Each check of DESIGN §5 is a set of *margins* ``g(s)`` that are ≥ 0 exactly where the
check holds (table :data:`SUB_CHECKS`): reach ``1 − ν_i²``; serial singularity
``1 − β_min² − ν_i²``; joint limits ``ρ_i − lo_i``, ``hi_i − ρ_i``; the λ margins
above; parallel singularity ``τ δ − δ_min``; Z travel; joint speed ``1 − |ρ̇_i| / ρ̇_max,i``.
Thresholds (our choice, documented in :data:`PARALLEL_THRESHOLD`,
:data:`SERIAL_THRESHOLD`): ``δ_min = 0.01`` (legs at least 0.57° from aligned) and
``β_min = 0.01`` (each leg at least 0.57° from perpendicular to its rail). With the default
λ bounds these never bind first: ``λ_1 > λ_min`` forces ``|β_i| > λ_min`` and
``λ_min < λ_1 ≤ λ_2 < λ_max`` forces ``|δ| > (λ_min/λ_max)²`` = 1/81; they matter for
custom machines with wide λ bounds.

Method (a certified paving in ``s``)
------------------------------------
Pieces ``[s_0, s_1]`` of every motion are processed all at once, in rounds (a Python loop
over rounds, never over motions). For each piece an *enclosure* ``[lo, hi]`` of every
margin is computed:

- ``ν_i``, ``t_i``, ``z`` and their s-derivatives: exact ranges along lines (affine in
  ``s``); along arcs the intersection of the natural enclosure and the mean-value form
  (:func:`pkmcheck.curves.family_ranges`);
- ``ρ_i`` along lines: the exact range, from the closed-form critical point of
  ``ρ_i(s) = a + b s − σ √(L² − (c + d s)²)`` (at ``n* = −σ sgn(t'n') |t'| L / ℓ_P``)
  and, where the piece leaves the reach, the value ``t_i`` at ``|ν_i| = 1`` (ν is clipped
  to the reach, so ρ has a kink there: an extreme the end values need not show);
  along arcs the natural enclosure intersected with the mean-value form
  ``ρ(m) ± h·max|t' + q n'|``;
- ``q_i`` from the range of ``ν_i`` (``q`` is monotone in ``ν``); ``S`` and ``D`` over the
  box ``[q_1] × [q_2]`` (``D`` is bilinear: its range is attained at corners), ``σ_max²``
  and ``σ_min²`` at the corners of the ``(S, D²)`` box by their monotonicity (off the
  feasible corner ``S < 2|D|``, ``σ_min² ≤ |D|``).

A piece is **proven valid** for a check if every margin's lower bound is ≥ −ε, **proven
violating** if one margin's upper bound is < −ε, otherwise it is split in two (eight for
long pieces) and re-examined. Splitting stops when a piece is no longer than
:data:`FLOOR_MM` (0.1 µm) of path: such a *boundary* piece is counted as violating. Hence:

- *No miss* (soundness): every point of every motion lies in a piece that was proven
  valid — where the margin is ≥ −ε − (rounding) — or in a reported stretch. Enclosures
  are sound because each is either an exact range or an interval extension / mean-value
  form of the exact function (the mean-value theorem with an enclosure of the derivative).
- *Entry and exit*: a stretch is a maximal union of adjacent violating pieces; its ends are
  the outer ends of boundary pieces (or the motion's ends), so the true entry and exit
  are within 0.1 µm inside the reported ones (the issue asks 1 µm).
- *No false alarm* on paths kept ≥ 1 µm inside: enclosures converge to the exact range as
  pieces shrink (linearly for the natural form, quadratically for the mean-value form),
  and the over-estimation on a 0.1 µm piece is far below the margin of a point 1 µm inside.
- *Rounding*: evaluation is in double precision, round-to-nearest. Every enclosure is a
  fixed expression of a few dozen operations on quantities of magnitude ≤ 1e4 (mm) or
  normalized to O(1) near the decision boundary, so its rounding error is < 1e-10;
  decisions use the band ε = 1e-9 (:data:`DECISION_EPS`), mm for lengths and
  dimensionless otherwise, which covers it. A violation shallower than ε (1 nm) is
  accepted as valid; nothing deeper can hide.
- Where ``|ν_i| → 1`` (serial singularity) ``q_i`` is clipped to ±1e50; such pieces are
  violating for ``lambda_min`` and ``serial_singularity`` anyway.

Fast pass (:func:`_fast_pass`): before the paving, the program's XY extent is cut into
at most 256 × 256 square tiles and each tile, padded far beyond the rounding of the tile
index, is checked once with the same box enclosures (ν_i, t_i affine in the table point:
exact ranges over the box; ρ by its natural extension; λ and δ over the q box). A
straight motion whose bounding box lies in a 2×2 block of proven tiles lies, as a
segment, in their union, so every position margin is ≥ −ε along it; its Z range is exact
and its joint speeds are bounded by ``|t_i'| + max|q_i| L_i |ν_i'|`` over the block. Such
a motion is proven valid for every check; everything else (arcs, long or marginal lines)
goes to the paving below, unchanged. The fast pass only ever *accepts* (never reports),
so the no-miss argument is the paving's plus tile containment.

Performance: the fast pass decides short CAM moves well inside the zone with a table
lookup each, in cache-sized blocks (no N-sized temporaries); the paving's first round
examines the remaining motions as one piece each, so only long or marginal motions are
refined.

Worst values and ``max_feed`` are the extreme over 33 samples of the stretch, zoomed
four times (×16) around the best sample (not certified: the certified part is the
stretch itself).
Program-wide extremes (``summary``) come from a branch and bound on the same enclosures,
to 1e-6, seeded with the values at every vertex and the exact ρ/z ranges of the motions
the fast pass accepted (only motions whose bound can beat the best value are refined).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from pkmcheck.curves import Curves, Family, curves_from_motions, family_ranges
from pkmcheck.errors import OptionError
from pkmcheck.gcode.motions import InterpretedProgram, MotionKind, Motions
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.report import (
    KINDS,
    Extent,
    Notice,
    ProgramInfo,
    Report,
    Summary,
    TrajectoryData,
    Violation,
    ViolationKind,
)
from pkmcheck.trajectory import (
    check_tolerance,
    joint_trajectory,
    motion_durations,
    to_model,
)

__all__ = [
    "DECISION_EPS",
    "FLOOR_MM",
    "PARALLEL_THRESHOLD",
    "SERIAL_THRESHOLD",
    "SUB_CHECKS",
    "effective_feeds",
    "machine_for_request",
    "parse_vector",
    "validate_program",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Decision band ε (mm for lengths, dimensionless for normalized margins): a margin whose
#: enclosure lower bound is ≥ −ε is accepted. It covers the a-priori rounding error
#: (< 1e-10) of the enclosures; see the module docstring.
DECISION_EPS = 1e-9
#: Refinement floor, mm of path: a still undecided piece this short is a boundary piece,
#: counted as violating. 0.1 µm, ten times finer than the 1 µm the issue asks for entry
#: and exit, so that paths 1 µm inside are never flagged.
FLOOR_MM = 1e-4
#: ``δ_min``: smallest accepted ``τ·det A / (L_1 L_2) = τ sin(θ_2 − θ_1)``; 0.01 is legs
#: at least 0.57° from aligned (our choice; implied by the default λ bounds, see above).
PARALLEL_THRESHOLD = 0.01
#: ``β_min``: smallest accepted ``|u_i·v_i| / L_i = |cos(θ_i − α_i)|``; 0.01 is each leg at
#: least 0.57° from perpendicular to its rail (our choice, as above).
SERIAL_THRESHOLD = 0.01
#: Clip of ``q_i = ν_i / β_i`` at a serial singularity (keeps the λ polynomials finite).
_Q_CLIP = 1e50
#: Pieces longer than this (mm of path) are split in eight, shorter ones in two.
_LONG_PIECE_MM = 16.0
#: Safety cap on the number of pieces examined in one round; beyond it the undecided
#: pieces are reported as violating (conservative) and a notice says so.
_MAX_PIECES = 4_000_000
_MAX_ROUNDS = 64


@dataclass(frozen=True, slots=True)
class SubCheck:
    """One margin of one check: ``kind``, the joint concerned, and what the margin bounds."""

    kind: ViolationKind
    axis: str | None
    what: str


#: Columns of the margin arrays, in order. Several columns may make one kind; a kind is
#: violated where any of its margins is negative.
SUB_CHECKS: tuple[SubCheck, ...] = (
    SubCheck("unreachable", "rho1", "leg 1 reach |n1| <= L1"),
    SubCheck("unreachable", "rho2", "leg 2 reach |n2| <= L2"),
    SubCheck("serial_singularity", "rho1", "leg 1 |cos(theta1 - alpha1)| >= beta_min"),
    SubCheck("serial_singularity", "rho2", "leg 2 |cos(theta2 - alpha2)| >= beta_min"),
    SubCheck("joint_limit", "rho1", "rho1 >= low"),
    SubCheck("joint_limit", "rho1", "rho1 <= high"),
    SubCheck("joint_limit", "rho2", "rho2 >= low"),
    SubCheck("joint_limit", "rho2", "rho2 <= high"),
    SubCheck("lambda_min", None, "1 - lambda_min^2 sigma_max(J^-1)^2 >= 0"),
    SubCheck("lambda_max", None, "lambda_max^2 sigma_min(J^-1)^2 - 1 >= 0"),
    SubCheck("parallel_singularity", None, "tau * det A / (L1 L2) >= delta_min"),
    SubCheck("z_limit", "rho3", "z >= z_min"),
    SubCheck("z_limit", "rho3", "z <= z_max"),
    SubCheck("joint_speed", "rho1", "|rho1'| <= max"),
    SubCheck("joint_speed", "rho2", "|rho2'| <= max"),
    SubCheck("joint_speed", "rho3", "|rho3'| <= max"),
)
_N_SUB = len(SUB_CHECKS)
_KIND_OF_SUB = np.array([KINDS.index(c.kind) for c in SUB_CHECKS], dtype=np.int64)
_N_KINDS = len(KINDS)
#: Columns of the quantity enclosures used for the summary: ρ_1, ρ_2, ρ_3, λ_1, λ_2.
_N_QTY = 5


# --- the machine, as the numbers the checks need -----------------------------------------


@dataclass(frozen=True, eq=False)
class _Setup:
    serial: bool
    carrier: float  # c: −1 (table) or +1 (tool)
    table_origin: FloatArray  # (2,)
    origins: FloatArray  # (2, 2) O_i
    dirs: FloatArray  # (2, 2) u_i
    lengths: FloatArray  # (2,) L_i
    modes: FloatArray  # (2,) σ_i
    tau: float
    s12: float
    c12: float
    limits: FloatArray  # (3, 2): rho1, rho2, z
    lam_bounds: tuple[float, float]
    vmax: FloatArray  # (3,)


def _setup(machine: MachineDescription) -> _Setup:
    if machine.joint_limits is None or machine.table_origin is None:
        raise ValueError("resolve the machine first (joint_limits and table_origin)")
    limits = np.array([*machine.joint_limits, machine.z_travel], dtype=np.float64)
    common = {
        "carrier": -1.0 if machine.carrier == "table" else 1.0,
        "table_origin": np.asarray(machine.table_origin, dtype=np.float64),
        "limits": limits,
        "lam_bounds": (float(machine.lambda_bounds[0]), float(machine.lambda_bounds[1])),
        "vmax": np.asarray(machine.max_joint_speed, dtype=np.float64),
    }
    if machine.morphology == "ppp":
        return _Setup(
            serial=True,
            origins=np.zeros((2, 2)),
            dirs=np.eye(2),
            lengths=np.ones(2),
            modes=np.ones(2),
            tau=1.0,
            s12=1.0,
            c12=0.0,
            **common,  # type: ignore[arg-type]
        )
    angles = [math.radians(leg.rail_angle_deg) for leg in machine.legs]
    dirs = np.array([[math.cos(a), math.sin(a)] for a in angles])
    return _Setup(
        serial=False,
        origins=np.array([leg.rail_origin for leg in machine.legs], dtype=np.float64),
        dirs=dirs,
        lengths=np.array([leg.length for leg in machine.legs], dtype=np.float64),
        modes=np.array([leg.working_mode for leg in machine.legs], dtype=np.float64),
        tau=float(machine.assembly_mode),
        s12=float(dirs[0, 0] * dirs[1, 1] - dirs[0, 1] * dirs[1, 0]),
        c12=float(dirs[0] @ dirs[1]),
        **common,  # type: ignore[arg-type]
    )


def _functionals(st: _Setup) -> tuple[FloatArray, FloatArray]:
    """Linear functionals of ``M`` (columns): ``ν_1, ν_2, t_1, t_2, z``.

    For PPP, ``t_i`` is ``P_i = ρ_i`` and ``ν_i ≡ 0``.
    """
    c = st.carrier
    w = np.zeros((3, 5))
    w0 = np.zeros(5)
    for i in range(2):
        ux, uy = st.dirs[i]
        d = st.table_origin - st.origins[i]
        if not st.serial:
            # ν = u × (T0 + c M_xy − O) / L
            w[0, i], w[1, i] = -c * uy / st.lengths[i], c * ux / st.lengths[i]
            w0[i] = (ux * d[1] - uy * d[0]) / st.lengths[i]
        w[0, 2 + i], w[1, 2 + i] = c * ux, c * uy
        w0[2 + i] = ux * d[0] + uy * d[1]
    w[2, 4] = 1.0
    return w, w0


def effective_feeds(motions: Motions, rapid_rate: float, length: FloatArray) -> FloatArray:
    """The speed each motion is run at along its path, mm/min, ``(N,)``.

    Rapids at ``rapid_rate``; G93 moves at ``length × F`` (the move takes ``1/F`` min);
    G94 moves at their feed. 0 where no feed is known (such moves get no speed check and
    no duration).
    """
    feed = np.where(np.isfinite(motions.feed), motions.feed, 0.0)
    inv = motions.inverse_time
    g93 = np.isfinite(inv)
    feed = np.where(g93, length * np.where(g93, inv, 0.0), feed)
    feed = np.where(motions.kind == MotionKind.RAPID, rapid_rate, feed)
    return np.maximum(feed, 0.0)


# --- enclosures -----------------------------------------------------------------------


def _sq_range(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Range of ``x²`` for ``x ∈ [lo, hi]``."""
    a, b = lo * lo, hi * hi
    big = np.maximum(a, b)
    small = np.minimum(a, b)
    small[(lo <= 0) & (hi >= 0)] = 0.0
    return small, big


def _abs_range(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Range of ``|x|`` for ``x ∈ [lo, hi]``."""
    al, ah = np.abs(lo), np.abs(hi)
    small = np.minimum(al, ah)
    small[(lo <= 0) & (hi >= 0)] = 0.0
    return small, np.maximum(al, ah)


def _q_of_nu(nu: FloatArray, sigma: float) -> FloatArray:
    """``q = ν / (σ √(1 − ν²))``, clipped to ±1e50 at and beyond ``|ν| = 1``."""
    rad = 1.0 - nu * nu
    bad = rad <= 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = nu / (sigma * np.sqrt(rad))
    if bad.any():
        q[bad] = np.sign(nu[bad]) * sigma * _Q_CLIP
    return np.clip(q, -_Q_CLIP, _Q_CLIP, out=q)


def _mul_range(
    al: FloatArray, ah: FloatArray, bl: FloatArray, bh: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Interval product ``[al, ah] × [bl, bh]``."""
    p1, p2, p3, p4 = al * bl, al * bh, ah * bl, ah * bh
    return (
        np.minimum(np.minimum(p1, p2), np.minimum(p3, p4)),
        np.maximum(np.maximum(p1, p2), np.maximum(p3, p4)),
    )


@dataclass(frozen=True, eq=False)
class _Problem:
    """Everything the enclosures need, for N motions."""

    st: _Setup
    curves: Curves
    fam: Family  # rows ν_1, ν_2, t_1, t_2, z
    feed_over_len: FloatArray  # (N,) F / ℓ, 1/min (0 for zero-length or feedless moves)
    crit: FloatArray  # (2, N) s* of ρ_i along lines (NaN if none)


def _problem(st: _Setup, curves: Curves, feeds: FloatArray) -> _Problem:
    w, w0 = _functionals(st)
    fam = Family.of(curves, w, w0)
    with np.errstate(divide="ignore", invalid="ignore"):
        fol = np.where(curves.length > 0, feeds / curves.length, 0.0)
    crit = np.full((2, len(curves)), np.nan)
    if not st.serial:
        tp = fam.b[2:4]  # t'
        nu0, nup = fam.a[0:2], fam.b[0:2]
        lp = np.hypot(fam.b[2], st.lengths[0] * fam.b[0])  # table-plane length
        with np.errstate(divide="ignore", invalid="ignore"):
            # n* / L = −σ sgn(t' n') |t'| / ℓ_P  (closed-form critical point of ρ_i)
            nstar = -st.modes[:, None] * np.sign(tp * nup) * np.abs(tp) / lp[None, :]
            s_star = (nstar - nu0) / nup
        ok = (~curves.is_arc)[None, :] & (nup != 0) & (lp[None, :] > 0) & np.isfinite(s_star)
        ok &= (s_star > 0.0) & (s_star < 1.0)
        crit = np.where(ok, s_star, np.nan)
    return _Problem(st, curves, fam, fol, crit)


def _rho(st: _Setup, i: int, nu: FloatArray, t: FloatArray) -> FloatArray:
    """``ρ_i = t_i − σ_i L_i √(1 − ν_i²)`` (ν clipped to the reach)."""
    if st.serial:
        return t
    out: FloatArray = t - float(st.modes[i] * st.lengths[i]) * np.sqrt(
        np.maximum(1.0 - nu * nu, 0.0)
    )
    return out


def _lin(k: float, lo: FloatArray, hi: FloatArray, c: float) -> tuple[FloatArray, FloatArray]:
    """Range of ``k x + c`` for ``x ∈ [lo, hi]``."""
    a, b = k * lo + c, k * hi + c
    return np.minimum(a, b), np.maximum(a, b)


def _take(x: npt.NDArray[Any], m: IntArray | None) -> npt.NDArray[Any]:
    return x if m is None else x[..., m]


def _enclose(
    pb: _Problem,
    m: IntArray | None,
    s0: FloatArray,
    s1: FloatArray,
    *,
    points: bool = False,
    first: bool = False,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Enclosures of every margin and quantity over pieces ``[s0, s1]`` of motions ``m``.

    ``m = None`` means one piece per motion, in order (the first round: no gathering).
    ``points=True`` promises ``s0 == s1`` (point values): the mean-value forms, which
    add nothing at zero width, are skipped. ``first=True`` (whole motions, first round)
    skips the mean-value forms of ``S``, ``D`` and ``δ`` for speed: they only sharpen
    enclosures, which matters on the small pieces of later rounds.

    Returns
    -------
    g_lo, g_hi : (len(SUB_CHECKS), n)
        Margin enclosures (≥ 0 is valid), rows as :data:`SUB_CHECKS`.
    q_lo, q_hi : (5, n)
        Enclosures of ρ_1, ρ_2, ρ_3 (mm), λ_1, λ_2.
    """
    st, curves = pb.st, pb.curves
    n = s0.shape[0]
    rg = family_ranges(pb.fam, curves, m, s0, s1)
    g_lo = np.empty((_N_SUB, n))
    g_hi = np.empty((_N_SUB, n))
    q_lo = np.empty((_N_QTY, n))
    q_hi = np.empty((_N_QTY, n))
    lim = st.limits
    is_arc = _take(curves.is_arc, m)
    arc = np.flatnonzero(is_arc)
    crit = _take(pb.crit, m)
    fol = _take(pb.feed_over_len, m)
    qbox: list[tuple[FloatArray, FloatArray]] = []
    nu2: list[tuple[FloatArray, FloatArray]] = []
    for i in range(2):
        nl, nh = rg.lo[i], rg.hi[i]
        sigma = float(st.modes[i])
        # -- reach and serial singularity: functions of ν² only (exact range) --------
        a2l, a2h = _sq_range(nl, nh)
        nu2.append((a2l, a2h))
        g_lo[i], g_hi[i] = 1.0 - a2h, 1.0 - a2l
        ser = 1.0 - SERIAL_THRESHOLD**2
        g_lo[2 + i], g_hi[2 + i] = ser - a2h, ser - a2l
        # -- q box: q is monotone in ν ------------------------------------------------
        if sigma > 0:
            ql, qh = _q_of_nu(nl, sigma), _q_of_nu(nh, sigma)
        else:
            ql, qh = _q_of_nu(nh, sigma), _q_of_nu(nl, sigma)
        qbox.append((ql, qh))
        # -- joint ρ_i ----------------------------------------------------------------
        if st.serial:
            r_lo, r_hi = rg.lo[2 + i], rg.hi[2 + i]
        else:
            r0 = _rho(st, i, rg.v0[i], rg.v0[2 + i])
            r1 = _rho(st, i, rg.v1[i], rg.v1[2 + i])
            r_lo, r_hi = np.minimum(r0, r1), np.maximum(r0, r1)
            ci = crit[i]
            inside = np.flatnonzero((ci > s0) & (ci < s1))
            if inside.size:
                mi = inside if m is None else m[inside]
                val, _ = pb.fam.values(curves, mi, ci[inside])
                rc = _rho(st, i, val[i], val[2 + i])
                r_lo[inside] = np.minimum(r_lo[inside], rc)
                r_hi[inside] = np.maximum(r_hi[inside], rc)
            # Where a line leaves the reach (|ν| = 1 inside the piece), ρ (ν clipped) has a
            # kink: its value there, t, is an extreme the end values may not show (the
            # reachable side runs steeply up or down to it), so it joins the range.
            kink = np.flatnonzero((a2h >= 1.0) & (a2l <= 1.0) & ~is_arc)
            if kink.size and not points:
                mk = kink if m is None else m[kink]
                nu0, nup = pb.fam.a[i, mk], pb.fam.b[i, mk]
                t0, tp = pb.fam.a[2 + i, mk], pb.fam.b[2 + i, mk]
                for side in (-1.0, 1.0):
                    with np.errstate(divide="ignore", invalid="ignore"):
                        sk = (side - nu0) / nup
                    hit = np.isfinite(sk) & (sk >= s0[kink]) & (sk <= s1[kink])
                    tk = np.where(hit, t0 + sk * tp, np.nan)
                    r_lo[kink] = np.fmin(r_lo[kink], tk)
                    r_hi[kink] = np.fmax(r_hi[kink], tk)
            if arc.size and not points:
                li = float(st.lengths[i])
                # natural: [t] − σ L √(1 − [ν²])
                b_lo = np.sqrt(np.maximum(1.0 - a2h[arc], 0.0)) * (sigma * li)
                b_hi = np.sqrt(np.maximum(1.0 - a2l[arc], 0.0)) * (sigma * li)
                nat_lo = rg.lo[2 + i, arc] - np.maximum(b_lo, b_hi)
                nat_hi = rg.hi[2 + i, arc] - np.minimum(b_lo, b_hi)
                # mean value: ρ(mid) ± h max|t' + q n'|
                pl, ph = _mul_range(ql[arc], qh[arc], li * rg.d_lo[i, arc], li * rg.d_hi[i, arc])
                der = np.maximum(np.abs(rg.d_lo[2 + i, arc] + pl), np.abs(rg.d_hi[2 + i, arc] + ph))
                sa0, sa1 = s0[arc], s1[arc]
                ma = arc if m is None else m[arc]
                val, _ = pb.fam.values(curves, ma, 0.5 * (sa0 + sa1))
                rm = _rho(st, i, val[i], val[2 + i])
                h = 0.5 * (sa1 - sa0)
                lo_a = np.maximum(nat_lo, rm - h * der)
                hi_a = np.minimum(nat_hi, rm + h * der)
                r_lo[arc] = np.minimum(lo_a, r_lo[arc])
                r_hi[arc] = np.maximum(hi_a, r_hi[arc])
        g_lo[4 + 2 * i], g_hi[4 + 2 * i] = r_lo - lim[i, 0], r_hi - lim[i, 0]
        g_lo[5 + 2 * i], g_hi[5 + 2 * i] = lim[i, 1] - r_hi, lim[i, 1] - r_lo
        q_lo[i], q_hi[i] = r_lo, r_hi
        # -- joint speed: ρ̇_i / F = (t_i' + q_i n_i') / ℓ --------------------------------
        if st.serial:
            k_lo, k_hi = rg.d_lo[2 + i], rg.d_hi[2 + i]
        else:
            li = float(st.lengths[i])
            pl, ph = _mul_range(ql, qh, li * rg.d_lo[i], li * rg.d_hi[i])
            k_lo, k_hi = rg.d_lo[2 + i] + pl, rg.d_hi[2 + i] + ph
        a_lo, a_hi = _abs_range(k_lo, k_hi)
        g_lo[13 + i] = 1.0 - a_hi * fol / st.vmax[i]
        g_hi[13 + i] = 1.0 - a_lo * fol / st.vmax[i]
    # -- z ----------------------------------------------------------------------------
    z_lo, z_hi = rg.lo[4], rg.hi[4]
    g_lo[11], g_hi[11] = z_lo - lim[2, 0], z_hi - lim[2, 0]
    g_lo[12], g_hi[12] = lim[2, 1] - z_hi, lim[2, 1] - z_lo
    q_lo[2], q_hi[2] = z_lo, z_hi
    a_lo, a_hi = _abs_range(rg.d_lo[4], rg.d_hi[4])
    g_lo[15] = 1.0 - a_hi * fol / st.vmax[2]
    g_hi[15] = 1.0 - a_lo * fol / st.vmax[2]

    # -- S, D, λ and the parallel singularity over the q box ---------------------------
    (q1l, q1h), (q2l, q2h) = qbox
    a1l, a1h = _sq_range(q1l, q1h)
    a2l, a2h = _sq_range(q2l, q2h)
    s_lo, s_hi = 2.0 + a1l + a2l, 2.0 + a1h + a2h
    dd_lo, dd_hi = _d_range(st, q1l, q1h, q2l, q2h)
    mv = m is not None and not st.serial and n > 0 and not points and not first
    if mv:
        # Mean-value forms along the path (refinement rounds): the q box holds points off
        # the path, which matters where the path runs along a level set of D (e.g. along
        # a singular curve); f(mid) ± h·max|f'| with f' from the chain rule does not.
        (n1l, n1h), (n2l, n2h) = nu2
        dq = []
        for i, (a_l, a_h) in enumerate(nu2):
            sig = float(st.modes[i])
            with np.errstate(divide="ignore"):
                k_lo = np.minimum(np.maximum(1.0 - a_l, 0.0) ** -1.5, _Q_CLIP)
                k_hi = np.minimum(np.maximum(1.0 - a_h, 0.0) ** -1.5, _Q_CLIP)
            dq.append(
                _mul_range(
                    rg.d_lo[i],
                    rg.d_hi[i],
                    sig * np.minimum(k_lo, k_hi),
                    sig * np.maximum(k_lo, k_hi),
                )
            )
        val, _ = pb.fam.values(curves, m, 0.5 * (s0 + s1))  # type: ignore[arg-type]
        h = 0.5 * (s1 - s0)
        qm = [_q_of_nu(val[i], float(st.modes[i])) for i in range(2)]
        # S' = 2 q1 q1' + 2 q2 q2'
        t1 = _mul_range(2.0 * q1l, 2.0 * q1h, *dq[0])
        t2 = _mul_range(2.0 * q2l, 2.0 * q2h, *dq[1])
        sd = np.maximum(np.abs(t1[0] + t2[0]), np.abs(t1[1] + t2[1]))
        sm = 2.0 + qm[0] ** 2 + qm[1] ** 2
        s_lo, s_hi = np.maximum(s_lo, sm - h * sd), np.minimum(s_hi, sm + h * sd)
        # D' = (s12 q2 − c12) q1' + (s12 q1 + c12) q2'
        e1 = _mul_range(*_lin(st.s12, q2l, q2h, -st.c12), *dq[0])
        e2 = _mul_range(*_lin(st.s12, q1l, q1h, st.c12), *dq[1])
        ddd = np.maximum(np.abs(e1[0] + e2[0]), np.abs(e1[1] + e2[1]))
        dm = st.s12 * (1.0 + qm[0] * qm[1]) + st.c12 * (qm[1] - qm[0])
        dd_lo, dd_hi = np.maximum(dd_lo, dm - h * ddd), np.minimum(dd_hi, dm + h * ddd)
    big_lo, big_hi, small_lo, small_hi = _sigma_bounds(s_lo, s_hi, dd_lo, dd_hi)
    lam_min, lam_max = st.lam_bounds
    # λ_1 = 1/σ_max > λ_min ⟺ 1 − λ_min² σ_max² > 0;  λ_2 = 1/σ_min < λ_max ⟺
    # λ_max² σ_min² − 1 > 0. Both are O(1) near the bound whatever the bounds are.
    g_lo[8], g_hi[8] = 1.0 - (lam_min * lam_min) * big_hi, 1.0 - (lam_min * lam_min) * big_lo
    g_lo[9], g_hi[9] = (lam_max * lam_max) * small_lo - 1.0, (lam_max * lam_max) * small_hi - 1.0
    with np.errstate(divide="ignore"):
        q_lo[3], q_hi[3] = 1.0 / np.sqrt(big_hi), 1.0 / np.sqrt(big_lo)
        q_lo[4], q_hi[4] = 1.0 / np.sqrt(small_hi), 1.0 / np.sqrt(small_lo)
    if st.serial:
        g_lo[10] = g_hi[10] = 1.0 - PARALLEL_THRESHOLD
    else:
        # τ δ = τ σ_1 σ_2 |β_1| |β_2| D,  |β_i| = √(1 − ν_i²)
        (n1l, n1h), (n2l, n2h) = nu2
        bb_lo = np.sqrt(np.maximum(1.0 - n1h, 0.0) * np.maximum(1.0 - n2h, 0.0))
        bb_hi = np.sqrt(np.maximum(1.0 - n1l, 0.0) * np.maximum(1.0 - n2l, 0.0))
        sgn = st.tau * st.modes[0] * st.modes[1]
        dl, dh = (dd_lo, dd_hi) if sgn > 0 else (-dd_hi, -dd_lo)
        td_lo, td_hi = _mul_range(bb_lo, bb_hi, dl, dh)
        if mv:
            # δ = s12 (β1 β2 + ν1 ν2) + c12 (β1 ν2 − ν1 β2) with signed β_i and β_i' = −q_i ν_i'
            beta = []
            dbeta = []
            for i, (a_l, a_h) in enumerate(nu2):
                sig = float(st.modes[i])
                b_l, b_h = np.sqrt(np.maximum(1.0 - a_h, 0.0)), np.sqrt(np.maximum(1.0 - a_l, 0.0))
                beta.append((b_l, b_h) if sig > 0 else (-b_h, -b_l))
                nd = _mul_range(*qbox[i], rg.d_lo[i], rg.d_hi[i])
                dbeta.append((-nd[1], -nd[0]))
            nu = [(rg.lo[i], rg.hi[i]) for i in range(2)]
            nud = [(rg.d_lo[i], rg.d_hi[i]) for i in range(2)]
            terms_s = [
                _mul_range(*dbeta[0], *beta[1]),
                _mul_range(*beta[0], *dbeta[1]),
                _mul_range(*nud[0], *nu[1]),
                _mul_range(*nu[0], *nud[1]),
            ]
            terms_c = [
                _mul_range(*dbeta[0], *nu[1]),
                _mul_range(*beta[0], *nud[1]),
                _mul_range(*nud[0], *beta[1]),
                _mul_range(*nu[0], *dbeta[1]),
            ]
            lo_s = terms_s[0][0] + terms_s[1][0] + terms_s[2][0] + terms_s[3][0]
            hi_s = terms_s[0][1] + terms_s[1][1] + terms_s[2][1] + terms_s[3][1]
            lo_c = terms_c[0][0] + terms_c[1][0] - terms_c[2][1] - terms_c[3][1]
            hi_c = terms_c[0][1] + terms_c[1][1] - terms_c[2][0] - terms_c[3][0]
            d_l, d_h = _mul_range(lo_s, hi_s, np.full(n, st.s12), np.full(n, st.s12))
            e_l, e_h = _mul_range(lo_c, hi_c, np.full(n, st.c12), np.full(n, st.c12))
            dmax = np.maximum(np.abs(d_l + e_l), np.abs(d_h + e_h))
            bm = [
                float(st.modes[i]) * np.sqrt(np.maximum(1.0 - val[i] ** 2, 0.0)) for i in range(2)
            ]
            delta_m = st.s12 * (bm[0] * bm[1] + val[0] * val[1]) + st.c12 * (
                bm[0] * val[1] - val[0] * bm[1]
            )
            td_lo = np.maximum(td_lo, st.tau * delta_m - h * dmax)
            td_hi = np.minimum(td_hi, st.tau * delta_m + h * dmax)
        g_lo[10], g_hi[10] = td_lo - PARALLEL_THRESHOLD, td_hi - PARALLEL_THRESHOLD
    return g_lo, g_hi, q_lo, q_hi


def _point_quantities(pb: _Problem, m: IntArray, s: FloatArray) -> dict[str, FloatArray]:
    """Quantities the report shows, at points ``(m, s)``; per-leg arrays are ``(2, n)``."""
    st = pb.st
    val, der = pb.fam.values(pb.curves, m, s)
    nu, z = val[0:2], val[4]
    rho = np.stack([_rho(st, i, val[i], val[2 + i]) for i in range(2)])
    beta = np.sqrt(np.maximum(1.0 - nu * nu, 0.0))
    q = np.stack([_q_of_nu(nu[i].copy(), float(st.modes[i])) for i in range(2)])
    if st.serial:
        q[:] = 0.0
    s_f = 2.0 + q[0] ** 2 + q[1] ** 2
    det = st.s12 * (1.0 + q[0] * q[1]) + st.c12 * (q[1] - q[0])
    big = 0.5 * (s_f + np.sqrt(np.maximum(s_f * s_f - 4.0 * det * det, 0.0)))
    small = det * det / np.maximum(big, 1e-300)
    with np.errstate(divide="ignore"):
        lam1, lam2 = 1.0 / np.sqrt(big), 1.0 / np.sqrt(small)
    sgn = st.tau * st.modes[0] * st.modes[1]
    delta = sgn * beta[0] * beta[1] * det if not st.serial else np.ones(m.shape[0])
    if st.serial:
        k = der[2:4]
    else:
        k = der[2:4] + q * st.lengths[:, None] * der[0:2]
    length = pb.curves.length[m]
    with np.errstate(divide="ignore", invalid="ignore"):
        per_feed = np.abs(np.concatenate([k, der[4:5]])) / np.where(length > 0, length, np.inf)
    return {
        "n": np.abs(nu) * st.lengths[:, None],
        "beta": beta,
        "rho": rho,
        "z": z,
        "lam1": lam1,
        "lam2": lam2,
        "delta": delta,
        "speed": per_feed * (pb.feed_over_len[m] * length),
        "speed_per_feed": per_feed,
    }


# --- the paving ------------------------------------------------------------------------


#: SUB_CHECKS columns are grouped by kind: first column of each group, and the KINDS index
#: of each group.
_GROUP_STARTS = np.flatnonzero(np.r_[True, _KIND_OF_SUB[1:] != _KIND_OF_SUB[:-1]])
_GROUP_KIND = _KIND_OF_SUB[_GROUP_STARTS]


def _by_kind(sub: BoolArray, out: BoolArray) -> None:
    """Any-of over the margin rows of each kind: ``(SUB, n)`` → ``out (KINDS, n)``."""
    ends = [*_GROUP_STARTS[1:].tolist(), _N_SUB]
    for g, (a, b) in enumerate(zip(_GROUP_STARTS.tolist(), ends, strict=True)):
        row = out[int(_GROUP_KIND[g])]
        np.copyto(row, sub[a])
        for r in range(a + 1, b):
            np.logical_or(row, sub[r], out=row)


@dataclass(frozen=True, eq=False)
class _Records:
    """Violating pieces: kind index, motion, parameter interval."""

    kind: IntArray
    motion: IntArray
    s0: FloatArray
    s1: FloatArray


#: Pieces evaluated together: large enough to amortize numpy's per-call cost, small
#: enough that temporaries stay in cache and are recycled (whole-array temporaries of
#: millions of elements cost more in page faults than in arithmetic).
_BLOCK = 32768


def _classify(
    pb: _Problem, m: IntArray | None, s0: FloatArray, s1: FloatArray
) -> tuple[BoolArray, BoolArray, FloatArray, FloatArray]:
    """Per kind: not proven valid, proven violating; and the quantity enclosures.

    Evaluated in blocks of :data:`_BLOCK` pieces. Returns ``(KINDS, n)`` booleans and
    ``(5, n)`` quantity bounds.
    """
    n = s0.size
    not_valid = np.empty((_N_KINDS, n), dtype=bool)
    invalid = np.empty((_N_KINDS, n), dtype=bool)
    q_lo = np.empty((_N_QTY, n))
    q_hi = np.empty((_N_QTY, n))
    for a in range(0, n, _BLOCK):
        b = min(n, a + _BLOCK)
        mb = np.arange(a, b, dtype=np.int64) if m is None else m[a:b]
        g_lo, g_hi, ql, qh = _enclose(pb, mb, s0[a:b], s1[a:b], first=m is None)
        # a kind is valid iff all its margins are; violating as soon as one margin is
        _by_kind(g_lo < -DECISION_EPS, not_valid[:, a:b])
        _by_kind(g_hi < -DECISION_EPS, invalid[:, a:b])
        q_lo[:, a:b], q_hi[:, a:b] = ql, qh
    return not_valid, invalid, q_lo, q_hi


def _pave(pb: _Problem) -> tuple[_Records, tuple[FloatArray, FloatArray], bool]:
    """Run the certified refinement on every motion.

    Returns the violating pieces, the first-round quantity enclosures per motion
    ``(5, N)`` lo/hi, and whether the safety cap was hit.
    """
    n = len(pb.curves)
    length = pb.curves.length
    m: IntArray | None = None  # first round: every motion as one piece, no gathering
    s0 = np.zeros(n)
    s1 = np.ones(n)
    pending = np.ones((_N_KINDS, n), dtype=bool)
    out: list[tuple[IntArray, IntArray, FloatArray, FloatArray]] = []
    first_q: tuple[FloatArray, FloatArray] = (np.zeros((_N_QTY, 0)), np.zeros((_N_QTY, 0)))
    capped = False
    for rnd in range(_MAX_ROUNDS):
        if s0.size == 0:
            break
        kind_notvalid, kind_invalid, q_lo, q_hi = _classify(pb, m, s0, s1)
        if rnd == 0:
            first_q = (q_lo, q_hi)
        mixed = pending & kind_notvalid & ~kind_invalid
        invalid = pending & kind_invalid
        mm = np.arange(n, dtype=np.int64) if m is None else m
        width = (s1 - s0) * length[mm]
        at_floor = width <= FLOOR_MM
        split = mixed.any(axis=0) & ~at_floor
        parts = np.where(width > _LONG_PIECE_MM, 8, 2)
        if rnd == _MAX_ROUNDS - 1 or int(parts[split].sum()) > _MAX_PIECES:
            capped = capped or bool(split.any())
            at_floor[:] = True
            split[:] = False
        record = invalid | (mixed & at_floor[None, :])
        kinds, rows = np.nonzero(record)
        if rows.size:
            out.append((kinds.astype(np.int64), mm[rows], s0[rows], s1[rows]))
        if not split.any():
            break
        idx = np.flatnonzero(split)
        parts = parts[idx]
        rep = np.repeat(idx, parts)
        starts = np.cumsum(parts) - parts
        j = (np.arange(rep.size) - np.repeat(starts, parts)).astype(np.float64)
        k = np.repeat(parts, parts).astype(np.float64)
        a, b = s0[rep], s1[rep]
        # children share their boundary values exactly (needed to merge stretches)
        new_s0 = np.where(j == 0, a, a + (b - a) * (j / k))
        new_s1 = np.where(j == k - 1, b, a + (b - a) * ((j + 1) / k))
        pending = mixed[:, rep]
        m, s0, s1 = mm[rep], new_s0, new_s1
    if not out:
        empty = _Records(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
        return empty, first_q, capped
    ks, ms, a0, a1 = (np.concatenate(x) for x in zip(*out, strict=True))
    return _Records(ks, ms, a0, a1), first_q, capped


def _stretches(rec: _Records) -> _Records:
    """Merge adjacent violating pieces into maximal stretches, per motion and kind."""
    if rec.kind.size == 0:
        return rec
    order = np.lexsort((rec.s0, rec.kind, rec.motion))
    k, mo, a, b = rec.kind[order], rec.motion[order], rec.s0[order], rec.s1[order]
    new = np.ones(k.size, dtype=bool)
    new[1:] = (k[1:] != k[:-1]) | (mo[1:] != mo[:-1]) | (a[1:] > b[:-1])
    first = np.flatnonzero(new)
    ends = np.maximum.reduceat(b, first)
    return _Records(k[first], mo[first], a[first], ends)


_UNREACHABLE = KINDS.index("unreachable")
#: Kinds reported inside an unreachable stretch: reach itself, and Z travel (no legs).
_LEGLESS = np.array([k in ("unreachable", "z_limit") for k in KINDS])


def _unreachable_of(rec: _Records) -> _Records:
    """The unreachable stretches of ``rec`` (merged stretches), sorted by motion and s."""
    sel = np.flatnonzero(rec.kind == _UNREACHABLE)
    order = sel[np.lexsort((rec.s0[sel], rec.motion[sel]))]
    return _Records(rec.kind[order], rec.motion[order], rec.s0[order], rec.s1[order])


def _inside(un: _Records, m: IntArray, a: FloatArray, b: FloatArray) -> BoolArray:
    """Pieces ``[a, b]`` of motions ``m`` lying wholly inside an unreachable stretch
    ``un`` (sorted by motion and s, as :func:`_unreachable_of`) of the same motion."""
    n, k = m.size, un.motion.size
    if n == 0 or k == 0:
        return np.zeros(n, dtype=bool)
    mo = np.concatenate([un.motion, m])
    s = np.concatenate([un.s0, a])
    tag = np.r_[np.zeros(k, np.int8), np.ones(n, np.int8)]  # a stretch first at ties
    order = np.lexsort((tag, s, mo))
    last = np.maximum.accumulate(np.where(order < k, order, -1))
    j = np.empty(n, dtype=np.int64)
    is_piece = order >= k
    j[order[is_piece] - k] = last[is_piece]
    ok = j >= 0
    jj = np.where(ok, j, 0)
    inside: BoolArray = ok & (un.motion[jj] == m) & (un.s1[jj] >= b)
    return inside


def _trim(rec: _Records) -> _Records:
    """Cut every stretch of a leg-dependent kind down to the reachable part of its motion.

    Inside an unreachable stretch the mechanism does not exist (ν is clipped to the
    reach), so only ``unreachable`` and ``z_limit`` are reported there. The parts removed
    are exactly the parts lying in a *reported* unreachable stretch of the same motion:
    a stretch split by one becomes two, one wholly inside is dropped. Nothing outside the
    reported unreachable stretches is removed, so the no-miss argument is unchanged.
    """
    un = _unreachable_of(rec)
    if un.motion.size == 0:
        return rec
    by_motion: dict[int, list[tuple[float, float]]] = {}
    for mo, u0, u1 in zip(un.motion.tolist(), un.s0.tolist(), un.s1.tolist(), strict=True):
        by_motion.setdefault(mo, []).append((u0, u1))
    kinds: list[int] = []
    motions: list[int] = []
    s0s: list[float] = []
    s1s: list[float] = []
    for kd, mo, a, b in zip(
        rec.kind.tolist(), rec.motion.tolist(), rec.s0.tolist(), rec.s1.tolist(), strict=True
    ):
        cuts = by_motion.get(mo) if not _LEGLESS[kd] else None
        parts = [(a, b)]
        if cuts:
            parts = []
            lo = a
            for u0, u1 in cuts:  # sorted, disjoint
                if u1 <= lo or u0 >= b:
                    continue
                if u0 > lo:
                    parts.append((lo, u0))
                lo = max(lo, u1)
                if lo >= b:
                    break
            if lo < b:
                parts.append((lo, b))
        for p0, p1 in parts:
            kinds.append(kd)
            motions.append(mo)
            s0s.append(p0)
            s1s.append(p1)
    out = _Records(
        np.array(kinds, dtype=np.int64),
        np.array(motions, dtype=np.int64),
        np.array(s0s, dtype=np.float64),
        np.array(s1s, dtype=np.float64),
    )
    order = np.lexsort((out.s0, out.kind, out.motion))
    return _Records(out.kind[order], out.motion[order], out.s0[order], out.s1[order])


# --- worst values -----------------------------------------------------------------------

_SAMPLES = 33
#: Stretches examined together by the worst-value search (memory bound).
_CHUNK = 4096


def _worst(pb: _Problem, st_rec: _Records) -> tuple[FloatArray, IntArray, FloatArray]:
    """For every stretch: the margin row with the most negative value, where, and how deep.

    Returns ``(s_worst, sub_index, margin)``. The search samples the stretch at 33 points
    and zooms four times (×16) around the best sample, vectorized over stretches in
    chunks (bounded memory).
    """
    ns = st_rec.kind.size
    best_s = st_rec.s0.copy()
    best_g = np.full(ns, np.inf)
    best_c = np.zeros(ns, dtype=np.int64)
    grid = np.linspace(0.0, 1.0, _SAMPLES)
    for c0 in range(0, ns, _CHUNK):
        sl = slice(c0, min(ns, c0 + _CHUNK))
        kind, s0, s1 = st_rec.kind[sl], st_rec.s0[sl], st_rec.s1[sl]
        k = kind.size
        rows_of_kind = _KIND_OF_SUB[:, None] == kind[None, :]  # (SUB, k)
        legless = _LEGLESS[kind]
        mm = np.repeat(st_rec.motion[sl], _SAMPLES)
        lo, hi = s0.copy(), s1.copy()
        bs, bg, bc = best_s[sl], best_g[sl], best_c[sl]
        r = np.arange(k)
        for _zoom in range(5):
            s = (lo[:, None] + (hi - lo)[:, None] * grid[None, :]).ravel()
            g = _enclose(pb, mm, s, s, points=True)[0].reshape(_N_SUB, k, _SAMPLES)
            # a leg-dependent kind is only evaluated where both legs reach (ν unclipped):
            # beyond, its values are those of a clipped, non-existent mechanism
            gone = (g[0] <= 0.0) | (g[1] <= 0.0)
            gone &= ~legless[:, None]
            g = np.where(rows_of_kind[:, :, None] & ~gone[None], g, np.inf)
            col = g.argmin(axis=0)  # (k, SAMPLES)
            gmin = g.min(axis=0)
            j = gmin.argmin(axis=1)
            cand = gmin[r, j]
            better = cand < bg
            bs = np.where(better, s.reshape(k, _SAMPLES)[r, j], bs)
            bc = np.where(better, col[r, j], bc)
            bg = np.where(better, cand, bg)
            step = (hi - lo) / (_SAMPLES - 1)
            lo = np.maximum(s0, bs - step)
            hi = np.minimum(s1, bs + step)
        best_s[sl], best_g[sl], best_c[sl] = bs, bg, bc
    return best_s, best_c, best_g


# --- the fast pass: a certified tile grid for short lines ------------------------------

#: Tiles per side of the fast pass's grid over the program's XY extent.
_TILES = 256


@dataclass(frozen=True, eq=False)
class _Fast:
    """What the fast pass decided and learnt, for N motions.

    ``accepted`` motions are proven valid for every check. ``cell`` ``(N,)`` is the block
    of tiles holding each accepted motion (−1 for the others); ``lam1_lo``, ``lam2_hi``
    bound λ_1 from below and λ_2 from above over each block. ``seen_lo``, ``seen_hi``
    ``(5,)`` are the extremes of ρ_1, ρ_2, ρ_3, λ_1, λ_2 at points of the path (attained
    values); over the accepted motions the ranges of ρ_1, ρ_2, ρ_3 are exact and are
    folded in, so only their λ bounds (per block, not per motion: no N-sized arrays) may
    still need refining.
    """

    accepted: BoolArray
    cell: npt.NDArray[np.int32]
    lam1_lo: FloatArray
    lam2_hi: FloatArray
    seen_lo: FloatArray
    seen_hi: FloatArray


def _sigma_bounds(
    s_lo: FloatArray, s_hi: FloatArray, dd_lo: FloatArray, dd_hi: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Bounds of ``σ_max²`` and ``σ_min²`` of ``J⁻¹`` over the box ``[S] × [D]``.

    ``σ_max² = (S + √(S² − 4D²))/2`` grows with ``S`` and falls with ``D²``;
    ``σ_min² = 2D²/(S + √(S² − 4D²))`` does the opposite: corners of the ``(S, D²)`` box
    bound both; off the feasible corner (``S_lo < 2√D²_hi``) ``σ_min² ≤ σ_min σ_max = |D|``.
    """
    d2_lo, d2_hi = _sq_range(dd_lo, dd_hi)
    disc_l = np.sqrt(np.maximum(s_lo * s_lo - 4.0 * d2_hi, 0.0))
    disc_h = np.sqrt(np.maximum(s_hi * s_hi - 4.0 * d2_lo, 0.0))
    big_lo = 0.5 * (s_lo + disc_l)
    big_hi = 0.5 * (s_hi + disc_h)
    small_lo = 2.0 * d2_lo / (s_hi + disc_h)
    small_hi = np.where(
        s_lo * s_lo >= 4.0 * d2_hi, 2.0 * d2_hi / np.maximum(s_lo + disc_l, 1e-300), np.sqrt(d2_hi)
    )
    return big_lo, big_hi, small_lo, small_hi


def _d_range(
    st: _Setup, q1l: FloatArray, q1h: FloatArray, q2l: FloatArray, q2h: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Range of ``D = s12 (1 + q1 q2) + c12 (q2 − q1)`` over a q box (bilinear: corners)."""
    c1 = st.s12 * (1.0 + q1l * q2l) + st.c12 * (q2l - q1l)
    c2 = st.s12 * (1.0 + q1l * q2h) + st.c12 * (q2h - q1l)
    c3 = st.s12 * (1.0 + q1h * q2l) + st.c12 * (q2l - q1h)
    c4 = st.s12 * (1.0 + q1h * q2h) + st.c12 * (q2h - q1h)
    return (
        np.minimum(np.minimum(c1, c2), np.minimum(c3, c4)),
        np.maximum(np.maximum(c1, c2), np.maximum(c3, c4)),
    )


def _box_margins(
    st: _Setup, nl: FloatArray, nh: FloatArray, tl: FloatArray, th: FloatArray
) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
    """Position checks over boxes of ``(ν_1, ν_2, t_1, t_2)`` (rows of the ``(2, n)`` args).

    Returns whether every position margin (reach, serial and parallel singularity, joint
    limits, λ bounds: rows 0-10 of :data:`SUB_CHECKS`) is proven ``≥ −ε`` over the box,
    the bound ``max |q_i|`` ``(2, n)``, and bounds ``λ_1 ≥ lam1_lo``, ``λ_2 ≤ lam2_hi``.
    The enclosures are those of :func:`_enclose` without the path-dependent forms: exact
    ranges of ``ν²``, monotonicity of ``q`` in ``ν``, the natural extension of ``ρ`` and
    the corners of the ``[q_1] × [q_2]`` box.
    """
    eps = -DECISION_EPS
    lim = st.limits
    ok = np.ones(nl.shape[1], dtype=bool)
    qb: list[tuple[FloatArray, FloatArray]] = []
    nu2: list[tuple[FloatArray, FloatArray]] = []
    qabs = np.empty_like(nl)
    for i in range(2):
        sigma = float(st.modes[i])
        a2l, a2h = _sq_range(nl[i], nh[i])
        nu2.append((a2l, a2h))
        ok &= 1.0 - a2h >= eps  # reach
        ok &= (1.0 - SERIAL_THRESHOLD**2) - a2h >= eps  # serial singularity
        if sigma > 0:
            ql, qh = _q_of_nu(nl[i], sigma), _q_of_nu(nh[i], sigma)
        else:
            ql, qh = _q_of_nu(nh[i], sigma), _q_of_nu(nl[i], sigma)
        qb.append((ql, qh))
        qabs[i] = np.maximum(np.abs(ql), np.abs(qh))
        if st.serial:
            r_lo, r_hi = tl[i], th[i]
        else:
            li = float(st.lengths[i])
            b_lo = np.sqrt(np.maximum(1.0 - a2h, 0.0)) * (sigma * li)
            b_hi = np.sqrt(np.maximum(1.0 - a2l, 0.0)) * (sigma * li)
            r_lo = tl[i] - np.maximum(b_lo, b_hi)
            r_hi = th[i] - np.minimum(b_lo, b_hi)
        ok &= (r_lo - lim[i, 0] >= eps) & (lim[i, 1] - r_hi >= eps)
    (q1l, q1h), (q2l, q2h) = qb
    a1l, a1h = _sq_range(q1l, q1h)
    b1l, b1h = _sq_range(q2l, q2h)
    dd_lo, dd_hi = _d_range(st, q1l, q1h, q2l, q2h)
    _, big_hi, small_lo, _ = _sigma_bounds(2.0 + a1l + b1l, 2.0 + a1h + b1h, dd_lo, dd_hi)
    lam_min, lam_max = st.lam_bounds
    ok &= 1.0 - (lam_min * lam_min) * big_hi >= eps
    ok &= (lam_max * lam_max) * small_lo - 1.0 >= eps
    if not st.serial:
        (n1l, n1h), (n2l, n2h) = nu2
        bb_lo = np.sqrt(np.maximum(1.0 - n1h, 0.0) * np.maximum(1.0 - n2h, 0.0))
        bb_hi = np.sqrt(np.maximum(1.0 - n1l, 0.0) * np.maximum(1.0 - n2l, 0.0))
        sgn = st.tau * st.modes[0] * st.modes[1]
        dl, dh = (dd_lo, dd_hi) if sgn > 0 else (-dd_hi, -dd_lo)
        td_lo, _ = _mul_range(bb_lo, bb_hi, dl, dh)
        ok &= td_lo - PARALLEL_THRESHOLD >= eps
    with np.errstate(divide="ignore"):
        lam1_lo = 1.0 / np.sqrt(big_hi)
        lam2_hi = 1.0 / np.sqrt(small_lo)
    return ok, qabs, lam1_lo, lam2_hi


def _block(x: npt.NDArray[Any], fill: Any, reduce: Any) -> npt.NDArray[Any]:
    """``reduce`` over each 2×2 block of tiles ``[i, i+1] × [j, j+1]`` (``fill`` past the
    far edges): what a motion spanning at most two tiles per axis needs."""
    p = np.pad(x, ((0, 1), (0, 1)), constant_values=fill)
    out: npt.NDArray[Any] = reduce(
        reduce(p[:-1, :-1], p[1:, :-1]), reduce(p[:-1, 1:], p[1:, 1:])
    )
    return out


#: Motions the fast pass examines together (temporaries stay in cache, see _BLOCK).
_FAST_BLOCK = 65536


def _fast_pass(st: _Setup, curves: Curves, motions: Motions, feeds: FloatArray) -> _Fast:
    """Decide most straight motions with one table lookup each (soundness below).

    The program's XY extent (machine coordinates) is cut into at most
    :data:`_TILES` × :data:`_TILES` square tiles; every tile, *padded* by far more than
    the rounding of the tile index computation, is checked once with the box enclosures
    of :func:`_box_margins` (ν_i and t_i are affine in the table point, so their ranges
    over a box are exact). A straight motion whose bounding box lies in a 2×2 block of
    tiles that are all proven lies, as a segment, inside their union (a box), so every
    position margin is ≥ −ε along it. Z is affine along a line (exact range from the end
    points); the joint speeds obey ``|ρ̇_i| / F · ℓ = |t_i' + q_i n_i'| ≤ |t_i'| +
    max|q_i| L_i |ν_i'|`` with ``max|q_i|`` over the block. A motion passing all of this is
    proven valid for every check; every other motion (arcs, long or marginal lines) goes
    to the full refinement of :func:`_pave`.
    """
    n = len(curves)
    seen_lo, seen_hi = np.full(_N_QTY, np.inf), np.full(_N_QTY, -np.inf)
    none = _Fast(
        np.zeros(n, dtype=bool), np.full(n, -1, np.int32), np.zeros(0), np.zeros(0),
        seen_lo, seen_hi,
    )
    if n == 0:
        return none
    w, w0 = _functionals(st)
    wt = np.ascontiguousarray(w.T)
    start, end = motions.start, motions.end
    # start[k+1] == end[k] (the interpreter's invariant, checked): the values at the ends
    # of the motions and at the first start are the values at every vertex
    chained = bool(np.array_equal(start[1:], end[:-1]))
    _seen(st, wt @ start[:1].T + w0[:, None], none)
    ends = (end, start) if not chained else (end,)
    bounds = [(float(x[:, c].min()), float(x[:, c].max())) for c in (0, 1) for x in (start, end)]
    gx0, gx1 = min(bounds[0][0], bounds[1][0]), max(bounds[0][1], bounds[1][1])
    gy0, gy1 = min(bounds[2][0], bounds[3][0]), max(bounds[2][1], bounds[3][1])
    if not all(math.isfinite(v) for v in (gx0, gx1, gy0, gy1)):
        return none
    h = max(gx1 - gx0, gy1 - gy0, 1e-3) / _TILES
    nx = int((gx1 - gx0) / h) + 2
    ny = int((gy1 - gy0) / h) + 2
    # padding: ≫ the rounding of floor((x − x0) / h) (relative 1e-16 of the coordinates)
    pad = 1e-7 * max(h, abs(gx0), abs(gx1), abs(gy0), abs(gy1), 1.0)
    cx = np.repeat(gx0 + (np.arange(nx) + 0.5) * h, ny)
    cy = np.tile(gy0 + (np.arange(ny) + 0.5) * h, nx)
    # exact ranges of the functionals ν_1, ν_2, t_1, t_2 over the padded tiles
    cen = w[0, :4, None] * cx[None, :] + w[1, :4, None] * cy[None, :] + w0[:4, None]
    rad = (np.abs(w[0, :4]) + np.abs(w[1, :4]))[:, None] * (0.5 * h + pad)
    t_lo, t_hi = cen - rad, cen + rad
    ok, qabs, lam1_lo, lam2_hi = _box_margins(st, t_lo[0:2], t_hi[0:2], t_lo[2:4], t_hi[2:4])
    ok2 = _block(ok.reshape(nx, ny), False, np.logical_and).ravel()
    qmax = [_block(qabs[i].reshape(nx, ny), np.inf, np.maximum).ravel() for i in range(2)]
    l1 = _block(lam1_lo.reshape(nx, ny), np.inf, np.minimum).ravel()
    l2 = _block(lam2_hi.reshape(nx, ny), -np.inf, np.maximum).ravel()
    fast = _Fast(none.accepted, none.cell, l1, l2, seen_lo, seen_hi)
    lim = st.limits
    eps = -DECISION_EPS
    for a0 in range(0, n, _FAST_BLOCK):
        sl = slice(a0, min(n, a0 + _FAST_BLOCK))
        pa, pb = start[sl], end[sl]
        va = wt @ pa.T + w0[:, None]  # (5, k): ν_1, ν_2, t_1, t_2, z at s = 0
        vb = wt @ pb.T + w0[:, None]  # ... and at s = 1 (lines)
        for x in ends:
            _seen(st, vb if x is end else va, fast)
        xa, xb, ya, yb = pa[:, 0], pb[:, 0], pa[:, 1], pb[:, 1]
        i0 = np.floor((np.minimum(xa, xb) - gx0) / h)
        j0 = np.floor((np.minimum(ya, yb) - gy0) / h)
        acc = np.floor((np.maximum(xa, xb) - gx0) / h) - i0 <= 1.0
        acc &= np.floor((np.maximum(ya, yb) - gy0) / h) - j0 <= 1.0
        acc &= ~curves.is_arc[sl]
        cell = (np.minimum(i0, nx - 1) * ny + np.minimum(j0, ny - 1)).astype(np.int64)
        acc &= ok2[cell]
        # Z travel: exact along a line
        z_lo, z_hi = np.minimum(va[4], vb[4]), np.maximum(va[4], vb[4])
        acc &= (z_lo - lim[2, 0] >= eps) & (lim[2, 1] - z_hi >= eps)
        # joint speeds: ρ̇_i / F · ℓ = t_i' + q_i L_i ν_i' with |q_i| ≤ its max over the block
        der = vb - va  # f' = f(1) − f(0) along a line
        length = curves.length[sl]
        with np.errstate(divide="ignore", invalid="ignore"):
            fol = np.where(length > 0, feeds[sl] / length, 0.0)
        for i in range(2):
            k = np.abs(der[2 + i])
            if not st.serial:
                k += qmax[i][cell] * (float(st.lengths[i]) * np.abs(der[i]))
            acc &= 1.0 - k * fol / st.vmax[i] >= eps
        acc &= 1.0 - np.abs(der[4]) * fol / st.vmax[2] >= eps
        fast.accepted[sl] = acc
        fast.cell[sl] = np.where(acc, cell, -1)
        if not acc.any():
            continue
        # over the accepted lines ρ_i (ends and the interior critical point) and z have
        # exact ranges: fold them into the attained extremes
        for i in range(2):
            r0 = _rho(st, i, va[i], va[2 + i])
            r1 = _rho(st, i, vb[i], vb[2 + i])
            r_lo, r_hi = np.minimum(r0, r1)[acc], np.maximum(r0, r1)[acc]
            if not st.serial:
                crit = _line_crit(st, i, va, der)
                inside = np.flatnonzero(np.isfinite(crit) & acc)
                if inside.size:
                    sc = crit[inside]
                    rc = _rho(
                        st,
                        i,
                        va[i, inside] + sc * der[i, inside],
                        va[2 + i, inside] + sc * der[2 + i, inside],
                    )
                    r_lo, r_hi = np.concatenate([r_lo, rc]), np.concatenate([r_hi, rc])
            seen_lo[i] = min(seen_lo[i], float(r_lo.min()))
            seen_hi[i] = max(seen_hi[i], float(r_hi.max()))
        seen_lo[2] = min(seen_lo[2], float(z_lo[acc].min()))
        seen_hi[2] = max(seen_hi[2], float(z_hi[acc].max()))
    return fast


def _line_crit(st: _Setup, i: int, v0: FloatArray, der: FloatArray) -> FloatArray:
    """``s*`` in (0, 1) of the interior critical point of ``ρ_i`` along lines (NaN if none).

    ``v0`` and ``der`` are the functionals at ``s = 0`` and their s-derivatives, ``(5, n)``;
    ``n* / L = −σ sgn(t' ν') |t'| / ℓ_P`` (see :func:`_problem`).
    """
    tp, nup = der[2 + i], der[i]
    lp = np.hypot(tp, st.lengths[i] * nup)
    with np.errstate(divide="ignore", invalid="ignore"):
        nstar = -st.modes[i] * np.sign(tp * nup) * np.abs(tp) / lp
        s_star = (nstar - v0[i]) / nup
    ok = (nup != 0) & (lp > 0) & np.isfinite(s_star) & (s_star > 0.0) & (s_star < 1.0)
    return np.where(ok, s_star, np.nan)


def _seen(st: _Setup, vv: FloatArray, fast: _Fast) -> None:
    """Record the extremes of ρ_1, ρ_2, z, λ_1, λ_2 at the vertices ``vv (5, V)``."""
    vals = [_rho(st, i, vv[i], vv[2 + i]) for i in range(2)] + [vv[4]]
    if st.serial:
        lam1 = lam2 = np.ones(vv.shape[1])
    else:
        q = [_q_of_nu(vv[i].copy(), float(st.modes[i])) for i in range(2)]
        s_f = 2.0 + q[0] * q[0] + q[1] * q[1]
        det = st.s12 * (1.0 + q[0] * q[1]) + st.c12 * (q[1] - q[0])
        big = 0.5 * (s_f + np.sqrt(np.maximum(s_f * s_f - 4.0 * det * det, 0.0)))
        small = det * det / np.maximum(big, 1e-300)
        with np.errstate(divide="ignore"):
            lam1, lam2 = 1.0 / np.sqrt(big), 1.0 / np.sqrt(small)
    # ρ and λ only where both legs reach: beyond, ν is clipped and the values are those
    # of a mechanism that does not exist (the points are reported as unreachable)
    reach = np.ones(vv.shape[1], dtype=bool)
    if not st.serial:
        reach = (1.0 - vv[0] * vv[0] > 0.0) & (1.0 - vv[1] * vv[1] > 0.0)
    for col, x in enumerate([*vals, lam1, lam2]):
        x = x[np.isfinite(x) & (reach | (col == 2))]  # z (column 2) needs no leg
        if x.size:
            fast.seen_lo[col] = min(fast.seen_lo[col], float(x.min()))
            fast.seen_hi[col] = max(fast.seen_hi[col], float(x.max()))


# --- the public API ---------------------------------------------------------------------


def parse_vector(text: str, option: str) -> tuple[float, float, float]:
    """``"X,Y,Z"`` → three finite floats (mm).

    Raises
    ------
    OptionError
        Naming ``option`` when ``text`` is not three finite comma-separated numbers.
    """
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise OptionError(option, f"expected three numbers X,Y,Z in mm, got {text!r}")
    return values[0], values[1], values[2]


def machine_for_request(
    machine: MachineDescription,
    *,
    offset: Sequence[float] | None = None,
    initial_position: Sequence[float] | None = None,
) -> MachineDescription:
    """The machine description a request validates on.

    Parameters
    ----------
    machine
        The chosen machine.
    offset : (3,), optional
        Where the part zero is, machine coordinates, mm: it **replaces the G54 work
        offset** (the default coordinate system of LinuxCNC), so a program that selects
        no coordinate system runs at ``machine = program + offset`` (+ G92 and tool
        length). Other systems (G55...) and G53 moves are unaffected.
    initial_position : (3,), optional
        Where the machine is when the program starts, machine coordinates, mm; replaces
        the description's ``initial_position``.

    Raises
    ------
    OptionError
        For a non-finite or mis-shaped vector.
    """
    update: dict[str, object] = {}
    for name, vec in (("offset", offset), ("initial_position", initial_position)):
        if vec is None:
            continue
        vals = tuple(float(v) for v in vec)
        if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
            raise OptionError(name, f"expected three finite numbers (mm), got {list(vec)!r}")
        if name == "offset":
            offsets = dict(machine.work_offsets)
            offsets["G54"] = vals
            update["work_offsets"] = offsets
        else:
            update["initial_position"] = vals
    return machine.model_copy(update=update) if update else machine


def _resolve(machine: MachineDescription) -> MachineDescription:
    if machine.joint_limits is not None and machine.table_origin is not None:
        return machine
    from pkmcheck.zone import resolve_machine

    return resolve_machine(machine)


def _fmt(v: float) -> str:
    return f"{v:.6g}" if abs(v) < 1e-3 or abs(v) >= 1e6 else f"{v:.4f}"


_UNITS = {"unreachable": "mm", "joint_limit": "mm", "z_limit": "mm", "joint_speed": "mm/min"}


def _to_program(motions: Motions, idx: IntArray | None, pts: FloatArray) -> FloatArray:
    """Program coordinates of machine points ``pts (K, 3)`` of motions ``idx`` (``None``:
    one point per motion, in order).

    ``machine_xy = R(θ) program_xy + offset_xy`` (θ the G10 L2 R rotation, degrees), so
    ``program = R(−θ) (machine − offset)``; Z is not rotated.
    """
    p: FloatArray = pts - _take(motions.work_offset.T, idx).T
    if motions.xy_rotation is not None:
        th = np.radians(_take(motions.xy_rotation, idx))
        c, s = np.cos(th), np.sin(th)
        x, y = p[:, 0].copy(), p[:, 1].copy()
        p[:, 0] = c * x + s * y
        p[:, 1] = c * y - s * x
    return p


def _violations(
    pb: _Problem, motions: Motions, rec: _Records, feeds: FloatArray, index: IntArray
) -> list[Violation]:
    """The report's violations of stretches ``rec`` of the motions of ``pb``, which are
    motions ``index`` of ``motions`` (``feeds`` is per motion of ``pb``)."""
    if rec.kind.size == 0:
        return []
    st = pb.st
    s_w, sub, g_w = _worst(pb, rec)
    q = _point_quantities(pb, rec.motion, s_w)
    glob = index[rec.motion]
    p_from = _to_program(motions, glob, pb.curves.points(rec.motion, rec.s0))
    p_to = _to_program(motions, glob, pb.curves.points(rec.motion, rec.s1))
    # max_feed of a joint_speed stretch: the feed at which its fastest joint, relative to
    # its maximum, just reaches it. The joint-speed margin is 1 − max_i |ρ̇_i| / ρ̇_max,i and
    # |ρ̇_i| is proportional to the feed, so the feed it holds is F / (1 − g_w) with g_w
    # the margin at the worst point found by the zoomed search of _worst (coarse samples
    # alone miss a sharp peak and report a feed the actuators cannot hold).
    is_speed = np.asarray(KINDS)[rec.kind] == "joint_speed"
    with np.errstate(divide="ignore", invalid="ignore"):
        max_feed = np.where(is_speed, feeds[rec.motion] / (1.0 - g_w), np.nan)
    out: list[Violation] = []
    lim = st.limits
    lam_min, lam_max = st.lam_bounds
    for r in range(rec.kind.size):
        kind = KINDS[int(rec.kind[r])]
        j = int(sub[r])
        axis = SUB_CHECKS[j].axis
        leg = 0 if axis == "rho1" else 1
        worst: float
        limit: float
        if kind == "unreachable":
            worst, limit = float(q["n"][leg, r]), float(st.lengths[leg])
            what = (
                f"leg {leg + 1} cannot reach: distance to its rail {_fmt(worst)} mm"
                f" > L = {_fmt(limit)} mm"
            )
        elif kind == "serial_singularity":
            worst, limit = float(q["beta"][leg, r]), SERIAL_THRESHOLD
            what = (
                f"leg {leg + 1} near a serial singularity:"
                f" |cos(theta - alpha)| = {_fmt(worst)} < {limit}"
            )
        elif kind == "joint_limit":
            worst = float(q["rho"][leg, r])
            upper = j in (5, 7)  # rows of the upper joint limits
            limit = float(lim[leg, 1 if upper else 0])
            side = "above its upper" if upper else "below its lower"
            what = f"{axis} = {_fmt(worst)} mm {side} limit {_fmt(limit)} mm"
        elif kind == "z_limit":
            worst = float(q["z"][r])
            upper = j == 12  # row of z <= z_max
            limit = float(lim[2, 1 if upper else 0])
            side = "above the Z travel maximum" if upper else "below the Z travel minimum"
            what = f"z = {_fmt(worst)} mm (machine) {side} {_fmt(limit)} mm"
        elif kind == "lambda_min":
            worst, limit = float(q["lam1"][r]), lam_min
            what = f"lambda1 = {_fmt(worst)} not above lambda_min = {_fmt(limit)}"
        elif kind == "lambda_max":
            worst, limit = float(q["lam2"][r]), lam_max
            what = f"lambda2 = {_fmt(worst)} not below lambda_max = {_fmt(limit)}"
        elif kind == "parallel_singularity":
            worst, limit = float(q["delta"][r]), PARALLEL_THRESHOLD
            what = f"near a parallel singularity: tau * det A / (L1 L2) = {_fmt(worst)} < {limit}"
        else:  # joint_speed
            ax = j - 13  # rows 13..15: rho1, rho2, rho3 speeds
            worst, limit = float(q["speed"][ax, r]), float(st.vmax[ax])
            what = (
                f"{axis} speed {_fmt(worst)} mm/min exceeds its maximum {_fmt(limit)} mm/min "
                f"at feed {_fmt(float(feeds[rec.motion[r]]))} mm/min; the actuators hold "
                f"{_fmt(float(max_feed[r]))} mm/min"
            )
        s0, s1 = float(rec.s0[r]), float(rec.s1[r])
        out.append(
            Violation(
                kind=kind,
                severity="warning" if kind == "joint_speed" else "error",
                line=int(motions.line[glob[r]]),
                motion=int(glob[r]),
                s=(s0, s1),
                **{"from": tuple(float(v) for v in p_from[r])},
                to=tuple(float(v) for v in p_to[r]),
                worst=worst,
                limit=limit,
                axis=axis,
                message=f"{what} (s = {s0:.6f}..{s1:.6f} of the motion)",
                max_feed=float(max_feed[r]) if kind == "joint_speed" else None,
            )
        )
    return out


#: The program-wide extremes the summary reports: (quantity column, +1 min / −1 max).
_SUMMARY_SEARCHES = (
    (0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0), (2, -1.0), (3, 1.0), (4, -1.0)
)


def _edge_values(st: _Setup, curves: Curves, feeds: FloatArray, un: _Records) -> FloatArray:
    """ρ_1, ρ_2, ρ_3, λ_1, λ_2 ``(5, K)`` at the reach limits next to the ends of the
    unreachable stretches ``un`` (global motion indices): where ρ_i has an infinite
    slope and λ_1 → 0, so the summary's branch and bound would only creep towards them.

    Each edge is bracketed between the stretch end and a point 1 µm outside it, on the
    reachable side, and bisected (60 halvings); the value is taken at the reachable end of
    the final bracket (both legs reach: a value of the mechanism).
    """
    ends_m = np.concatenate([un.motion[un.s0 > 0.0], un.motion[un.s1 < 1.0]])
    inner = np.concatenate([un.s0[un.s0 > 0.0], un.s1[un.s1 < 1.0]])
    length = curves.length[ends_m]
    step = np.where(length > 0, 1e-3 / np.where(length > 0, length, 1.0), 0.0)
    n0 = int((un.s0 > 0.0).sum())
    outer = np.concatenate([un.s0[un.s0 > 0.0] - step[:n0], un.s1[un.s1 < 1.0] + step[n0:]])
    outer = np.clip(outer, 0.0, 1.0)
    # the reported end may lie up to FLOOR_MM outside the true edge: look 2 FLOOR_MM inside
    into = 2e3 * FLOOR_MM * step  # step is 1e-3 mm of path
    inner = np.concatenate([np.minimum(inner[:n0] + into[:n0], un.s1[un.s0 > 0.0]),
                            np.maximum(inner[n0:] - into[n0:], un.s0[un.s1 < 1.0])])
    if ends_m.size == 0:
        return np.zeros((_N_QTY, 0))
    motions_u, mi = np.unique(ends_m, return_inverse=True)
    pb = _problem(st, curves.subset(motions_u), feeds[motions_u])
    m = mi.astype(np.int64)

    def reach(s: FloatArray) -> BoolArray:
        g = _enclose(pb, m, s, s, points=True)[0]
        out: BoolArray = (g[0] > 0.0) & (g[1] > 0.0)
        return out

    good = reach(outer) & ~reach(inner)
    r, u = outer.copy(), inner.copy()  # reachable, unreachable ends of the bracket
    for _ in range(60):
        mid = 0.5 * (r + u)
        ok = reach(mid)
        r = np.where(ok, mid, r)
        u = np.where(ok, u, mid)
    q = _enclose(pb, m, r, r, points=True)[2]
    keep: FloatArray = q[:, good & reach(r)]
    return keep


def _global_extremes(
    st: _Setup,
    curves: Curves,
    feeds: FloatArray,
    fast: _Fast,
    rest: IntArray,
    rest_bounds: tuple[FloatArray, FloatArray],
    tol: float = 1e-6,
    unreachable: _Records | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Program-wide min and max of ρ_1, ρ_2, ρ_3, min λ_1, max λ_2 by branch and bound.

    The motions the fast pass accepted contribute their exact ρ and z ranges (in
    ``fast.seen_*``) and per-block λ bounds; the others (``rest``) their first-round
    enclosures ``rest_bounds`` ``(5, len(rest))`` lo/hi. The best value attained bounds
    an extreme from inside, the enclosures from outside; only motions whose bound can beat
    the best by more than ``tol`` are refined (the most promising 4096 are kept each
    round), so a program whose extremes sit at vertices needs little refinement.
    Returns ``(5,)`` lows and highs (``lows[4]``, ``highs[3]`` are not searched: NaN).

    With ``unreachable`` (the reported unreachable stretches, global motion indices,
    sorted as :func:`_unreachable_of`), the extremes are those of the reachable parts:
    pieces wholly inside a stretch are dropped and only points where both legs reach
    (ν unclipped) count as attained values.
    """
    lows = np.full(_N_QTY, np.nan)
    highs = np.full(_N_QTY, np.nan)
    q_lo, q_hi = rest_bounds
    edge_q = _edge_values(st, curves, feeds, unreachable) if unreachable is not None else None
    for col, sense in _SUMMARY_SEARCHES:
        rest_bound = q_lo[col] if sense > 0 else -q_hi[col]
        best = float(fast.seen_lo[col]) if sense > 0 else -float(fast.seen_hi[col])
        if edge_q is not None and edge_q.shape[1]:
            best = min(best, float((sense * edge_q[col]).min()))
        with np.errstate(invalid="ignore"):
            pick = np.flatnonzero(~(rest_bound >= best - tol))  # NaN bounds are refined too
        cand, all_bound = rest[pick], rest_bound[pick]
        if col >= 3 and fast.lam1_lo.size:
            block = fast.lam1_lo if sense > 0 else -fast.lam2_hi
            mark = np.zeros(block.size + 1, dtype=bool)  # last entry: cell −1
            mark[:-1] = block < best - tol
            if mark.any():
                extra = np.flatnonzero(mark[fast.cell])
                cand = np.concatenate([cand, extra])
                all_bound = np.concatenate([all_bound, block[fast.cell[extra]]])
        all_bound = np.nan_to_num(all_bound, nan=-np.inf)
        if cand.size > 4096:
            top = np.argpartition(all_bound, 4095)[:4096]
            cand, all_bound = cand[top], all_bound[top]
        if cand.size:
            pb = _problem(st, curves.subset(cand), feeds[cand])
            bound = all_bound
            m = np.arange(cand.size, dtype=np.int64)
            s0, s1 = np.zeros(cand.size), np.ones(cand.size)
            for rnd in range(40):
                if rnd > 2 and not math.isfinite(best):
                    break  # unbounded (e.g. λ at a serial singularity): reported as such
                top = np.argpartition(bound, 63)[:64] if bound.size > 64 else np.arange(bound.size)
                pm = np.concatenate([m[top]] * 3)
                ps = np.concatenate([s0[top], s1[top], 0.5 * (s0[top] + s1[top])])
                g_pt, _, q_pt, _ = _enclose(pb, pm, ps, ps, points=True)
                vals = sense * q_pt[col]
                ok = np.isfinite(vals)
                if unreachable is not None:
                    ok &= (g_pt[0] > 0.0) & (g_pt[1] > 0.0)
                vals = vals[ok]
                if vals.size:
                    best = min(best, float(vals.min()))
                keep = np.flatnonzero(bound < best - tol)
                if keep.size == 0:
                    break
                if keep.size > 4096:
                    keep = keep[np.argpartition(bound[keep], 4095)[:4096]]
                m, s0, s1 = m[keep], s0[keep], s1[keep]
                mid = 0.5 * (s0 + s1)
                m = np.concatenate([m, m])
                s0, s1 = np.concatenate([s0, mid]), np.concatenate([mid, s1])
                if unreachable is not None:
                    out = _inside(unreachable, cand[m], s0, s1)
                    if out.any():
                        m, s0, s1 = m[~out], s0[~out], s1[~out]
                        if m.size == 0:
                            break
                _, _, lo, hi = _enclose(pb, m, s0, s1)
                bound = lo[col] if sense > 0 else -hi[col]
        if sense > 0:
            lows[col] = best
        else:
            highs[col] = -best
    return lows, highs


def _extent(curves: Curves, motions: Motions) -> Extent | None:
    """Bounding box of every exact curve, program coordinates (:func:`_to_program`)."""
    n = len(curves)
    if n == 0:
        return None
    a = _to_program(motions, None, motions.start)
    b = _to_program(motions, None, motions.end)
    lo = np.minimum(a.min(axis=0), b.min(axis=0))
    hi = np.maximum(a.max(axis=0), b.max(axis=0))
    arc = np.flatnonzero(curves.is_arc)
    if arc.size:
        sub = curves.subset(arc)
        # the same curves in program coordinates: C as a point, D, E_a, E_b as vectors
        off = motions.work_offset[arc]
        lin, ea, eb = (_to_program(motions, arc, x + off) for x in (sub.lin, sub.ea, sub.eb))
        prog = Curves(
            _to_program(motions, arc, sub.base),
            lin,
            ea,
            eb,
            sub.r0,
            sub.dr,
            sub.phi0,
            sub.sweep,
            sub.length,
            sub.is_arc,
        )
        rg = family_ranges(
            Family.of(prog, np.eye(3), np.zeros(3)), prog, None, np.zeros(arc.size),
            np.ones(arc.size),
        )
        lo = np.minimum(lo, rg.lo.min(axis=1))
        hi = np.maximum(hi, rg.hi.max(axis=1))
    return Extent(
        min=(float(lo[0]), float(lo[1]), float(lo[2])),
        max=(float(hi[0]), float(hi[1]), float(hi[2])),
    )


def validate_program(
    program: InterpretedProgram,
    machine: MachineDescription,
    *,
    tolerance: float = 0.001,
    trajectory: bool = False,
    initial_position_source: str = "the machine description",
) -> Report:
    """Prove every motion of ``program`` valid on ``machine``, or say where it is not.

    Parameters
    ----------
    program
        The interpreter's output for ``machine`` (interpret with
        :func:`machine_for_request` applied first when the request sets an offset or an
        initial position).
    machine
        The machine; ``joint_limits`` / ``table_origin`` left ``None`` are resolved to the
        useful zone and the centre of its inscribed square (:func:`pkmcheck.zone.resolve_machine`).
    tolerance
        Trajectory tolerance, mm (DESIGN §6), used when ``trajectory`` is true.
    trajectory
        Also compute the joint trajectory (:func:`pkmcheck.trajectory.joint_trajectory`).
    initial_position_source
        Wording of the notice saying where the first motion was assumed to start from.

    Returns
    -------
    Report
        ``ok`` iff no violation of severity ``error``. A failed validation is a result.

    Raises
    ------
    OptionError
        If ``tolerance`` is out of range (:func:`pkmcheck.trajectory.check_tolerance`).
    """
    tolerance = check_tolerance(tolerance)
    resolved = _resolve(machine)
    st = _setup(resolved)
    motions = program.motions
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, resolved.rapid_rate, curves.length)
    # Most motions are proven valid by the fast pass; the full refinement takes the rest.
    fast = _fast_pass(st, curves, motions, feeds)
    rest = np.flatnonzero(~fast.accepted)
    pb = _problem(st, curves.subset(rest), feeds[rest])
    rec, first_q, capped = _pave(pb)
    stretches = _stretches(rec)
    un = _unreachable_of(stretches)
    un = _Records(un.kind, rest[un.motion], un.s0, un.s1)  # global motion indices
    violations = _violations(pb, motions, _trim(stretches), feeds[rest], rest)
    notices = [Notice(line=n.line, message=n.message) for n in program.notices]
    if len(motions):
        x0, y0, z0 = (float(v) for v in motions.start[0])
        notices.append(
            Notice(
                line=int(motions.line[0]),
                message=(
                    f"the first motion is checked from the initial position "
                    f"({x0:g}, {y0:g}, {z0:g}) mm, machine coordinates, from "
                    f"{initial_position_source}"
                ),
            )
        )
    if capped:
        notices.append(
            Notice(
                line=0,
                message="refinement budget exhausted: undecided pieces are reported as violations",
            )
        )
    durations_min = motion_durations(motions, curves, resolved.rapid_rate)
    by_kind: dict[str, int] = {}
    for v in violations:
        by_kind[v.kind] = by_kind.get(v.kind, 0) + 1
    errors = sum(1 for v in violations if v.severity == "error")
    if len(motions):
        everywhere = np.zeros(len(motions), dtype=bool)  # motions wholly unreachable
        everywhere[un.motion[(un.s0 <= 0.0) & (un.s1 >= 1.0)]] = True
        if everywhere.all():
            # no point of the program is reachable: the extremes are those of the legs
            # clipped to their reach (as ever), and the report says so
            lows, highs = _global_extremes(st, curves, feeds, fast, rest, first_q)
            if lows[3] < 1e-40:  # the clip of q at a serial singularity, not a value
                lows[3] = 0.0
            notices.append(
                Notice(
                    line=0,
                    message=(
                        "no point of the program is within the reach of both legs: the "
                        "summary's lambda and joint ranges are those of legs clipped to "
                        "their reach (lambda1 = 0 at the reach limit), not of the mechanism"
                    ),
                )
            )
        else:
            lows, highs = _global_extremes(
                st, curves, feeds, fast, rest, first_q, unreachable=un if un.kind.size else None
            )
        joints = {f"rho{i + 1}": (float(lows[i]), float(highs[i])) for i in range(3)}
        lim = st.limits
        margin = float(np.min(np.concatenate([lows[:3] - lim[:, 0], lim[:, 1] - highs[:3]])))
        lam: tuple[float, float] | None = (float(lows[3]), float(highs[4]))
    else:
        joints, margin, lam = None, None, None
    summary = Summary(
        errors=errors,
        warnings=len(violations) - errors,
        by_kind=by_kind,
        **{"lambda": lam},
        joints=joints,
        margin_mm=margin,
    )
    info = ProgramInfo(
        lines=program.lines,
        motions=len(motions),
        units="inch" if program.units == "inch" else "mm",
        extent=_extent(curves, motions),
        length_mm=float(curves.length.sum()),
        duration_s=float(60.0 * durations_min.sum()),
    )
    traj: TrajectoryData | None = None
    if trajectory:
        traj = to_model(joint_trajectory(motions, resolved, tolerance=tolerance))
    return Report(
        ok=errors == 0,
        machine=resolved,
        program=info,
        summary=summary,
        violations=violations,
        notices=notices,
        trajectory=traj,
    )
