"""Read one line of the RS274/NGC language: words with expressions, parameter settings, O-words.

The rules are LinuxCNC's (``interp_read.cc``): outside comments blanks are dropped and
letters lower-cased first (``close_and_downcase``), so ``#<My Var>`` is ``#<myvar>``;
a value is a number, ``#`` parameter, ``[ ]`` expression, unary function or a signed
value; binary operators have six levels of precedence (``precedence`` in
``interp_internal.cc``): ``**`` above ``* / MOD`` above ``+ -`` above ``EQ NE GT GE LT LE``
above ``AND OR XOR``, all left-associative; angles are degrees.

Expressions are compiled once per line into Python functions of the parameter store
(generated from the parse tree: only numbers, parameter names and operator helpers
reach the generated code), so a loop body costs a call per word, not a parse.

Why generated source rather than a tree of closures: measured faster, and safe.

- Faster: a word's value is one call with its arithmetic inline, where closures cost a
  call per operator, parameter and finiteness check (about 14 calls instead of 5 for
  ``G1 X[#2 + #<i> * #<step>] Y#3 F1200``). A closure version of this reader, with
  constants folded and ``+ - *`` specialised for a constant side, ran
  ``benchmarks/bench_language.py --lines 200000`` in 0.465-0.481 s of CPU against
  0.417-0.451 s for this one (four alternated runs each, same tree otherwise): 8-12 %
  slower on the general path's hot loop.
- Safe: nothing of the program's text reaches the generated code but through ``repr``
  (numbers as ``repr(float)``, parameter names as ``repr(str)`` string literals), the
  rest being the reader's own operator and helper names and integer columns; the code is
  evaluated with the helpers as its only globals. A nesting that Python's parser refuses
  is a positioned error of the line (:class:`_TooDeepError`), never a traceback.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from pkmcheck.gcode.lexer import comment_close
from pkmcheck.gcode.rs274 import LINE_BLANKS
from pkmcheck.gcode.state import BlockError

__all__ = [
    "COMMENT",
    "LangLine",
    "OWord",
    "Store",
    "Value",
    "read_language_line",
]

#: Marks a comment in the cleaned line (comments are items, as in LinuxCNC).
COMMENT = "\x01"
_BLANK = frozenset(LINE_BLANKS)
_DIGITS = frozenset("0123456789")
_WORD_LETTERS = frozenset("abcdefghijklmnpqrstuvwxyz@^")
#: LinuxCNC's TOLERANCE_EQUAL (interp_internal.hh): EQ, NE, LE, GE compare within it.
TOLERANCE_EQUAL = 1e-6
#: Binary operators by name, with their precedence.
_BINARY = {"**": 6, "*": 5, "/": 5, "mod": 5, "+": 4, "-": 4, "eq": 3, "ne": 3, "gt": 3,
           "ge": 3, "lt": 3, "le": 3, "and": 2, "or": 2, "xor": 2}
_UNARY = ("abs", "acos", "asin", "atan", "cos", "exists", "exp", "fix", "fup", "ln", "round",
          "sin", "sqrt", "tan")
#: O-word keywords in the order LinuxCNC's read_o tries them (prefixes matter).
_O_KEYWORDS = ("sub", "endsub", "call", "do", "while", "repeat", "if", "elseif", "else",
               "endif", "break", "continue", "endwhile", "endrepeat", "return")


class Store(Protocol):
    """What compiled expressions read: the parameter store."""

    def num(self, index: float, col: int) -> float: ...
    def named(self, name: str, col: int) -> float: ...
    def exists(self, name: str) -> float: ...


#: A compiled value: a constant, or a function of the store.
Value = float | Callable[[Store], float]


@dataclass(slots=True)
class OWord:
    """An O-word line: label (``"100"`` or ``"name"``), keyword, its values."""

    label: str
    keyword: str
    column: int
    args: list[Value] = field(default_factory=list)
    arg_columns: list[int] = field(default_factory=list)
    label_value: Value | None = None  # a computed numeric label (o#1 ...), else None
    #: subroutine labels are global, loop and condition labels are per subroutine
    global_label: bool = False
    names: dict[str, str] = field(default_factory=dict)  # full label by subroutine


@dataclass(slots=True)
class LangLine:
    """One line read: words (letter, value, column), settings, comments, O-word."""

    words: list[tuple[str, Value, int]] = field(default_factory=list)
    #: (target, value, column): target a number/value for ``#n=``, or a ``str`` name
    settings: list[tuple[Value | str, Value, int]] = field(default_factory=list)
    comments: list[tuple[int, str]] = field(default_factory=list)
    oword: OWord | None = None
    block_delete: bool = False
    constant: bool = True  # no word depends on a parameter
    #: only G, X, Y, Z, F words, each once, no settings: a candidate for the short way
    quick: bool = False
    #: for such a line, a function of the store giving (G, X, Y, Z, F), None if absent
    quick_values: Callable[[Store], tuple[float | None, ...]] | None = None
    sources: list[tuple[str, str, int]] = field(default_factory=list)


# --- cleaning ---------------------------------------------------------------------------------

def _clean(text: str) -> tuple[str, list[int], list[tuple[int, str]]]:
    """``close_and_downcase``: the line without blanks, lower case, comments as markers."""
    chars: list[str] = []
    cols: list[int] = []
    comments: list[tuple[int, str]] = []
    i = 0
    n = len(text)
    while i < n:
        c = text[i]
        if c in _BLANK:
            i += 1
            continue
        if c == "(":
            close = comment_close(text, i)
            if isinstance(close, tuple):
                raise BlockError(*close)
            comments.append((i + 1, text[i + 1 : close]))
            chars.append(COMMENT)
            cols.append(i + 1)
            i = close + 1
            continue
        if c == ";":
            comments.append((i + 1, text[i + 1 :]))
            break
        chars.append(c.lower() if c.isascii() else c)
        cols.append(i + 1)
        i += 1
    cols.append(n + 1)
    return "".join(chars), cols, comments


# --- the expression tree and its code --------------------------------------------------------

class _Reader:
    """Recursive-descent reader over a cleaned line; builds Python source for values."""

    def __init__(self, s: str, cols: list[int]) -> None:
        self.s = s
        self.cols = cols
        self.i = 0
        self.dynamic = False

    def col(self, i: int | None = None) -> int:
        k = self.i if i is None else i
        return self.cols[min(k, len(self.cols) - 1)]

    def peek(self) -> str:
        return self.s[self.i] if self.i < len(self.s) else ""

    def fail(self, message: str, i: int | None = None) -> BlockError:
        return BlockError(self.col(i), message)

    # values: each returns Python source of a float expression in E (the store)

    def value(self) -> str:
        s, i = self.s, self.i
        if i >= len(s):
            raise self.fail("a value is missing at the end of the line")
        c = s[i]
        c1 = s[i + 1] if i + 1 < len(s) else ""
        if c == "[":
            return self.expression()
        if c == "#":
            return self.parameter()
        if c in "+-" and c1 and c1 not in _DIGITS and c1 != ".":
            self.i += 1
            inner = self.value()
            # no parentheses: Python's unary minus binds as LinuxCNC's (before * / + -;
            # ** is a call), and a chain of them ("[------1]") nests no brackets, of
            # which Python's parser takes at most 200
            return inner if c == "+" else f"-{inner}"
        if "a" <= c <= "z":
            return self.function()
        return repr(self.number())

    def number(self) -> float:
        s, i = self.s, self.i
        start = i
        if i < len(s) and s[i] in "+-":
            i += 1
        digits = 0
        dot = False
        while i < len(s):
            if s[i] in _DIGITS:
                digits += 1
            elif s[i] == "." and not dot:
                dot = True
            else:
                break
            i += 1
        if digits == 0:
            if start >= len(s):
                raise self.fail("a value is missing at the end of the line", start)
            c = s[start]
            if c == COMMENT:
                raise self.fail("a number was expected here, not a comment", start)
            if c.isascii() and c.isprintable():
                raise self.fail(f"bad number format: a number was expected at {c!r}", start)
            raise self.fail(f"bad character U+{ord(c):04X} in a number: G-code is ASCII "
                            "outside comments", start)
        if i < len(s) and s[i] == ".":
            raise self.fail("number with two decimal points", i)
        v = float(s[start:i])
        self.i = i
        if not math.isfinite(v):
            raise self.fail("number too large: it does not fit a double (at most about "
                            "1.8e308)", start)
        return v

    def name(self) -> str:
        """``<name>`` at the cursor (blanks already removed, lower case)."""
        close = self.s.find(">", self.i + 1)
        if close < 0:
            raise self.fail("named parameter or O-word name not closed with '>'")
        nm = self.s[self.i + 1 : close]
        if not nm or COMMENT in nm:
            raise self.fail("empty or bad name between '<' and '>'")
        self.i = close + 1
        return nm

    def parameter(self) -> str:
        col = self.col()
        self.i += 1  # '#'
        self.dynamic = True
        if self.peek() == "<":
            return f"E.named({self.name()!r}, {col})"
        # '###1': the inner '#' of a run are read by one call, not nested ones (Python's
        # parser takes at most 200 nested brackets; a LinuxCNC line holds 252 '#')
        inner: list[int] = []
        while self.peek() == "#" and self.s[self.i + 1 : self.i + 2] != "<":
            inner.append(self.col())
            self.i += 1
        index = self.value()
        if inner:
            index = f"_deref(E, {index}, {tuple(reversed(inner))!r})"
        return f"E.num({index}, {col})"

    def function(self) -> str:
        s = self.s
        start = self.i
        j = start
        while j < len(s) and "a" <= s[j] <= "z":
            j += 1
        word = s[start:j]
        name = next((f for f in sorted(_UNARY, key=len, reverse=True) if word.startswith(f)),
                    None)
        if name is None:
            raise self.fail(f"unknown word or function {word!r} in an expression", start)
        col = self.col(start)
        self.i = start + len(name)
        if name == "exists":
            if self.s[self.i : self.i + 2] != "[#":
                raise self.fail("EXISTS needs a parameter: EXISTS[#<name>]")
            self.i += 2
            self.dynamic = True
            if self.peek() == "<":
                test = f"E.exists({self.name()!r})"
            else:  # a numbered parameter exists when its number is in range
                test = f"_exists_number({self.value()})"
            if self.peek() != "]":
                raise self.fail("']' expected after EXISTS[#...")
            self.i += 1
            return test
        if self.peek() != "[":
            raise self.fail(f"'[' expected after {name.upper()}")
        arg = self.expression()
        if name == "atan":
            if self.peek() != "/":
                raise self.fail("ATAN needs the form ATAN[y]/[x]")
            self.i += 1
            if self.peek() != "[":
                raise self.fail("'[' expected after ATAN[y]/")
            arg2 = self.expression()
            return f"_atan({arg}, {arg2})"
        return f"_{name}({arg}, {col})"

    def operator(self) -> tuple[str, int]:
        s, i = self.s, self.i
        c = s[i] if i < len(s) else ""
        if c == "]":
            self.i += 1
            return "]", 1
        if c == "*" and s[i + 1 : i + 2] == "*":
            self.i += 2
            return "**", 6
        if c and c in "*/+-":
            self.i += 1
            return c, _BINARY[c]
        for op in ("mod", "and", "or", "xor", "eq", "ne", "gt", "ge", "lt", "le"):
            if s.startswith(op, i):
                self.i += len(op)
                return op, _BINARY[op]
        if not c:
            raise self.fail("expression not closed: ']' missing")
        raise self.fail(f"unknown operator starting with {c!r} in an expression")

    def expression(self) -> str:
        """``[ ... ]``, LinuxCNC's operator-precedence reading (read_real_expression)."""
        open_col = self.col()
        self.i += 1
        values = [self.value()]
        ops: list[tuple[str, int, int]] = []
        while True:
            op_col = self.col()
            op, prec = self.operator()
            while ops and ops[-1][1] >= prec:
                o, _p, c = ops.pop()
                right = values.pop()
                values[-1] = _binary(o, values[-1], right, c)
            if op == "]":
                break
            ops.append((op, prec, op_col))
            values.append(self.value())
        del open_col
        return values[0]


