"""Split a program into lines and one line into words, as LinuxCNC's reader does.

The rules follow ``src/emc/rs274ngc/interp_read.cc`` (``read_text``,
``close_and_downcase``, ``read_real_number``): outside comments, spaces and tabs are
ignored anywhere (``X 1 0`` is ``X10``) and letters are case-insensitive; ``( ... )`` is a
comment that may not nest or stay open, ``;`` comments out the rest of the line; ``N``
may only open a block; a number is ``[+-]...digits[.digits]`` (a run of signs is read
as unary operators, as LinuxCNC 2.9 does: ``X--1`` is ``X1``). A line that uses the
language (``#`` parameters, ``[ ]`` expressions, functions, O-words) is marked
:attr:`Block.language` and read by :mod:`pkmcheck.gcode.expr` instead.

Line ends: a buffer that holds an LF anywhere is split at LF and every CR is blank
space (CRLF, and CR CR LF as PyCAM writes it, give the same lines as an editor in DOS
mode and as rs274); a buffer with CRs and no LF at all (classic Mac) is split at CR.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pkmcheck.errors import Diagnostic
from pkmcheck.gcode.rs274 import LINE_BLANKS, LINE_TRAILING

__all__ = [
    "ACTIVE_COMMENTS",
    "TOO_LARGE",
    "Block",
    "Word",
    "comment_close",
    "decode_source",
    "lex_line",
    "read_text",
    "split_lines",
]

_SPACE = frozenset(LINE_BLANKS)
_DIGITS = frozenset("0123456789")
#: Letters that start a word in LinuxCNC's reader (``read_items`` dispatch table), with
#: the polar coordinates ``@`` (radius) and ``^`` (angle).
_WORD_LETTERS = frozenset("abcdefghijklmnpqrstuvwxyz@^")
#: Unary functions of expressions (a word value may be one: ``Xsin[30]``).
_FUNCTIONS = ("abs", "acos", "asin", "atan", "cos", "exists", "exp", "fix", "fup", "ln",
              "round", "sin", "sqrt", "tan")
#: Comment keywords LinuxCNC acts on (``convert_comment``); pkmcheck reports them.
ACTIVE_COMMENTS = ("msg,", "debug,", "print,", "log,", "logopen,", "logappend,", "logclose")


def comment_close(text: str, i: int) -> int | tuple[int, str]:
    """The index of the ``)`` closing the comment opened by ``text[i] == "("``, or the
    problem ``(column, message)``: not closed on the line, or a ``(`` nested inside
    (LinuxCNC's ``close_and_downcase`` rejects both)."""
    close = text.find(")", i + 1)
    nested = text.find("(", i + 1)
    if close < 0:
        return (i + 1, "comment opened here is not closed on this line")
    if 0 <= nested < close:
        return (nested + 1, "nested comment: '(' inside a comment")
    return close


@dataclass(frozen=True, slots=True)
class Word:
    """One word: a letter and its number, with the 1-based column of the letter."""

    letter: str
    value: float
    column: int
    text: str


@dataclass(slots=True)
class Block:
    """The words and comments of one line (a block, in RS274/NGC's words)."""

    line: int
    words: list[Word] = field(default_factory=list)
    comments: list[tuple[int, str]] = field(default_factory=list)
    block_delete: bool = False
    percent: bool = False
    empty: bool = True
    #: the line uses the language (parameters, expressions, O-words): read it with
    #: :func:`pkmcheck.gcode.expr.read_language_line`
    language: bool = False


def decode_source(source: str | bytes) -> str:
    """Text of a program given as ``str`` or ``bytes``.

    Bytes are read as UTF-8; bytes that are not UTF-8 are kept as lone surrogates so
    that every line keeps its columns and the offending character is reported where it
    stands (LinuxCNC reads bytes and rejects anything outside a comment that is not
    G-code).
    """
    if isinstance(source, bytes):
        return source.decode("utf-8", errors="surrogateescape")
    return source


def split_lines(text: str) -> list[str]:
    """Split ``text`` into lines with the line-end rule of this module (no terminators)."""
    if "\n" in text:
        lines = text.split("\n")
    elif "\r" in text:
        lines = text.split("\r")
    else:
        lines = [text]
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def _number(text: str, start: int) -> tuple[float | None, int, str]:
    """Read ``[+-]digits[.digits]`` with embedded blanks from ``start``.

    Returns the value (``None`` if there is no number), the index after it and the
    characters read, blanks removed.
    """
    i = start
    n = len(text)
    chars: list[str] = []
    negative = False
    signs = 0
    # LinuxCNC 2.9 reads signs as unary operators: any run of them, blanks between
    while i < n and (text[i] in _SPACE or text[i] in "+-"):
        if text[i] == "-":
            negative = not negative
        if text[i] in "+-":
            signs += 1
        i += 1
    if negative:
        chars.append("-")
    elif signs:
        chars.append("+")
    digits = 0
    dots = 0
    while i < n:
        c = text[i]
        if c in _DIGITS:
            digits += 1
            chars.append(c)
        elif c == "." and dots == 0:
            dots = 1
            chars.append(c)
        elif c not in _SPACE:
            break
        i += 1
    if digits == 0:
        return None, i, "".join(chars)
    s = "".join(chars)
    return float(s), i, s


#: Message for a number that does not fit a finite double.
TOO_LARGE = "number too large: it does not fit a double (at most about 1.8e308)"


def read_text(text: str) -> tuple[str, int]:
    """A line as LinuxCNC's ``read_text`` leaves it for reading, and the column (1-based)
    where a NUL byte cut it (0: none).

    The line is a C string: it ends at a NUL byte (measured with rs274: ``G0 X1<NUL>Y2``
    moves to X1, and a comment open there is unclosed); C's ``isspace`` is stripped from
    its end (a vertical tab or a form feed is a bad character anywhere else).
    """
    nul = text.find("\x00")
    if nul >= 0:
        text = text[:nul]
    return text.rstrip(LINE_TRAILING), nul + 1


def lex_line(text: str, line: int, diagnostics: list[Diagnostic]) -> Block | None:
    """Words and comments of one line; ``None`` (with diagnostics added) if unreadable.

    Parameters
    ----------
    text
        The line as :func:`read_text` leaves it.
    line
        Its 1-based number, for diagnostics.
    diagnostics
        Problems are appended here (one per line at most: like LinuxCNC, reading a
        line stops at its first problem).
    """
    block = Block(line)
    n = len(text)
    i = 0
    while i < n and text[i] in _SPACE:
        i += 1
    if i < n and text[i] == "/":
        block.block_delete = True
        i += 1
    stripped = text.strip(" \t\r\v\f")
    if stripped == "%":
        block.percent = True
        return block

    def fail(col: int, message: str) -> None:
        diagnostics.append(Diagnostic(line, col, message))

    first_word = True
    while i < n:
        c = text[i]
        if c in _SPACE:
            i += 1
            continue
        if c == "(":
            close = comment_close(text, i)
            if isinstance(close, tuple):
                fail(*close)
                return None
            block.comments.append((i + 1, text[i + 1 : close]))
            i = close + 1
            continue
        if c == ";":
            block.comments.append((i + 1, text[i + 1 :]))
            break
        # LinuxCNC reads ASCII only: no Unicode case folding (KELVIN SIGN is not K)
        low = c.lower() if c.isascii() else c
        col = i + 1
        if low == "o" or c in "#[":
            block.language = True
            return block
        if low not in _WORD_LETTERS:
            if c.isprintable() and not c.isascii() and not ("\udc80" <= c <= "\udcff"):
                fail(col, f"bad character U+{ord(c):04X} {c!r}: G-code is ASCII outside "
                     "comments")
            elif c.isprintable() and not ("\udc80" <= c <= "\udcff"):
                fail(col, f"bad character {c!r}: not a G-code word letter")
            elif c < " " or c == "\x7f":
                fail(col, f"bad character (code {ord(c)}): a control character, which "
                     "LinuxCNC refuses outside comments (a vertical tab or a form feed "
                     "only ends a line)")
            else:
                fail(col, f"bad character (code {ord(c) & 0xFF if c >= chr(0xDC80) else ord(c)}"
                     "): G-code is ASCII outside comments")
            return None
        if low == "n" and not first_word:
            fail(col, "N word (line number) must be the first word of a block")
            return None
        j = i + 1
        while j < n and text[j] in _SPACE:
            j += 1
        if j < n and text[j] in "#[":
            block.language = True
            return block
        value, end, raw = _number(text, i + 1)
        if value is None and end < n and (text[end] in "#[" or text[end:end + 6].lower(
                ).startswith(_FUNCTIONS)):
            # X#1, X[1+2], X-#1, Xsin[30]: values of the language
            block.language = True
            return block
        if value is None:
            fail(col, f"{c.upper()} word without a number")
            return None
        if end < n and text[end] == ".":
            fail(end + 1, f"number after {c.upper()} has two decimal points")
            return None
        if not math.isfinite(value):
            fail(col, f"{c.upper()} word: {TOO_LARGE}")
            return None
        block.words.append(Word(low, value, col, raw))
        first_word = False
        i = end
    block.empty = not block.words
    return block


def active_comment(comment: str) -> str | None:
    """The keyword if ``comment`` is one LinuxCNC acts on (``MSG,``, ``DEBUG,``...)."""
    low = comment.lstrip(" \t").lower()
    for key in ACTIVE_COMMENTS:
        if low.startswith(key):
            return key.rstrip(",").upper()
    return None
