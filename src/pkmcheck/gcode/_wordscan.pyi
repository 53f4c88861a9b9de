"""The compiled word scan (``_wordscan.c``): see :func:`pkmcheck.gcode.words._read_words`."""

from typing_extensions import Buffer

def scan(
    buf: Buffer,
    classes: Buffer,
    pairs: Buffer,
    letters: Buffer,
    starts: Buffer,
    columns: Buffer,
    bad_line: Buffer,
    comment_break: int,
    n_index: int,
    g_index: int,
    /,
) -> int: ...