def _binary(op: str, a: str, b: str, col: int) -> str:
    if op in "+-*":
        return f"({a} {op} {b})"
    names = {"/": "_div", "**": "_pow", "mod": "_mod", "eq": "_eq", "ne": "_ne", "ge": "_ge",
             "le": "_le", "gt": "_gt", "lt": "_lt", "and": "_and", "or": "_or", "xor": "_xor"}
    return f"{names[op]}({a}, {b}, {col})"


# --- operator helpers (the generated code calls these) ---------------------------------------

def _div(a: float, b: float, col: int) -> float:
    if b == 0.0:
        raise BlockError(col, "attempt to divide by zero")
    return a / b


def _mod(a: float, b: float, col: int) -> float:
    # LinuxCNC: fmod, made positive by adding |b|
    if b == 0.0:
        return math.nan
    r = math.fmod(a, b)
    return r + abs(b) if r < 0.0 else r


def _pow(a: float, b: float, col: int) -> float:
    if a < 0.0 and math.floor(b) != b:
        raise BlockError(col, "attempt to raise a negative number to a non-integer power")
    try:
        return math.pow(a, b)
    except (OverflowError, ValueError):
        return math.inf if a != 0.0 else math.nan


def _eq(a: float, b: float, col: int) -> float:
    return 1.0 if abs(a - b) < TOLERANCE_EQUAL else 0.0


