"""Arc centres and LinuxCNC's arc checks (``interp_arc.cc``), in mm of the arc plane."""

from __future__ import annotations

import math

from pkmcheck.gcode.rs274 import (
    ARC_REL_TOL,
    ARC_TOL_INCH_AS_MM,
    ARC_TOL_MM,
    RADIUS_TOL_INCH_AS_MM,
    RADIUS_TOL_MM,
    TINY,
)
from pkmcheck.gcode.state import BlockError

__all__ = ["arc_centre_ijk", "arc_centre_r"]


def _fmt(v: float) -> str:
    return f"{v:.4f}"


def arc_centre_ijk(col: int, start: tuple[float, float], centre: tuple[float, float],
                   end: tuple[float, float], names: tuple[str, str], scale: float) -> None:
    """Check a centre-format arc as ``arc_data_ijk`` does; raise :class:`BlockError` if bad.

    ``start``, ``centre``, ``end`` are the plane coordinates (mm), ``names`` the plane's
    axis letters, ``scale`` mm per program unit (messages are in program units).
    """
    sa, sb = start
    ca, cb = centre
    ea, eb = end
    inch = scale != 1.0
    r1 = math.hypot(ca - sa, cb - sb)
    r2 = math.hypot(ca - ea, cb - eb)
    an, bn = names[0].upper(), names[1].upper()

    def where() -> str:
        u = scale
        return (f"start=({an}{_fmt(sa / u)}, {bn}{_fmt(sb / u)}) centre=({an}{_fmt(ca / u)}, "
                f"{bn}{_fmt(cb / u)}) end=({an}{_fmt(ea / u)}, {bn}{_fmt(eb / u)}) "
                f"r1={_fmt(r1 / u)} r2={_fmt(r2 / u)}")

    rtol = RADIUS_TOL_INCH_AS_MM if inch else RADIUS_TOL_MM
    if not (r1 >= rtol and r2 >= rtol):
        raise BlockError(col, f"zero-radius arc: {where()}")
    abs_err = abs(r1 - r2)
    rel_err = abs_err / max(r1, r2)
    tol = ARC_TOL_INCH_AS_MM if inch else ARC_TOL_MM
    # rs274 (LinuxCNC 2.9 interp_arc.cc, arc_data_ijk) rejects a spiral whose end radius
    # is off by more than 100 tolerances, or by more than one tolerance and 0.1 %.
    if abs_err > 100 * tol or (rel_err > ARC_REL_TOL and abs_err > tol) or not (
            math.isfinite(abs_err)):
        raise BlockError(col, f"radius to end of arc differs from radius to start: "
                         f"{where()} abs_err={abs_err / scale:.4g} "
                         f"rel_err={rel_err * 100:.4f}%")


def arc_centre_r(motion: int, col: int, sa: float, sb: float, ea: float, eb: float,
                 radius: float, tolerance: float) -> tuple[float, float]:
    """Centre of an R-format arc, exactly as ``arc_data_r`` computes it.

    ``motion`` is 20 (G2) or 30 (G3); a negative ``radius`` asks for the arc over 180°.
    """
    if ea == sa and eb == sb:
        raise BlockError(col, "R-format arc whose end is its start: a full circle needs the "
                         "I/J/K format")
    abs_radius = abs(radius)
    mid_a = (ea + sa) / 2.0
    mid_b = (eb + sb) / 2.0
    half = math.hypot(mid_a - ea, mid_b - eb)
    if not half - abs_radius <= tolerance:
        raise BlockError(col, f"arc radius R{abs_radius:.4f} too small to reach the end point")
    if abs_radius == 0.0 or half / abs_radius > 1 - TINY:
        half = abs_radius
    if (motion == 20 and radius > 0) or (motion == 30 and radius < 0):
        theta = math.atan2(eb - sb, ea - sa) - math.pi / 2
    else:
        theta = math.atan2(eb - sb, ea - sa) + math.pi / 2
    turn2 = math.asin(half / abs_radius) if abs_radius else 0.0
    offset = abs_radius * math.cos(turn2)
    return mid_a + offset * math.cos(theta), mid_b + offset * math.sin(theta)
