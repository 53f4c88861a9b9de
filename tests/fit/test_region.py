"""The region polygon: zero contour, simplification within its tolerance, area, inside."""

from __future__ import annotations

import numpy as np
import pytest

from pkmcheck.fit.region import SIMPLIFY_MM, inside, polygon_area, region_polygon, simplify_ring


def test_square_area_and_inside() -> None:
    sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [0.0, 3.0], [0.0, 0.0]])
    assert polygon_area(sq) == pytest.approx(6.0)
    assert inside(sq, np.array([1.0, 1.0]))
    assert not inside(sq, np.array([2.5, 1.0]))


def test_simplified_arc_stays_within_the_tolerance() -> None:
    t = np.linspace(0.0, np.pi, 2001)
    arc = 50.0 * np.stack([np.cos(t), np.sin(t)], axis=1)
    kept = simplify_ring(arc, 0.02)
    assert 10 < kept.shape[0] < 200
    # every original point is within the tolerance of the simplified polyline
    a, b = kept[:-1], kept[1:]
    d = b - a
    rel = arc[:, None, :] - a[None, :, :]
    u = np.clip(np.einsum("nkj,kj->nk", rel, d) / np.einsum("kj,kj->k", d, d), 0.0, 1.0)
    dist = np.hypot(*(rel - u[..., None] * d[None]).transpose(2, 0, 1)).min(axis=1)
    assert dist.max() <= 0.02 + 1e-12


def test_disc_field_gives_its_circle() -> None:
    xs = np.linspace(-60.0, 60.0, 241)
    ys = np.linspace(-60.0, 60.0, 241)
    gx, gy = np.meshgrid(xs, ys)
    field = 40.0 - np.hypot(gx - 5.0, gy + 3.0)  # a disc of radius 40 around (5, -3)
    poly, area = region_polygon(field, xs, ys, np.array([5.0, -3.0]))
    assert poly is not None
    assert poly[0].tolist() == poly[-1].tolist()
    assert area == pytest.approx(np.pi * 40.0**2, rel=2e-3)
    r = np.hypot(poly[:, 0] - 5.0, poly[:, 1] + 3.0)
    assert np.all(np.abs(r - 40.0) < 0.05 + SIMPLIFY_MM)