def _ne(a: float, b: float, col: int) -> float:
    return 1.0 if abs(a - b) >= TOLERANCE_EQUAL else 0.0


def _le(a: float, b: float, col: int) -> float:
    return 1.0 if abs(a - b) < TOLERANCE_EQUAL or a <= b else 0.0


def _ge(a: float, b: float, col: int) -> float:
    return 1.0 if abs(a - b) < TOLERANCE_EQUAL or a >= b else 0.0


def _gt(a: float, b: float, col: int) -> float:
    return 1.0 if a > b else 0.0


def _lt(a: float, b: float, col: int) -> float:
    return 1.0 if a < b else 0.0


def _and(a: float, b: float, col: int) -> float:
    return 0.0 if a == 0.0 or b == 0.0 else 1.0


def _or(a: float, b: float, col: int) -> float:
    return 1.0 if a != 0.0 or b != 0.0 else 0.0


def _xor(a: float, b: float, col: int) -> float:
    return 1.0 if (a == 0.0) != (b == 0.0) else 0.0


def _abs(a: float, col: int) -> float:
    return abs(a)


def _acos(a: float, col: int) -> float:
    if not -1.0 <= a <= 1.0:
        raise BlockError(col, f"argument to ACOS out of range: {a:g} is not in [-1, 1]")
    return math.degrees(math.acos(a))


