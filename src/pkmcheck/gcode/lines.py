"""Lines of a program: reading them (plain blocks, the language, O-words) and running them.

:class:`LineInterpreter` adds to the block interpreter of
:mod:`pkmcheck.gcode.interpreter` what a line needs before its block runs: the
line is lexed (:mod:`pkmcheck.gcode.lexer`) or, when it uses the language, read by
:mod:`pkmcheck.gcode.expr`; its words are evaluated and its parameter settings made
(after the whole line is read, as LinuxCNC does), and an O-word is handed back to the
caller's control flow. Lines that run again (loops, subroutines) are read once.

A motion line of the language whose words are only G0/G1, X, Y, Z and F takes a short
way (:meth:`LineInterpreter.quick_move`) with the same arithmetic as the block path.
"""

from __future__ import annotations

from pkmcheck.gcode.expr import LangLine, OWord, read_language_line
from pkmcheck.gcode.fast import Source
from pkmcheck.gcode.interpreter import Interpreter
from pkmcheck.gcode.lexer import Block, Word, active_comment, lex_line, read_text
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.gcode.rs274 import LINE_TOO_LONG, MAX_ERRORS
from pkmcheck.gcode.state import BlockError, EndOfProgramError

__all__ = ["LineInterpreter"]

_QUICK_LETTERS = frozenset("gxyzf")


