"""The compiled enclosures (``_enclose.c``): see :func:`pkmcheck.validate.enclose.enclose`,
:func:`pkmcheck.validate.points.point_values` and, for ``fast_block``,
:func:`pkmcheck.validate.fastpass._fast_block`."""

from typing_extensions import Buffer

def enclose(
    fam: Buffer,
    curves: Buffer,
    is_arc: Buffer,
    crit: Buffer,
    m: Buffer | None,
    s0: Buffer,
    s1: Buffer,
    fol: Buffer | None,
    params: Buffer,
    flags: int,
    out: Buffer,
    /,
) -> None: ...
def point_values(
    fam: Buffer,
    curves: Buffer,
    is_arc: Buffer,
    m: Buffer,
    s: Buffer,
    params: Buffer,
    out: Buffer,
    /,
) -> None: ...
def fast_block(
    params: Buffer,
    grid: Buffer,
    start: Buffer,
    end: Buffer,
    is_arc: Buffer,
    length: Buffer,
    feeds: Buffer,
    ok: Buffer,
    qmax: Buffer,
    a0: int,
    a1: int,
    chained: bool,
    accepted: Buffer,
    cell: Buffer,
    seen: Buffer,
    /,
) -> None: ...