def _asin(a: float, col: int) -> float:
    if not -1.0 <= a <= 1.0:
        raise BlockError(col, f"argument to ASIN out of range: {a:g} is not in [-1, 1]")
    return math.degrees(math.asin(a))


def _atan(y: float, x: float) -> float:
    return math.degrees(math.atan2(y, x))


def _cos(a: float, col: int) -> float:
    return math.cos(math.radians(a)) if math.isfinite(a) else math.nan


def _sin(a: float, col: int) -> float:
    return math.sin(math.radians(a)) if math.isfinite(a) else math.nan


def _tan(a: float, col: int) -> float:
    return math.tan(math.radians(a)) if math.isfinite(a) else math.nan


def _exp(a: float, col: int) -> float:
    try:
        return math.exp(a)
    except OverflowError:
        return math.inf


def _fix(a: float, col: int) -> float:
    return float(math.floor(a)) if math.isfinite(a) else a


def _fup(a: float, col: int) -> float:
    return float(math.ceil(a)) if math.isfinite(a) else a


def _ln(a: float, col: int) -> float:
    if a <= 0.0:
        raise BlockError(col, f"LN of zero or a negative number ({a:g})")
    return math.log(a)


def _round(a: float, col: int) -> float:
    # (int)(a +- 0.5): half away from zero
    if not math.isfinite(a):
        return a
    return float(math.trunc(a + (-0.5 if a < 0.0 else 0.5)))


def _exists_number(a: float) -> float:
    return 1.0 if 1 <= math.floor(a + 0.0001) <= 5601 else 0.0


def _sqrt(a: float, col: int) -> float:
    if a < 0.0:
        raise BlockError(col, f"square root of a negative number ({a:g})")
    return math.sqrt(a)