class LineInterpreter(Interpreter):
    """The block interpreter, fed line by line (see :func:`pkmcheck.gcode.interpret`)."""

    def run_line(self, src: Source, i: int, key: str = "") -> OWord | None:
        """Read and execute line ``i`` of ``src``; errors are recorded, never raised.

        Returns the line's O-word (for the caller's control flow) without executing it.
        ``key`` names the source; once :attr:`keep_lines` is set, a line that runs again
        (in a loop or a subroutine) is not read again.
        """
        lineno = i + 1
        self.line = lineno
        self.params.line = lineno
        where = (key, i)
        lang = self.lang_cache.get(where)
        if lang is not None:
            if lang.oword is not None:
                return lang.oword
            if not (lang.quick and self.quick_move(lang)):
                self._run_language(lang, lineno)
            return None
        block = self.block_cache.get(where)
        if block is not None:
            self._execute(block, lineno)
            return None
        col = src.too_long(i)
        if col:
            self.error(lineno, col, LINE_TOO_LONG)
            return None
        return self.run_text_line(src.text(i), lineno, where)

    def run_text_line(self, text: str, lineno: int,
                      key: tuple[str, int] = ("", -1)) -> OWord | None:
        """Read and execute one line of text (see :meth:`run_line`)."""
        self.line = lineno
        self.params.line = lineno
        before = len(self.diags)
        text, nul = read_text(text)
        if nul:
            self.note("NUL", lineno, f"a NUL byte ends the line for LinuxCNC: the rest of "
                      f"the line (from column {nul}) is not read")
        block = lex_line(text, lineno, self.diags)
        if block is None:
            # the lexer does not know the program's name: the diagnostics get it here
            self.diags[before:] = [d._replace(source=self.name) for d in self.diags[before:]]
            del self.diags[MAX_ERRORS:]
            return None
        if not block.language:
            self._run_block_line(block, text, lineno, key)
            return None
        try:
            lang = read_language_line(text)
        except BlockError as exc:
            self.error(lineno, exc.column, exc.message)
            return None
        if self.keep_lines:
            self.lang_cache[key] = lang
        self._comment_notices(lang.comments, lineno)
        self.seen_code = True
        if lang.oword is not None:
            return lang.oword
        if not (lang.quick and self.quick_move(lang)):
            self._run_language(lang, lineno)
        return None

    def quick_move(self, lang: LangLine) -> bool:
        """A G0/G1 line of X, Y, Z, F words, as :meth:`run_block` would run it; ``False``
        (nothing done) when the line or the state needs the block path."""
        st = self.state
        if (st.cutter_comp or st.inverse_time or lang.quick_values is None
                or self.cc.comp is not None):
            return False
        try:
            g, x, y, z, f = lang.quick_values(self.params)
        except BlockError:
            return False  # the block path reports it
        motion = st.motion
        if g is not None:
            if g == 0.0:
                motion = 0
            elif g == 1.0:
                motion = 10
            else:
                return False
        sc = st.scale
        feed = st.feed
        if f is not None:
            if f < 0.0:
                return False
            feed = f * sc
        if motion not in (0, 10) or (motion == 10 and feed == 0.0) or (
                x is None and y is None and z is None):
            return False
        pos = st.pos
        if st.incremental:
            target = [pos[0] + x * sc if x is not None else pos[0],
                      pos[1] + y * sc if y is not None else pos[1],
                      pos[2] + z * sc if z is not None else pos[2]]
        else:
            target = [x * sc if x is not None else pos[0], y * sc if y is not None else pos[1],
                      z * sc if z is not None else pos[2]]
        end = st.to_machine(target)
        check = end[0] + end[1] + end[2] + feed
        if check - check != 0.0:
            return False  # an overflow: the block path reports it
        start = st.to_machine(pos)
        st.feed = feed
        if g is not None:
            st.cycle_il_flag = False
        st.motion = motion
        self.cc.straight()
        self.emit_line(MotionKind.RAPID if motion == 0 else MotionKind.LINE, start, end)
        st.pos = target
        st.version += 1
        return True

    def _comment_notices(self, comments: list[tuple[int, str]], lineno: int) -> None:
        for _col, comment in comments:
            kind = active_comment(comment)
            if kind is not None:
                self.note(f"({kind}", lineno, f"({kind},...) comment: LinuxCNC would act on "
                          "it (message, debug output); pkmcheck does not")
                if kind == "MSG" or (kind == "DEBUG" and self.params.values[5599] > 0):
                    # a message to the operator (convert_comment's MESSAGE; DEBUG while
                    # #5599 is set, as it is at start): the task waits for the motion
                    # before it (EMC_OPERATOR_DISPLAY, emcTaskCheckPreconditions)
                    self.out.add_dwell(0.0)
                elif kind == "LOG":
                    # convert_comment's LOG ends G64 Q's chain (flush_segments,
                    # emccanon.cc) and the queue runs on
                    self.out.add_segment_flush()

    def _run_block_line(self, block: Block, text: str, lineno: int,
                        key: tuple[str, int]) -> None:
        """A line without the language: '%', comments, a block."""
        if block.percent:
            if not self.seen_code:
                self.percent_mode = True
                self.seen_code = True
                return
            if self.percent_mode:
                self.ended = True
                return
            # LinuxCNC: '%' opens a program only as its first non-blank line
            self.error(lineno, text.index("%") + 1, "bad character '%': a '%' line may only "
                       "open the program (as its first line) and close it")
            return
        self._comment_notices(block.comments, lineno)
        if block.empty:
            if block.comments:
                self.seen_code = True
            return
        self.seen_code = True
        if self.keep_lines:
            self.block_cache[key] = block
        self._execute(block, lineno)

    def _execute(self, block: Block, lineno: int) -> None:
        if block.block_delete:
            self.note("/", lineno, "block delete '/': the block is run (the switch is off, "
                      "as in rs274)")
        try:
            self.run_block(block)
        except BlockError as exc:
            self.error(lineno, exc.column, exc.message)
        except EndOfProgramError:
            self.ended = True

    def _run_language(self, lang: LangLine, lineno: int) -> None:
        """Evaluate a line's words and settings (read time), set the parameters, run it."""
        p = self.params
        words: list[Word] = []
        sets: list[tuple[int | str, float, int]] = []
        try:
            for letter, v, col in lang.words:
                val = v if isinstance(v, float) else v(p)
                words.append(Word(letter, val, col, f"{val:.10g}"))
            for target, v, col in lang.settings:
                val = v if isinstance(v, float) else v(p)
                if isinstance(target, str):
                    sets.append((target, val, col))
                else:
                    index = target if isinstance(target, float) else target(p)
                    sets.append((p.check_writable(index, col), val, col))
            for t, val, col in sets:
                if isinstance(t, str):
                    p.set_named(t, val, col)
                else:
                    p.set_num(t, val)
        except BlockError as exc:
            self.error(lineno, exc.column, exc.message)
            return
        if words:
            self._execute(Block(lineno, words, [], lang.block_delete, False, False), lineno)
        elif lang.block_delete:
            self.note("/", lineno, "block delete '/': the block is run (the switch is off, "
                      "as in rs274)")
