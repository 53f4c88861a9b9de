"""The picture of a sweep: every design's inscribed square side against its λ ratio, the
Pareto front marked and joined (headless matplotlib, as :mod:`pkmcheck.plot`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from pkmcheck.design.sweep import Sweep
from pkmcheck.plot.zone import plain_text

__all__ = ["FRONT_COLOR", "pareto_figure"]

#: The front's colour (the tests find the front's markers by it).
FRONT_COLOR = "#c0392b"
_OTHER = "#7f8c8d"


def pareto_figure(sweep: Sweep) -> Figure:
    """Inscribed square side (mm) against ``max λ_2 / min λ_1`` over it, one marker per
    design with a useful zone; the non-dominated designs in :data:`FRONT_COLOR`, joined
    by the staircase that bounds what the sweep reaches, and named.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(7.5, 5.5), layout="constrained")
    ax = fig.add_subplot()
    zoned = np.array([r.has_zone for r in sweep.results], dtype=bool)
    side = np.array([r.square_side for r in sweep.results])
    ratio = np.array([r.lambda_ratio for r in sweep.results])
    others = zoned & ~sweep.front
    ax.scatter(ratio[others], side[others], s=18, color=_OTHER, label="dominated design")
    on = np.flatnonzero(sweep.front)
    if on.size:
        order = on[np.argsort(ratio[on])]
        ax.step(ratio[order], side[order], where="post", color=FRONT_COLOR, linewidth=1.2)
        ax.scatter(ratio[order], side[order], s=36, color=FRONT_COLOR, zorder=3,
                   label="Pareto front (non-dominated)")
        for i in order:
            ax.annotate(plain_text(sweep.results[i].design.machine.name),
                        (ratio[i], side[i]), textcoords="offset points", xytext=(5, 4),
                        fontsize=8, color=FRONT_COLOR)
    missing = int((~zoned).sum())
    title = f"{len(sweep.results)} designs"
    if missing:
        title += f", {missing} without a useful zone (not drawn)"
    ax.set_title(title)
    ax.set_xlabel("λ ratio over the inscribed square, max λ₂ / min λ₁ (smaller is better)")
    ax.set_ylabel("inscribed square side, mm (larger is better)")
    ax.grid(True, alpha=0.3)
    if zoned.any():
        ax.legend(loc="best", fontsize=8)
    return fig