_HELPERS: dict[str, object] = {name: obj for name, obj in globals().items()
                               if name.startswith("_") and callable(obj)
                               and name[1:] in (*_UNARY, "div", "mod", "pow", "eq", "ne",
                                                "le", "ge", "gt", "lt", "and", "or", "xor")}


def _deref(store: Store, index: float, cols: tuple[int, ...]) -> float:
    """``#…#index``: the parameter numbered by the parameter... (``cols``: the columns of
    the inner '#', innermost first)."""
    for col in cols:
        index = store.num(index, col)
    return index


def _finite(v: float, col: int) -> float:
    if v != v:
        raise BlockError(col, "the calculation gives 'not a number'")
    if v in (math.inf, -math.inf):
        raise BlockError(col, "the calculation gives infinity (the result does not fit a "
                         "double)")
    return v


_HELPERS["_finite"] = _finite
_HELPERS["_deref"] = _deref
_HELPERS["_exists_number"] = _exists_number
#: Compiled lambdas by their code: a loop body or a repeated expression compiles once.
_COMPILED: dict[str, Callable[[Store], Any]] = {}
#: Most entries kept in :data:`_COMPILED` (then it starts afresh): a program of distinct
#: expressions would otherwise grow a long-lived worker by its size at every request.
_COMPILED_MAX = 4096
_TOO_DEEP = ("expression nested too deeply to be read (LinuxCNC's lines of 252 characters "
             "never nest this deep)")


class _TooDeepError(BlockError):
    """An expression Python cannot compile: an error of the line, never deferred to its
    run (as a constant's 1/0 is)."""

    def __init__(self, column: int) -> None:
        super().__init__(column, _TOO_DEEP)


def _eval(code: str, col: int, what: str = "<g-code expression>") -> Any:
    """``code`` compiled and evaluated with the helpers; a :class:`BlockError` at ``col``
    where Python cannot compile it (nesting beyond its parser's limits)."""
    try:
        return eval(compile(code, what, "eval"), dict(_HELPERS))
    except (SyntaxError, RecursionError, MemoryError):
        raise _TooDeepError(col) from None


def _cached(code: str, col: int, what: str = "<g-code expression>") -> Callable[[Store], Any]:
    """The lambda ``code``, compiled once (see :data:`_COMPILED_MAX`)."""
    fn = _COMPILED.get(code)
    if fn is None:
        fn = _eval(code, col, what)
        if len(_COMPILED) >= _COMPILED_MAX:
            _COMPILED.clear()
        _COMPILED[code] = fn
    return fn


def _checked(source: str, col: int) -> str:
    """Code of ``source`` that raises unless the value is finite (x - x is 0 only then)."""
    return f"(_v if (_v := {source}) - _v == 0.0 else _finite(_v, {col}))"


def _compile(source: str, col: int) -> Value:
    """A constant, or a function of the store, for the value ``source`` read at ``col``."""
    if "E." not in source:
        try:
            return float(_finite(_eval(source, col), col))
        except _TooDeepError:
            raise
        except BlockError:
            pass  # a constant with an error (1/0): raised when the line runs
    return _cached(f"lambda E: {_checked(source, col)}", col)


# --- the line ---------------------------------------------------------------------------------

