"""The words of a run of plain lines, read from the bytes with a few whole-array passes.

A plain line holds words of the letters :data:`LETTERS` with plain numbers, blanks (also
inside words and numbers, which LinuxCNC drops) and comments LinuxCNC ignores
(:func:`_blank_comments`).

The byte classes come from one ``bytes.translate`` (C speed, no index array); a second
translate of the pairs of adjacent classes gives both where a line breaks the structure
of a plain line (each letter followed by a number, each number after a letter, a sign
only right after its letter, no other character) and where the letters and the ends of
the numbers are. The numbers are read from the 16 bytes ending at each, as two
little-endian 64-bit integers converted eight digits at a time (the SWAR method of
simdjson's ``parse_eight_digits_unrolled``, D. Lemire). The value is the exact integer
mantissa divided by a power of ten: one correctly rounded division, the same double as
``float()`` and LinuxCNC's ``strtod`` give (mantissa below 10**15 < 2**53, power at
most 10**15, both exact).

Where a C compiler was there at install time, ``_wordscan.c`` does all of this in one
pass over the bytes, the byte classes included where the chunk has no comment (reading
the words of the 10⁶-line benchmark program took 0.15 s instead of 0.79 s on one core,
medians of 7), without the GIL, so that the reader threads of a large program run beside
the executing one; the numpy passes (:func:`_read_words_numpy`) are the same rules and
the tests hold the two to the same tables.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.gcode.lexer import ACTIVE_COMMENTS

__all__ = ["ALLOWED", "LETTERS", "NLET", "parse_words"]


def _compiled_scan() -> Callable[..., int] | None:
    """The compiled scan (``_wordscan.c``), built at install time where a C compiler and
    Python's headers are; else None, and the numpy passes read the words."""
    try:
        from pkmcheck.gcode._wordscan import scan
    except ImportError:  # pragma: no cover - depends on the install
        return None
    return scan


#: The compiled scan, or None (the tests set it to None to run the numpy passes).
_compiled = _compiled_scan()

U64Array = npt.NDArray[np.uint64]

# byte classes
SPACE, LF, DIGIT, DOT, PLUS, MINUS, LETTER, BAD = range(8)
#: Word letters the fast path reads, in table column order (see :mod:`pkmcheck.gcode.fast`).
LETTERS = "gxyzijkrfns"
NLET = len(LETTERS)
_N = LETTERS.index("n")
_G = LETTERS.index("g")
#: Every byte a plain line may contain.
ALLOWED = bytes(sorted(set(b" \t\r0123456789.+-") | set(LETTERS.encode())
                       | set(LETTERS.upper().encode())))
#: Widest number read (sign, digits and dot); longer ones are left to the general path.
MAX_WIDTH = 16
#: Most digits in a number (the mantissa stays below 2**53).
MAX_DIGITS = 15


def _class_table() -> bytes:
    table = bytearray([BAD] * 256)
    # (a vertical tab or a form feed is a bad character: a line that ends with one goes
    # to the general path, which strips it as LinuxCNC does)
    for c in b" \t\r":
        table[c] = SPACE
    table[ord("\n")] = LF
    for c in b"0123456789":
        table[c] = DIGIT
    table[ord(".")] = DOT
    table[ord("+")] = PLUS
    table[ord("-")] = MINUS
    for ch in LETTERS:
        table[ord(ch)] = table[ord(ch.upper())] = LETTER
    return bytes(table)


#: Flags of :data:`_PAIR`.
_EVENT, _BROKEN = 1, 2


