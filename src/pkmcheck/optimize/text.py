"""The program's text with new F values: every other byte kept (docs/optimize.md).

Lines are numbered as the interpreter numbers them (:func:`pkmcheck.gcode.lexer.split_lines`'s
rule: split at LF, or at CR in a file without LF). On a line that has an F word, only
its number is replaced (``F1200`` → ``F850``, the letter's case kept); on a line that has
none, `` F<value>`` goes right after its last word, before any comment and the line's
end. Values are plain decimals (no exponent, no expression), which LinuxCNC and the
grbl family read alike.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray
from pkmcheck.errors import Diagnostic, GcodeError

if TYPE_CHECKING:
    from pkmcheck.gcode.lexer import Block
    from pkmcheck.optimize.lines import FeedWords

__all__ = ["f_lines", "format_feed", "rewrite", "source_lines"]


def source_lines(text: str) -> tuple[list[str], str]:
    """The lines of ``text`` as the interpreter numbers them, and the separator to join
    them back with (each keeps any CR it had, and the last an empty string after a final
    line end, so that joining gives ``text`` back)."""
    sep = "\n" if "\n" in text or "\r" not in text else "\r"
    return text.split(sep), sep


def f_lines(text: str, n_lines: int) -> BoolArray:
    """``(n_lines + 1,)``: whether each line (1-based) holds an ``F`` or ``f`` outside
    comments. Whole-buffer: the lines with the letter, and those with a comment or the
    language, are found at once; only lines with both are read by the lexer."""
    from pkmcheck.gcode.lexer import lex_line, read_text

    lines, sep = source_lines(text)
    raw = np.frombuffer(text.encode("utf-16-le", errors="surrogatepass"), dtype=np.uint16)
    starts = np.concatenate([[0], np.flatnonzero(raw == ord(sep)) + 1])

    def holding(chars: str) -> BoolArray:
        at = np.flatnonzero(np.isin(raw, [ord(c) for c in chars]))
        out = np.zeros(n_lines + 2, dtype=bool)
        out[np.minimum(np.searchsorted(starts, at, side="right"), n_lines + 1)] = True
        return out[:n_lines + 1]

    out = holding("Ff")
    out[0] = False
    unsure = out & holding("".join(_NOT_PLAIN))
    for number in np.flatnonzero(unsure).tolist():  # an f and a comment or expression
        code = read_text(lines[number - 1])[0]
        block = lex_line(code, number, [])
        if block is not None and block.language:
            # the lexer stops at the language: an f outside comments (F#1, F[...], a
            # function's name too: taken as an F word, which only keeps an F word more)
            out[number] = "f" in _COMMENTS.sub("", code).lower()
        else:
            out[number] = block is not None and any(w.letter == "f" for w in block.words)
    return out


#: Comments, as LinuxCNC reads them (``( ... )`` on the line, ``;`` to its end).
_COMMENTS = re.compile(r"\([^)]*\)|;.*")


#: Characters that open a comment or the language (parameters, expressions, O-words):
#: a line without any reads as plain words, no lexer needed to place an F word.
_NOT_PLAIN = frozenset("(;#[oO")


def _plain(code: str) -> bool:
    """Whether a line holds plain words only (no comment, parameter, expression or
    O-word), so that any ``f`` in it is an F word and its words end where it ends."""
    return _NOT_PLAIN.isdisjoint(code)


def format_feed(value: float) -> str:
    """A feed as a plain decimal: ten significant digits at most, no exponent, no
    trailing zeros (``1060.0000000000002`` → ``1060``, ``0.0005`` → ``0.0005``)."""
    return np.format_float_positional(float(f"{value:.10g}"), trim="-")


def _edit(text: str, block: Block, value: str) -> str:
    """One line with its F number replaced, or `` F<value>`` after its last word."""
    from pkmcheck.gcode.lexer import _number

    words = [w for w in block.words if w.letter == "f"]
    if words:
        start = words[0].column  # the number starts after the letter and any blanks
        end = _number(text, start)[1]
        while start < end and text[start] in " \t":
            start += 1
        # the number's own blanks stay out of it: keep what trails it
        while end > start and text[end - 1] in " \t":
            end -= 1
        return text[:start] + value + text[end:]
    last = block.words[-1]
    end = _number(text, last.column)[1]
    while end > last.column and text[end - 1] in " \t":
        end -= 1
    return text[:end] + " F" + value + text[end:]


#: A plain F word: the letter (not the end of a function's name), blanks, a number.
_PLAIN_F = re.compile(r"(?<![A-Za-z])[Ff][ \t]*([+-]?(?:\d+\.?\d*|\.\d+))(?![\d.#\[])")


def _edit_language(code: str, value: str) -> str | None:
    """A line that uses the language (``X[#1 + 2]``) with its plain F number replaced,
    or `` F<value>`` after its last character outside comments when it has no F; ``None``
    when its F is computed (``F#1``, ``F[...]``)."""
    masked = _COMMENTS.sub(lambda m: " " * len(m.group()), code)
    found = list(_PLAIN_F.finditer(masked))
    letters = sum(1 for c in masked if c in "Ff")
    if len(found) == 1 and letters == 1:
        a, b = found[0].span(1)
        return code[:a] + value + code[b:]
    if letters == 0:
        end = len(masked.rstrip())
        return code[:end] + " F" + value + code[end:]
    return None


def rewrite(source: str, words: FeedWords, name: str) -> str:
    """``source`` with the F values of ``words`` written on their lines.

    Raises
    ------
    GcodeError
        At a line to change that computes with parameters or expressions (its feed may
        come from them; only plain lines are rewritten).
    """
    from pkmcheck.gcode.lexer import lex_line, read_text

    lines, sep = source_lines(source)
    problems: list[Diagnostic] = []
    for number, value in zip(words.line.tolist(), words.value.tolist(), strict=True):
        text = lines[number - 1]
        code, _ = read_text(text)
        if _plain(code) and "f" not in code.lower() and code.strip():
            # the common case, plain words without F: the F word goes at the end
            lines[number - 1] = code + " F" + format_feed(value) + text[len(code):]
            continue
        block = lex_line(code, number, [])
        if block is not None and block.language:
            edited = _edit_language(code, format_feed(value))
            if edited is not None:
                lines[number - 1] = edited + text[len(code):]
                continue
        if block is None or block.language or not block.words:
            column = len(code) - len(code.lstrip()) + 1
            problems.append(Diagnostic(
                number, column, "this line's feed must change, but its F is computed "
                "from parameters or expressions: only a plain F number is rewritten "
                f"(give it a plain F{format_feed(value)})", name))
            continue
        lines[number - 1] = _edit(code, block, format_feed(value)) + text[len(code):]
    if problems:
        raise GcodeError(problems)
    return sep.join(lines)
