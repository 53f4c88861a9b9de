"""The compiled enclosures (``_enclose.c``): see :func:`pkmcheck.validate.enclose.enclose`
and :func:`pkmcheck.validate.enclose.point_values`."""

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
