"""O-word control flow, LinuxCNC's way: reading on or skipping ahead to a label.

LinuxCNC (``interp_o_word.cc``, ``convert_control_functions``) does not build a tree
of the program: it reads lines one after the other, and an O-word either lets it read
on, makes it *skip* every line up to the next O-word with the same label, or jumps back
to a line it has seen (the ``while``, ``do`` or ``repeat`` of a loop, the ``sub`` of a
call). This module keeps the same machine (the label table, the skipping label, the
``executed_if`` flag...), so programs behave as in LinuxCNC, quirks included: labels
of loops and conditions are recorded per subroutine and may not be reused on another
line; a subroutine may be called before its definition only if the program does not
run into that definition afterwards (LinuxCNC reports it "in illegal location").

Calls nest to LinuxCNC's depth (``INTERP_SUB_ROUTINE_LEVELS`` = 10 contexts: the main
program and 9 levels of calls); ``#1``-``#30`` are saved on a call and restored on the
return; named locals belong to the call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from pkmcheck.gcode.expr import OWord, Value
from pkmcheck.gcode.params import Parameters, UnknownInDefinitionError, integer_value
from pkmcheck.gcode.state import BlockError

__all__ = ["MAX_CALL_LEVEL", "Flow", "Position"]

#: Deepest call (LinuxCNC: INTERP_SUB_ROUTINE_LEVELS = 10 contexts, level 0 the program).
MAX_CALL_LEVEL = 9
#: (source key, 0-based line index): "" is the program, otherwise a subroutine file.
Position = tuple[str, int]


@dataclass
class _Offset:
    """A label seen: where (the line of its O-word), its keyword, a repeat's count."""

    position: Position
    keyword: str
    line: int  # 1-based, for messages
    repeat_count: int = -1


@dataclass
class _Frame:
    """One call: its subroutine, where to return, the caller's #1-#30 and locals."""

    sub_name: str | None
    call_line: int = 0
    return_to: Position = ("", 0)
    saved: list[float] = field(default_factory=list)
    locals: dict[str, float] = field(default_factory=dict)


def _value(v: Value, params: Parameters) -> float:
    return v if isinstance(v, float) else v(params)