def _read_oword(r: _Reader, line: LangLine) -> None:
    col = r.col()
    r.i += 1  # 'o'
    label_value: Value | None = None
    if r.peek() == "<":
        label = r.name()
    else:
        start = r.i
        src = r.value()
        try:
            v = float(_eval(src, r.col(start)))
        except _TooDeepError:
            raise
        except Exception:  # a computed label (o#1): evaluated when run
            v = math.nan
            label_value = _compile(src, r.col(start))
        if label_value is None:
            iv = round(v)
            if abs(v - iv) > 0.0001:
                raise r.fail("O-word number is not an integer", start)
            label = str(iv)
        else:
            label = ""
    rest = r.s[r.i :]
    keyword = next((k for k in _O_KEYWORDS if rest.startswith(k)), "")
    r.i += len(keyword)
    ow = OWord(label, keyword, col, label_value=label_value,
               global_label=keyword in ("sub", "endsub", "call", "return", ""))
    line.oword = ow
    if not keyword:
        if r.i >= len(r.s) or r.peek() == COMMENT:
            return  # a bare O number (a Fanuc program number): LinuxCNC runs on
        raise r.fail("unknown command in an O-word line (expected sub, endsub, call, do, "
                     "while, repeat, if, elseif, else, endif, break, continue, endwhile, "
                     "endrepeat or return)")
    if keyword in ("if", "elseif", "while", "repeat"):
        if r.peek() != "[":
            raise r.fail(f"left bracket missing after '{keyword}'")
        acol = r.col()
        ow.args.append(_compile(r.expression(), acol))
        ow.arg_columns.append(acol)
    elif keyword in ("return", "endsub") and r.peek() == "[":
        acol = r.col()
        ow.args.append(_compile(r.expression(), acol))
        ow.arg_columns.append(acol)
    elif keyword == "call":
        while r.peek() in ("[", COMMENT) and r.i < len(r.s):
            if r.peek() == COMMENT:
                r.i += 1
                continue
            if len(ow.args) >= 30:
                raise r.fail("too many subroutine arguments (at most 30)")
            acol = r.col()
            ow.args.append(_compile(r.expression(), acol))
            ow.arg_columns.append(acol)
    while r.i < len(r.s):
        if r.peek() != COMMENT:
            raise r.fail("unexpected character after the O-word")
        r.i += 1


def _read_items(r: _Reader, line: LangLine) -> None:
    s = r.s
    first = True
    while r.i < len(s):
        c = s[r.i]
        col = r.col()
        if c == COMMENT:
            r.i += 1
            continue
        if c == "#":
            r.i += 1
            if r.peek() == "<":
                target: Value | str = r.name()
            else:
                tstart = r.i
                r.dynamic = False
                tsrc = r.value()
                target = _compile(tsrc, r.col(tstart))
            if r.peek() != "=":
                raise r.fail("equal sign missing in a parameter setting")
            r.i += 1
            vcol = r.col()
            line.settings.append((target, _compile(r.value(), vcol), col))
            line.constant = False
            first = False
            continue
        if c == "o":
            raise r.fail("an O-word must open its line (after the N number)")
        if c not in _WORD_LETTERS:
            if c.isascii() and c.isprintable():
                raise r.fail(f"bad character {c!r}: not a G-code word letter")
            if c.isprintable() and not ("\udc80" <= c <= "\udcff"):
                raise r.fail(f"bad character U+{ord(c):04X} {c!r}: G-code is ASCII outside "
                             "comments")
            code = ord(c) & 0xFF if c >= chr(0xDC80) else ord(c)
            raise r.fail(f"bad character (code {code}): G-code is ASCII outside comments")
        if c == "n" and not first:
            raise r.fail("N word (line number) must be the first word of a block")
        r.i += 1
        r.dynamic = False
        vcol = r.col()
        src = r.value()
        if r.dynamic:
            line.constant = False
        line.words.append((c, _compile(src, vcol), col))
        line.sources.append((c, src, vcol))
        first = False


def read_language_line(text: str) -> LangLine:
    """Read one line (as :func:`~pkmcheck.gcode.lexer.read_text` leaves it); raises
    :class:`BlockError` if unreadable."""
    try:
        return _read_language_line(text)
    except RecursionError:  # the reader recurses once per nesting level
        raise _TooDeepError(1) from None


def _read_language_line(text: str) -> LangLine:
    s, cols, comments = _clean(text)
    line = LangLine(comments=comments)
    r = _Reader(s, cols)
    if r.peek() == "/":
        line.block_delete = True
        r.i += 1
    if r.peek() == "n":
        r.i += 1
        while r.i < len(s) and (s[r.i] in _DIGITS or s[r.i] == "."):
            r.i += 1
    if r.peek() == "o":
        _read_oword(r, line)
        return line
    _read_items(r, line)
    letters = [w[0] for w in line.words]
    line.quick = (not line.settings and not line.block_delete and bool(letters)
                  and len(set(letters)) == len(letters) and set(letters) <= set("gxyzf"))
    if line.quick:
        by_letter = {c: s if "E." not in s else _checked(s, col)
                     for c, s, col in line.sources}
        code = "lambda E: (" + ", ".join(by_letter.get(c, "None") for c in "gxyzf") + ")"
        line.quick_values = _cached(code, 1, "<g-code line>")
    line.sources = []
    return line
