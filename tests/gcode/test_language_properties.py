"""Random expressions and small random programs with parameters, loops and calls, against rs274.

Each example is one program; pkmcheck and rs274 must give the same motions, or reject it
on the same line. Expressions use the operators and functions whose results are the same
double in C and Python (+ - * / MOD **, comparisons, logic, ABS FIX FUP ROUND SQRT): the
trigonometric functions are checked in the fixed programs of ``programs/language``
(LinuxCNC computes them in long double).

``PKMCHECK_PROPERTY_EXAMPLES`` raises the number of examples (CI runs a fixed-seed set).
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.support.rs274 import check_against_rs274, feature_machine, feature_tools, require_rs274

EXAMPLES = int(os.environ.get("PKMCHECK_PROPERTY_EXAMPLES", "120"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

_BINARY = ["+", "-", "*", "/", "MOD", "**", "EQ", "NE", "GT", "GE", "LT", "LE", "AND", "OR",
           "XOR"]
_UNARY = ["ABS", "FIX", "FUP", "ROUND", "SQRT"]

numbers = st.one_of(
    st.integers(-20, 20).map(str),
    st.tuples(st.integers(-99, 99), st.integers(0, 99)).map(
        lambda t: f"{'-' if t[0] < 0 else ''}{abs(t[0])}.{t[1]:02d}"),
)
leaves = st.one_of(numbers, st.sampled_from(["#1", "#2", "#3", "#<a>", "#<_g>"]))


def _combine(children: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.one_of(
        st.tuples(children, st.sampled_from(_BINARY), children).map(
            lambda t: f"[{t[0]} {t[1]} {t[2]}]"),
        st.tuples(st.sampled_from(_UNARY), children).map(lambda t: f"{t[0]}[{t[1]}]"),
        children.map(lambda c: f"-{c}"),
    )


expressions = st.recursive(leaves, _combine, max_leaves=6)

PREAMBLE = "G21 G90 G17 F500\n#1 = 2\n#2 = -3.5\n#3 = 0.25\n#<a> = 7\n#<_g> = 1.5\n"


def _check(program: str) -> None:
    require_rs274()
    check_against_rs274(program.encode(), feature_machine(), feature_tools(), "prop.ngc")


@SETTINGS
@given(st.lists(st.tuples(expressions, expressions), min_size=1, max_size=4))
def test_random_expressions_match_rs274(moves: list[tuple[str, str]]) -> None:
    body = "".join(f"G1 X[{x}] Y[{y}]\n" for x, y in moves)
    _check(PREAMBLE + body + "M2\n")


# --- small programs ------------------------------------------------------------------------

@st.composite
def programs(draw: st.DrawFn) -> str:
    sub_body = "".join(f"  G1 X[{x}] Y[{y}]\n" for x, y in draw(
        st.lists(st.tuples(expressions, expressions), min_size=1, max_size=2)))
    lines = [PREAMBLE, "o<s> sub\n", "  #<a> = [#1 + 1]\n", sub_body]
    if draw(st.booleans()):
        lines.append(f"  o<s> return [{draw(expressions)}]\n")
    lines.append("o<s> endsub\n")
    for k in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["while", "repeat", "if", "call", "do", "assign"]))
        e1, e2 = draw(expressions), draw(expressions)
        label = 100 + k
        if kind == "while":
            lines.append(f"#9 = 0\no{label} while [#9 LT {draw(st.integers(0, 4))}]\n"
                         f"  G1 X[{e1} + #9] Y[{e2}]\n  #9 = [#9 + 1]\no{label} endwhile\n")
        elif kind == "repeat":
            lines.append(f"o{label} repeat [{draw(st.integers(0, 3))}]\n  G91 G1 X[{e1}]\n"
                         f"  G90\no{label} endrepeat\n")
        elif kind == "if":
            lines.append(f"o{label} if [{e1}]\n  G1 X1\no{label} elseif [{e2}]\n  G1 X2\n"
                         f"o{label} else\n  G1 X3\no{label} endif\n")
        elif kind == "call":
            lines.append(f"o<s> call [{e1}] [{e2}]\nG1 Z[#<_value>] Y[#<_value_returned>]\n")
        elif kind == "do":
            lines.append(f"#8 = 0\no{label} do\n  G1 Y[{e1} * #8]\n  #8 = [#8 + 1]\n"
                         f"  o{label}1 if [#8 GT 2]\n    o{label} break\n  o{label}1 endif\n"
                         f"o{label} while [{e2}]\n")
        else:
            lines.append(f"#1 = [{e1}] #2 = #1\nG1 X#1 Y#2\n")
    lines.append("M2\n")
    return "".join(lines)


@SETTINGS
@given(programs())
def test_random_programs_match_rs274(program: str) -> None:
    _check(program)