class Flow:
    """The O-word machine.

    Parameters
    ----------
    params
        The parameter store (#1-#30, locals and ``#<_value>`` change on calls).
    find_file
        ``find_file(name)`` gives the source key of a subroutine file ``NAME.ngc`` (from
        the folders or extra sources the caller was given), or ``None``.
    on_context
        Called with the lines of the calls in progress whenever they change.
    """

    def __init__(self, params: Parameters, find_file: Callable[[str], str | None],
                 on_context: Callable[[tuple[int, ...]], None]) -> None:
        self.params = params
        self.find_file = find_file
        self.on_context = on_context
        self.offsets: dict[str, _Offset] = {}
        self.frames: list[_Frame] = [_Frame(None, locals=params.local)]
        self.skipping_o: str | None = None
        self.skipping_to_sub: str | None = None
        self.skip_started = 0  # 1-based line of the O-word that started the skip
        self.executed_if = False
        self.doing_break = False
        self.doing_continue = False
        self.defining_sub = False
        self.sub_name: str | None = None
        self.test_value = 0.0
        self.loop_line = 0  # 1-based line of the loop jumped back to last

    @property
    def call_level(self) -> int:
        return len(self.frames) - 1

    def call_lines(self) -> tuple[int, ...]:
        """Lines of the calls in progress, outermost first."""
        return tuple(f.call_line for f in self.frames[1:])

    # --- reading -------------------------------------------------------------------------------

    def full_name(self, ow: OWord) -> str:
        """The label as LinuxCNC keys it: subroutine names are global, other labels are
        prefixed by the subroutine they are in."""
        label = ow.label
        if ow.label_value is not None:
            label = str(integer_value(_value(ow.label_value, self.params), ow.column,
                                      "O-word number"))
        elif ow.global_label:
            return label
        if ow.keyword in ("sub", "endsub", "call", "return", ""):
            return label
        if self.call_level:
            prefix = self.frames[-1].sub_name or ""
        elif self.defining_sub:
            prefix = self.sub_name or ""
        else:
            prefix = ""
        if ow.label_value is None:
            name = ow.names.get(prefix)
            if name is None:
                name = ow.names[prefix] = f"{prefix}#{label}"
            return name
        return f"{prefix}#{label}"

    def _evaluate(self, ow: OWord, name: str) -> list[float] | None:
        """read_o: the values of the line, unless it is skipped (another label)."""
        if self.skipping_o is not None and self.skipping_o != name:
            return None
        if ow.keyword == "call" and self.skipping_o is not None:
            return None
        if ow.keyword in ("sub", "") or (self.defining_sub and ow.keyword not in (
                "endsub", "return")):
            return []
        p = self.params
        if self.defining_sub and not self.call_level:
            # read, not run: a named parameter the definition does not know yet is no
            # error (LinuxCNC's read_named_parameter while defining_sub)
            p.defining_sub = True
            try:
                values = [a if a.__class__ is float else a(p)  # type: ignore[operator]
                          for a in ow.args]
            except UnknownInDefinitionError:
                values = [math.nan]  # #<_value> is unknown until the next endsub or return
            finally:
                p.defining_sub = False
        else:
            values = [a if a.__class__ is float else a(p) for a in ow.args]  # type: ignore[operator]
        if ow.keyword in ("if", "elseif", "while", "repeat"):
            self.test_value = values[0]
        elif ow.keyword in ("endsub", "return"):
            # LinuxCNC's #<_value> is the last one read, in a call or in a definition
            p.return_value = values[0] if values else 0.0
            p.value_returned = bool(values)
        return values

    # --- executing -----------------------------------------------------------------------------

    def step(self, ow: OWord, here: Position, line: int) -> Position:
        """Execute the O-word line at ``here`` (1-based ``line``); returns the next line."""
        if (ow.keyword in ("while", "endwhile") and self.skipping_o is None
                and not self.defining_sub and ow.label_value is None):
            return self._loop_fast(ow, here, line)
        return self.step_general(ow, here, line)

    def _dispatch(self, ow: OWord, name: str, here: Position, line: int) -> Position:
        values = self._evaluate(ow, name)
        nxt: Position = (here[0], here[1] + 1)
        if self.skipping_o is not None and self.skipping_o != name:
            return nxt
        if self.skipping_to_sub is not None and ow.keyword not in ("sub", ""):
            return nxt
        if values is None:
            return nxt  # a call while skipping: LinuxCNC reads it as no O-word
        kw = ow.keyword
        if kw in ("sub", ""):
            return self._sub(ow, name, here, line)
        if kw in ("endsub", "return"):
            return self._return(ow, kw, here, line)
        if kw == "call":
            return self._call(ow, name, values, here, line)
        if kw in ("do", "repeat", "while"):
            return self._loop(ow, kw, name, here, line)
        if kw in ("if", "elseif", "else", "endif"):
            self._condition(ow, kw, name, here, line)
            return nxt
        return self._loop_end(ow, kw, name, here, line)

    def _loop_fast(self, ow: OWord, here: Position, line: int) -> Position:
        """``while`` and ``endwhile`` read on (not skipping): the loops' common case."""
        name = ow.names.get(self.frames[-1].sub_name or "" if self.call_level else "")
        op = self.offsets.get(name) if name is not None else None
        if name is None or op is None or (op.position != here and ow.keyword == "while"):
            return self.step_general(ow, here, line)
        if ow.keyword == "endwhile":
            if op.keyword != "while":
                return self.step_general(ow, here, line)
            self.loop_line = op.line
            return op.position
        if op.keyword != "while":
            return self.step_general(ow, here, line)
        arg = ow.args[0]
        self.test_value = arg if arg.__class__ is float else arg(self.params)  # type: ignore[operator]
        if self.test_value == 0.0:
            self._skip(name, line)
        return (here[0], here[1] + 1)

    def step_general(self, ow: OWord, here: Position, line: int) -> Position:
        """:meth:`step` without its short way."""
        name = self.full_name(ow)
        if ow.keyword == "sub" and self.defining_sub:
            raise self._error(ow, "nested subroutine definition (a 'sub' before the "
                              "'endsub' of the previous one)")
        return self._dispatch(ow, name, here, line)

    def _error(self, ow: OWord, message: str) -> BlockError:
        return BlockError(ow.column, message)

    def _save(self, ow: OWord, name: str, here: Position, line: int) -> None:
        """control_save_offset."""
        op = self.offsets.get(name)
        if op is not None:
            if op.position == here:
                raise self._error(ow, f"'{ow.keyword}' of O-word {ow.label} found in an "
                                  "illegal location (a subroutine called before its "
                                  "definition must not be run into afterwards)")
            raise self._error(ow, f"O-word {ow.label} already defined at line {op.line}")
        self.offsets[name] = _Offset(here, ow.keyword, line)

    def _skip(self, name: str, line: int) -> None:
        self.skipping_o = name
        self.skip_started = line

    def _sub(self, ow: OWord, name: str, here: Position, line: int) -> Position:
        nxt = (here[0], here[1] + 1)
        if ow.keyword == "":
            return nxt  # a bare program number: read on
        if self.skipping_o is not None:
            self._save(ow, name, here, line)
            self.skipping_o = None
        self.skipping_to_sub = None
        if self.call_level:
            current = self.frames[-1].sub_name
            if current != name:
                raise self._error(ow, f"nested subroutine definition: 'O{ow.label} sub' "
                                  f"inside the called subroutine 'O{current}'")
            return nxt
        if self.defining_sub:
            raise self._error(ow, "nested subroutine definition (a 'sub' before the "
                              "'endsub' of the previous one)")
        self._save(ow, name, here, line)
        self._skip(name, line)
        self.defining_sub = True
        self.sub_name = name
        return nxt

    def _return(self, ow: OWord, kw: str, here: Position, line: int) -> Position:
        nxt = (here[0], here[1] + 1)
        if self.call_level == 0 and self.sub_name is None:
            raise self._error(ow, f"'{kw}' not in a subroutine definition")
        if self.skipping_o is not None and kw == "endsub":
            self.skipping_o = None
        if self.call_level:
            frame = self.frames.pop()
            caller = self.frames[-1]
            self.params.values[1:31] = frame.saved
            self.params.local = caller.locals
            self.params.call_level = self.call_level
            self.sub_name = caller.sub_name
            self.on_context(self.call_lines())
            return frame.return_to
        if kw == "endsub":
            if not self.defining_sub:
                raise self._error(ow, "'endsub' not in a subroutine definition")
            self.skipping_o = None
            self.defining_sub = False
            self.sub_name = None
        return nxt

    def _call(self, ow: OWord, name: str, values: list[float], here: Position,
              line: int) -> Position:
        if self.call_level >= MAX_CALL_LEVEL:
            raise self._error(ow, f"too many nested subroutine calls (LinuxCNC allows "
                              f"{MAX_CALL_LEVEL} levels): a recursion without end?")
        p = self.params
        saved = p.values[1:31]
        args = values + [0.0] * (30 - len(values))
        p.values[1:31] = args
        frame = _Frame(name, line, (here[0], here[1] + 1), saved, {})
        self.frames.append(frame)
        p.local = frame.locals
        p.call_level = self.call_level
        self.skipping_o = None
        self.on_context(self.call_lines())
        op = self.offsets.get(name)
        if op is not None:
            return op.position
        key = self.find_file(name)
        if key is not None:
            self.skipping_o = name
            self.skipping_to_sub = name
            self.skip_started = line
            return (key, 0)
        if self.call_level > 1 and here[0] != "":
            raise self._error(ow, f"subroutine O{ow.label} not found (not defined in the "
                              f"program, no file {ow.label}.ngc in the subroutine folders)")
        self.skipping_o = name
        self.skipping_to_sub = name
        self.skip_started = line
        return (here[0], here[1] + 1)

    def _loop(self, ow: OWord, kw: str, name: str, here: Position, line: int) -> Position:
        nxt = (here[0], here[1] + 1)
        op = self.offsets.get(name)
        if kw == "do":
            self.skipping_o = None
            if op is None:
                self._save(ow, name, here, line)
            return nxt
        if op is not None and op.position != here and not (kw == "while"
                                                          and op.keyword == "do"):
            raise self._error(ow, f"duplicate O-word label {ow.label}: already used at "
                              f"line {op.line}")
        if op is None:
            self._save(ow, name, here, line)
            op = self.offsets[name]
        self.skipping_o = None
        if op.keyword == kw:
            if kw == "repeat":
                if op.repeat_count == -1:
                    op.repeat_count = integer_value(round(self.test_value), ow.column,
                                                    "repeat count")
                if op.repeat_count > 0:
                    op.repeat_count -= 1
                else:
                    self._skip(name, line)
                    op.repeat_count = -1
            elif self.test_value == 0.0:
                self._skip(name, line)
            return nxt
        # the 'while' closing a 'do'
        if self.test_value != 0.0 and not self.doing_break:
            self.loop_line = op.line
            return op.position
        self.doing_break = False
        return nxt

    def _find(self, ow: OWord, name: str, wanted: tuple[str, ...]) -> _Offset:
        op = self.offsets.get(name)
        if op is None:
            raise self._error(ow, f"'{ow.keyword}' of O-word {ow.label} without its "
                              f"'{wanted[0]}'")
        if op.keyword not in wanted:
            raise self._error(ow, f"'{ow.keyword}' of O-word {ow.label} does not match its "
                              f"'{op.keyword}' at line {op.line}")
        return op

    def _condition(self, ow: OWord, kw: str, name: str, here: Position, line: int) -> None:
        if kw == "if":
            op = self.offsets.get(name)
            if op is not None and op.position != here:
                raise self._error(ow, f"duplicate O-word label {ow.label}: already used at "
                                  f"line {op.line}")
            if op is None:
                self.offsets[name] = _Offset(here, "if", line)
            if self.test_value != 0.0:
                self.skipping_o = None
                self.executed_if = True
            else:
                self._skip(name, line)
                self.executed_if = False
            return
        self._find(ow, name, ("if",))
        if kw == "elseif":
            if self.executed_if:
                self._skip(name, line)
            elif self.test_value != 0.0:
                self.skipping_o = None
                self.executed_if = True
        elif kw == "else":
            if self.executed_if:
                self._skip(name, line)
            elif self.skipping_o == name:
                self.executed_if = True
                self.skipping_o = None
        else:  # endif
            self.skipping_o = None
            self.executed_if = True

    def _loop_end(self, ow: OWord, kw: str, name: str, here: Position,
                  line: int) -> Position:
        nxt = (here[0], here[1] + 1)
        if kw in ("break", "continue"):
            self._find(ow, name, ("while", "do"))
            if kw == "continue" and self.skipping_o == name:
                return nxt
            self._skip(name, line)
            if kw == "break":
                self.doing_break = True
            else:
                self.doing_continue = True
            return nxt
        op = self._find(ow, name, ("repeat",) if kw == "endrepeat" else ("while",))
        if self.skipping_o == name:
            self.skipping_o = None
            if not self.doing_continue:
                return nxt
            self.doing_continue = False
        self.loop_line = op.line
        return op.position