def _pair_table() -> bytes:
    """For the pair code ``8 * class(byte k) + class(byte k + 1)``: EVENT if byte k is a
    letter or the last character of a number (in a plain line they alternate: letter,
    number's end, letter...), BROKEN if byte k + 1 breaks the structure of a plain line."""
    table = bytearray(256)
    numeric = (DIGIT, DOT, PLUS, MINUS)
    for p in range(8):
        for n in range(8):
            broken = (
                n == BAD or p == BAD
                or (p == LETTER and n not in numeric)  # a letter without a number
                or (n in (PLUS, MINUS) and p != LETTER)  # a sign only opens a number
                or (n in (DIGIT, DOT) and p in (SPACE, LF))  # a number without a letter
                or (p in (PLUS, MINUS) and n not in (DIGIT, DOT))  # a sign alone
            )
            event = p == LETTER or (p in numeric and n not in numeric)
            table[8 * p + n] = _EVENT * event | _BROKEN * broken
    return bytes(table)


_CLASS = _class_table()
_PAIR = _pair_table()
_LETTER_INDEX = np.full(256, NLET, dtype=np.intp)
for _k, _ch in enumerate(LETTERS):
    _LETTER_INDEX[ord(_ch)] = _LETTER_INDEX[ord(_ch.upper())] = _k
_LETTER_BYTES = _LETTER_INDEX.astype(np.uint8).tobytes()
#: Left padding of a chunk, so that every 16-byte window lies inside it (LF: an empty line).
_PAD = b"\n" * MAX_WIDTH


def _window_masks() -> tuple[U64Array, U64Array]:
    """For a number of ``w`` characters ending a 16-byte window read as two little-endian
    64-bit words: KEEP[w], the bits of its characters, and FILL[w], '0' everywhere else."""
    full = (1 << 64) - 1

    def top(k: int) -> int:  # the top k bytes of a word (its last k characters)
        return 0 if k == 0 else (full << (8 * (8 - k))) & full

    keep = np.array([(top(min(max(w - 8, 0), 8)), top(min(w, 8))) for w in range(MAX_WIDTH + 1)],
                    dtype=np.uint64)
    return keep, np.uint64(0x3030303030303030) & ~keep


_KEEP2, _FILL2 = _window_masks()
#: by the number of 8-byte halves read: 2 (both), or 1 (the last: numbers of at most 8)
_KEEP = {2: _KEEP2, 1: np.ascontiguousarray(_KEEP2[:9, 1:])}
_FILL = {2: _FILL2, 1: np.ascontiguousarray(_FILL2[:9, 1:])}
_NO_DOT = MAX_WIDTH + 1
_P10 = np.array([10**k for k in range(_NO_DOT + 2)], dtype=np.uint64)
_F10S = np.array([10.0**k for k in range(MAX_WIDTH + 2)]
                 + [-(10.0**k) for k in range(MAX_WIDTH + 2)])
_ONES = 0x0101010101010101


def _eight_digits(x: U64Array) -> U64Array:
    """Eight digit values (one per byte, the first character in the lowest byte) as an
    integer: three multiply-and-shift steps (wrapping uint64 arithmetic is intended)."""
    x = (x * np.uint64(2561)) >> np.uint64(8)
    x &= np.uint64(0x00FF00FF00FF00FF)
    x *= np.uint64(6553601)
    x >>= np.uint64(16)
    x &= np.uint64(0x0000FFFF0000FFFF)
    x *= np.uint64(42949672960001)
    x >>= np.uint64(32)
    return x


def _numbers(buf: bytes, lp: IntArray, ends: IntArray
             ) -> tuple[FloatArray, BoolArray, BoolArray]:
    """Values of the numbers after the letters at ``lp`` (ending before ``ends``), which
    are not plain numbers (more than one dot, no digit, too many digits), and which are
    not plain integers (a dot or a sign)."""
    length = ends - lp - 1
    width = np.minimum(length, MAX_WIDTH)
    # (n, halves): the 8 or 16 bytes ending at each number (8 when every number of the
    # chunk fits, as most CAM output does: half the work), the bytes left of the number
    # replaced by '0' (a leading zero)
    halves = 1 if int(width.max()) <= 8 else 2
    size = 8 * halves
    windows = np.ndarray(shape=(len(buf) - size + 1,), dtype=f"V{size}", buffer=buf,
                         strides=(1,))
    x = windows[ends - size].view("<u8").reshape(-1, halves)
    # (np.take: a table lookup, much cheaper than fancy indexing of a 2-D table)
    x &= np.take(_KEEP[halves], width, axis=0)
    x |= np.take(_FILL[halves], width, axis=0)
    # dots: bytes equal to '.' (the zero-byte test is exact here: no byte of a number
    # xor '.' is 0x01, the only value that could borrow into a false hit)
    t = x ^ np.uint64(0x2E2E2E2E2E2E2E2E)
    z = t - np.uint64(_ONES)
    z &= ~t
    z &= np.uint64(0x8080808080808080)
    del t
    # dots per number: the flags' byte sum (flag >> 7 is 1 per dot byte; multiplying by
    # 0x0101...01 adds all bytes into the top one; numpy < 2 has no bitwise_count)
    count = z >> np.uint64(7)
    count *= np.uint64(_ONES)
    count >>= np.uint64(56)
    ndots = (count[:, 0] + count[:, 1] if halves == 2 else count[:, 0]).astype(np.int64)
    dotted = ndots > 0
    # characters right of the dot: the dot's flag is bit 8k + 7 of its half (byte k), so
    # zh + zl / 2**64 = 2**(8k + 7 - 64 [lo]) and frexp's exponent e gives 8 - e / 8
    where = z[:, -1].astype(np.float64)
    if halves == 2:
        where += z[:, 0].astype(np.float64) * 2.0**-64
    exponent = np.frexp(where)[1]
    frac = np.where(dotted, 8 - (exponent >> 3), _NO_DOT).astype(np.intp)
    del where, exponent, z
    # digit values: '0'-'9' have bit 4 set, '.', '+' and '-' do not
    flag = x >> np.uint64(4)
    flag &= np.uint64(_ONES)
    flag *= np.uint64(0xFF)
    flag &= x
    flag &= np.uint64(0x0F0F0F0F0F0F0F0F)
    digits = _eight_digits(flag)
    slots = digits[:, 0]
    if halves == 2:
        slots = slots * np.uint64(10**8)
        slots += digits[:, 1]
    del digits, flag, x
    # the dot's slot weighs like a digit: with slots = left * 10**(frac+1) + right, the
    # mantissa is left * 10**frac + right = slots - 9 * left * 10**frac (without a dot,
    # left = 0: slots < 10**16 <= 10**(NO_DOT+1))
    left = slots // np.take(_P10, frac + 1)
    left *= np.take(_P10, frac) * np.uint64(9)
    slots -= left
    frac[~dotted] = 0
    first = np.frombuffer(buf, dtype=np.uint8)[lp + 1]
    negative = first == 45
    # dividing by -10**frac negates exactly: one pass for the sign
    value = slots.astype(np.float64)
    frac += (MAX_WIDTH + 2) * negative
    value /= np.take(_F10S, frac)
    nsigns = negative | (first == 43)
    ndigits = length - ndots - nsigns
    bad = (length > MAX_WIDTH) | (ndots > 1) | (ndigits < 1) | (ndigits > MAX_DIGITS)
    return value, bad, dotted | nsigns


#: The comment keywords LinuxCNC acts on that a comma does not follow (``LOGCLOSE``): a
#: comma inside a comment already sends it to the general path.
_ACTIVE_WITHOUT_COMMA = tuple(k.encode() for k in ACTIVE_COMMENTS if not k.endswith(","))


def _blank_comments(buf: bytes, cls: npt.NDArray[np.uint8]) -> tuple[npt.NDArray[np.uint8], int]:
    """The byte classes with the bytes of plain comments made spaces, and the offset of
    the first byte that ends the plain lines (-1: none).

    A plain comment is ``(...)`` closed on its line, with no ``(`` inside (LinuxCNC's
    ``close_and_downcase`` refuses a nested or unclosed one) and nothing LinuxCNC could
    act on (:data:`~pkmcheck.gcode.lexer.ACTIVE_COMMENTS`): no comma (``MSG,``,
    ``DEBUG,``...) and no keyword without one (``LOGCLOSE``), in any case. Such a comment
    is ignored by LinuxCNC and by the general path alike, so its bytes are blanks here (a
    number it follows ends at its ``(``); any other comment, and a ``)`` outside one, ends
    the plain lines: the general path reads them.
    """
    raw = np.frombuffer(buf, dtype=np.uint8)
    opens = raw == 40
    closes = raw == 41
    depth = np.cumsum(opens.astype(np.int8) - closes, dtype=np.int32)  # after each byte
    inside = (depth == 1) | closes  # the '(' (depth 1 after it), the text, the ')'
    bad = (depth < 0) | (depth > 1) | ((raw == 10) & (depth != 0)) | (inside & (raw == 44))
    breaks = [int(np.argmax(bad))] if bad.any() else []
    low = buf.lower()
    breaks += [k for k in (low.find(key) for key in _ACTIVE_WITHOUT_COMMA) if k >= 0]
    out = cls.copy()
    out[inside] = SPACE
    return out, min(breaks, default=-1)


def parse_words(data: bytes, b0: int, b1: int, line_starts: IntArray
                ) -> tuple[FloatArray, BoolArray]:
    """Words of the lines of ``data[b0:b1]`` (LF-terminated lines starting at
    ``line_starts``, absolute offsets, ``(nl,)``).

    Returns the values ``(nl, NLET)`` (NaN = absent) and which lines are not plain (to
    be left to the general interpreter). The table is only meaningful up to the first
    line that breaks the structure: that line and all after it are marked not plain.
    """
    nl = int(line_starts.shape[0])
    buf = b"".join((_PAD, memoryview(data)[b0:b1], b"\n"))
    starts = line_starts - (b0 - len(_PAD))
    table, bad, cut_line = _read_words(buf, starts, nl)
    if cut_line < nl:
        # LinuxCNC drops blanks and tabs outside comments before it reads a line
        # ("X 1 . 5" is X1.5, "X1 2" is X12): where the structure breaks on a line that
        # holds one, the chunk is read again without them (the lines before read the
        # same; comments, blanked, are still found)
        a = int(starts[cut_line])
        text = buf[a : buf.find(b"\n", a)]
        if b" " in text or b"\t" in text:
            tight = buf.translate(None, b" \t")
            ends = np.flatnonzero(np.frombuffer(tight, dtype=np.uint8) == 10)[len(_PAD):]
            tight_starts = np.empty(nl, dtype=np.int64)
            tight_starts[0] = len(_PAD)
            np.add(ends[:-1], 1, out=tight_starts[1:])
            table2, bad2, cut2 = _read_words(tight, tight_starts, nl)
            if cut2 > cut_line:
                return table2, bad2
    return table, bad


def _has_comment(buf: bytes) -> bool:
    """Whether ``buf`` holds a ``(`` or a ``)`` (two C-level searches)."""
    return buf.find(b"(") >= 0 or buf.find(b")") >= 0


def _classes(buf: bytes) -> tuple[npt.NDArray[np.uint8], int]:
    """The byte classes of ``buf`` with its plain comments blanked, and the offset of the
    first byte a comment breaks the plain lines at (-1: none; :func:`_blank_comments`)."""
    cls = np.frombuffer(buf.translate(_CLASS), dtype=np.uint8)
    if _has_comment(buf):
        return _blank_comments(buf, cls)
    return cls, -1


def _read_words(buf: bytes, starts: IntArray, nl: int) -> tuple[FloatArray, BoolArray, int]:
    """:func:`parse_words` of the ``nl`` lines of ``buf`` (padded) starting at ``starts``,
    with the first line that breaks the structure: the compiled scan if it was built,
    else :func:`_read_words_numpy`."""
    if _compiled is None:
        return _read_words_numpy(buf, starts, nl)
    cls: npt.NDArray[np.uint8] | None = None
    comment_break = -1
    if _has_comment(buf):
        cls, comment_break = _blank_comments(
            buf, np.frombuffer(buf.translate(_CLASS), dtype=np.uint8))
    # (without comments the scan takes each byte's class from the table as it goes: no
    # translated copy of the chunk; with the pairs read once, in one loop, 0.15 s instead
    # of 0.23 s for the 10⁶-line program's words)
    columns = np.full((NLET, nl + 1), np.nan)
    bad_line = np.zeros(nl + 1, dtype=bool)
    cut_line = _compiled(buf, cls, _CLASS, _PAIR, _LETTER_BYTES,
                         np.ascontiguousarray(starts, dtype=np.int64), columns, bad_line,
                         comment_break, _N, _G)
    return columns[:, :nl].T, bad_line[:nl], cut_line


def _read_words_numpy(buf: bytes, starts: IntArray, nl: int
                      ) -> tuple[FloatArray, BoolArray, int]:
    """:func:`_read_words` in whole-array numpy passes (no compiled scan)."""
    cls, comment_break = _classes(buf)
    pair = cls[:-1] * np.uint8(8)
    pair += cls[1:]
    flags = pair.tobytes().translate(_PAIR)
    del pair
    # pair k is (byte k, byte k + 1): a break at k belongs to byte k + 1's line
    hits = [k for k in (flags.find(_BROKEN), flags.find(_BROKEN | _EVENT), comment_break - 1)
            if k >= 0]
    broken = min(hits, default=-1)
    cut_line = nl if broken < 0 else int(np.searchsorted(starts, broken + 1, "right")) - 1
    cut = len(buf) if cut_line >= nl else int(starts[cut_line])
    bad_line = np.zeros(nl + 1, dtype=bool)
    bad_line[cut_line:] = True
    # stored a letter per row: the (nl, NLET) table returned is its transpose, whose
    # columns (one letter for every line, what the caller reads) are contiguous
    columns = np.full((NLET, nl + 1), np.nan)
    table = columns[:, :nl].T
    # the pairs inside the lines before the cut (the last one, k = cut - 1, is an LF's and
    # has no event but may carry the next line's break) are EVENT or nothing: 0 or 1,
    # read as booleans (numpy's fastest nonzero)
    events = np.flatnonzero(np.frombuffer(flags, dtype=np.bool_, count=cut - 1))
    lp = events[0::2]
    ends = events[1::2] + 1
    if lp.shape[0] != ends.shape[0]:  # pragma: no cover - the structure check rules it out
        bad_line[:] = True
        return table, bad_line[:nl], 0
    if lp.shape[0] == 0:
        return table, bad_line[:nl], cut_line
    value, bad_tok, not_integer = _numbers(buf, lp, ends)
    per_line = np.diff(np.searchsorted(lp, starts[:cut_line]), append=lp.shape[0])
    line = np.repeat(np.arange(cut_line), per_line)
    let = np.take(_LETTER_INDEX, np.frombuffer(buf, np.uint8)[lp])
    bad_line[line[bad_tok]] = True
    key = let * (nl + 1) + line
    counts = np.bincount(key, minlength=(nl + 1) * NLET)
    bad_line[np.flatnonzero(counts > 1) % (nl + 1)] = True
    # N only as the first word of its line, and a plain integer
    is_n = np.flatnonzero(let == _N)
    if is_n.shape[0]:
        first_word = (is_n == 0) | (line[np.maximum(is_n - 1, 0)] != line[is_n])
        bad_n = ~first_word | not_integer[is_n]
        bad_line[line[is_n[bad_n]]] = True
    columns.reshape(-1)[key] = value
    gv = columns[_G, :nl]
    bad_g = ~np.isnan(gv) & ~np.isin(gv, (0.0, 1.0, 2.0, 3.0))
    return table, bad_line[:nl] | bad_g, cut_line
