"""The entry point: a whole program, fast path for runs of plain lines, interpreter for the rest.

The runner walks the lines as LinuxCNC reads them: one after the other, except where an
O-word (:mod:`pkmcheck.gcode.control`) skips ahead or jumps back, and where a call
reads a subroutine from a file of the subroutine folders. Runs of plain lines go
through the vectorized path of :mod:`pkmcheck.gcode.fast`.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from pkmcheck.bounds import DEFAULT_MAX_LINES, DEFAULT_MAX_MOTIONS
from pkmcheck.errors import BudgetError, Diagnostic, GcodeError, NotTextError
from pkmcheck.gcode.control import Flow, Position
from pkmcheck.gcode.expr import OWord, read_language_line
from pkmcheck.gcode.fast import MIN_CHUNK, Source, run_fast
from pkmcheck.gcode.lexer import lex_line, read_text
from pkmcheck.gcode.lines import LineInterpreter
from pkmcheck.gcode.motions import InterpretedProgram, Motions
from pkmcheck.gcode.rs274 import GROUP_OF_G, GROUP_OF_M, LINE_TOO_LONG, MAX_ERRORS, UNSUPPORTED_G
from pkmcheck.gcode.state import BlockError
from pkmcheck.gcode.tools import ToolTable, machine_tool_table
from pkmcheck.kinematics.interpreter_view import MachineSetup

__all__ = ["DEFAULT_MAX_LINES", "DEFAULT_MAX_MOTIONS", "interpret", "run"]

#: Plain lines that must follow for the fast path to be tried.
LOOKAHEAD = 24
#: From this many lines, the words of the next chunk are read on a second thread while
#: the current one is executed (:class:`~pkmcheck.gcode.fast.Source`).
_READ_AHEAD_FROM = 65536
#: Chunks read ahead at once, each on its own thread: numpy releases the GIL in about 70%
#: of the reading, so two readers beside the executing thread use two cores better than
#: one (10⁶ lines on 2 cores: 0.45 → 0.40 s).
_READERS = 2
#: A line whose first word is an O-word (after an optional '/' and N number).
_OLINE = re.compile(r"^[ \t\r]*/?[ \t\r]*(?:[nN][ \t0-9.]*)?[oO]")

SubroutineDirs = Sequence[str | os.PathLike[str]]
SubroutineSources = Mapping[str, str | bytes]
#: What takes the motions of a program streamed in chunks (see :func:`interpret`).
MotionSink = Callable[[Motions], None]


def _as_bytes(source: str | bytes) -> bytes:
    if isinstance(source, bytes):
        return source
    if isinstance(source, (bytearray, memoryview)):
        return bytes(source)
    # lone surrogates (from bytes decoded with surrogateescape, or arbitrary str) survive
    return source.encode("utf-8", errors="surrogatepass")


#: How much of a program's start :func:`refuse_binary` reads, bytes: a binary file shows
#: itself there (headers, tables of zeros), and reading more would cost a large program.
BINARY_SAMPLE = 65536
#: Bytes no G-code text holds: C0 controls but tab, line feed, vertical tab, form feed and
#: carriage return, and DEL. (LinuxCNC refuses each outside a comment; NUL ends a line.)
_NOT_TEXT = re.compile(rb"[\x00-\x08\x0e-\x1f\x7f]")
_TEXT_BYTES = bytes(b for b in range(256) if not _NOT_TEXT.match(bytes([b])))


def refuse_binary(data: bytes, name: str) -> None:
    """One error for a file that is not text (an executable, an image, a UTF-16 file),
    instead of a hundred bad characters.

    The first :data:`BINARY_SAMPLE` bytes decide: more than 1 % of them (and at least 8)
    are bytes no text holds. A text program with a stray control character stays a text
    program: its bad characters are errors at their lines, as LinuxCNC reports them.

    Raises
    ------
    NotTextError
        ``not a G-code text file``, at the line and column of the first such byte, with
        its offset in the file.
    """
    sample = data[:BINARY_SAMPLE]
    bad = len(sample.translate(None, _TEXT_BYTES))  # what is left once text is deleted
    if bad < max(8, len(sample) / 100):
        return
    found = _NOT_TEXT.search(sample)
    assert found is not None  # bad > 0
    offset = found.start()
    line = sample.count(b"\n", 0, offset) + 1
    column = offset - (sample.rfind(b"\n", 0, offset) + 1) + 1
    raise NotTextError([Diagnostic(
        line, column,
        f"not a G-code text file: binary data from byte {offset} (code {sample[offset]}); "
        f"{bad} of its first {len(sample)} bytes are control characters no program holds",
        name,
    )])


def _effect_known(text: str) -> bool:
    """Whether a refused line is known to have changed nothing, so that the program after
    it can be checked from the state before it.

    It is when the line holds one word (a line number, comments and a block delete '/'
    aside) and that word names no code pkmcheck knows: an unknown G code (``G13``), an
    unknown or user M code (``M123``). Such a line is refused while it is read, before
    anything of it runs, and a code pkmcheck does not know moves nothing it models. A
    known code refused (``G8``: a mode the lines after it are written for; an ``F``, a
    ``T``), an axis word (the motion it asks for is not made, and the next one would start
    elsewhere; in a G5.2 block, a control point lost), a second word (its effect is lost
    with the line: ``G18 G8``), the language (parameters set) or text that cannot be
    read: the effect is not known.
    """
    block = lex_line(read_text(text)[0], 1, [])
    if block is None or block.language:
        return False
    words = [w for w in block.words if w.letter != "n"]
    if len(words) != 1:
        return False
    word = words[0]
    if word.letter == "g":
        code = round(word.value * 10)
        return (abs(word.value * 10 - code) <= 1e-4 and code not in UNSUPPORTED_G
                and code not in GROUP_OF_G)
    if word.letter == "m":
        return word.value != int(word.value) or int(word.value) not in GROUP_OF_M
    return False


class _StopError(Exception):
    """The run stops with an error at ``line`` (1-based), ``column``; ``bound``: the
    bound on the program's work that stopped it, if one did, with its ``limit``."""

    def __init__(self, line: int, column: int, message: str, bound: str | None = None,
                 limit: int = 0) -> None:
        super().__init__(message)
        self.line = line
        self.column = column
        self.message = message
        self.bound = bound
        self.limit = limit


class _Runner:
    """One run of a program (see :func:`interpret`)."""

    def __init__(self, data: bytes, machine: MachineSetup, tools: ToolTable | None,
                 name: str, fast: bool, max_motions: int, max_lines: int,
                 dirs: SubroutineDirs, extra: SubroutineSources,
                 settings: Mapping[str, str] | None = None, partial: bool = False,
                 sink: MotionSink | None = None, chunk: int = 0) -> None:
        main = Source.from_bytes(data)
        if fast and main.nlines >= _READ_AHEAD_FROM:
            from concurrent.futures import ThreadPoolExecutor  # large programs only

            main.reader = ThreadPoolExecutor(max_workers=_READERS,
                                             thread_name_prefix="pkmcheck-read")
            main.read_depth = _READERS
        self.sources: dict[str, Source] = {"": main}
        self.names: dict[str, str] = {"": name}
        #: where each chunk of ``chunk`` motions goes (None: every motion is kept)
        self.sink = sink
        self.chunk = max(chunk, 1) if sink is not None else 0
        capacity = main.nlines + 16
        if sink is not None:
            # a chunk and the most one step of the run adds (a fast-path run of lines)
            capacity = min(capacity, self.chunk + 16)
        self.interp = LineInterpreter(machine, tools, name, capacity=capacity)
        self.interp.max_motions = max_motions
        named = {"max_motions": "the interpreter's default", "max_lines": "the interpreter's "
                 "default", **(settings or {})}
        self.interp.motions_setting = named["max_motions"]
        self.lines_setting = named["max_lines"]
        self.flow = Flow(self.interp.params, self._find_file, self.interp.set_call_lines)
        self.fast = fast
        self.max_lines = max_lines
        self.dirs = [Path(d) for d in dirs]
        self.extra = {k.lower().removesuffix(".ngc"): v for k, v in extra.items()}
        self.executed = 0
        #: lines of the program known not to be plain (the fast path is not tried there)
        self.not_plain = bytearray(main.nlines + 1)
        #: keep checking past a refused line whose effect is known (:meth:`_after_error`)
        self.partial = partial
        #: diagnostics of refused lines the run went on after
        self.passed = 0
        #: the line the run stopped at in ``partial`` mode (0: it did not stop)
        self.stopped = 0

    def release(self) -> None:
        """Drop the texts, line tables and caches now: the runner and its flow refer to
        each other, and would otherwise keep them until the next garbage collection. Stop
        the main source's reader thread."""
        main = self.sources.get("")
        if main is not None and main.reader is not None:
            main.reader.shutdown(wait=True, cancel_futures=True)
        self.sources.clear()
        self.not_plain = bytearray()
        self.interp.lang_cache.clear()

    def _find_file(self, sub: str) -> str | None:
        """Source key of ``SUB.ngc`` from the extra sources or the folders, loaded once."""
        key = f"{sub}.ngc"
        if key in self.sources:
            return key
        text = self.extra.get(sub)
        path_name = key
        if text is None:
            for d in self.dirs:
                try:
                    found = next((p for p in d.iterdir() if p.name.lower() == key), None)
                except OSError:
                    continue
                if found is not None and found.is_file():
                    text = found.read_bytes()
                    path_name = str(found)
                    break
        if text is None:
            return None
        self.sources[key] = Source.from_bytes(_as_bytes(text))
        self.names[key] = path_name
        return key

    def _oword_at(self, key: str, src: Source, i: int) -> OWord | None:
        """The O-word of line ``i`` if it has one (read while skipping)."""
        interp = self.interp
        lang = interp.lang_cache.get((key, i))
        if lang is None:
            col = src.too_long(i)  # skipped lines are read too (LinuxCNC's read_text)
            if col:
                raise BlockError(col, LINE_TOO_LONG)
            text = read_text(src.text(i))[0]
            if not _OLINE.match(text):
                return None
            lang = read_language_line(text)
            interp.lang_cache[(key, i)] = lang
        return lang.oword

    def _budget(self) -> None:
        interp = self.interp
        out = interp.out
        line = interp.line
        if out.count + interp.extra_turns > interp.max_motions:
            what = f"more than {interp.max_motions:,} motions"
            bound, limit = "max_motions", interp.max_motions
            setting = interp.motions_setting
            # the line of the first motion beyond the bound (the fast path reads a chunk
            # of lines at once: the line being executed is not where it was crossed)
            if out.count:
                line = out.line_of(min(max(interp.max_motions - interp.extra_turns, 0),
                                       out.count - 1))
        elif self.executed > self.max_lines:
            what = f"more than {self.max_lines:,} executed lines"
            bound, limit = "max_lines", self.max_lines
            setting = self.lines_setting
        else:
            return
        loop = self.flow.loop_line
        where = f"this loop runs on; {what} by line {line}" if loop else f"{what} by line {line}"
        raise _StopError(loop or line, 1, f"the program does not end within its bounds: "
                         f"{where} (the bound is set by {setting}: raise it for a program "
                         "this long; else an endless loop?)", bound, limit)

    def _fast_run(self, src: Source, i: int, state: list[int]) -> int:
        """Try the fast path at line ``i``; returns the next line (``i`` if not taken)."""
        known_bad, rest_until, rest, chunk = state
        # The fast path pays a fixed cost per call (about a hundred numpy calls): it is
        # only tried where a run of plain lines starts (the next LOOKAHEAD lines have only
        # bytes it reads), and after a call that made no progress it rests for a growing
        # number of lines (a file whose lines are all plain-looking but not plain, e.g.
        # blanks inside words, runs on the general path at its own speed).
        if i < rest_until or i == known_bad or self.not_plain[i]:
            return i
        n = src.nlines
        end = min(n, i + LOOKAHEAD)
        j = i
        while j < end and src.candidate(j):
            j += 1
        if j != end:
            self.not_plain[j] = 1
            state[0] = j
            if j > i:
                state[1] = j  # a short run: the general path is cheaper
            return i
        interp = self.interp
        nxt, state[3] = run_fast(src, i, interp.state, interp.out, interp.notices, chunk,
                                 interp.call_site)
        if nxt > i:
            state[2] = 1
            self.executed += nxt - i
            if not interp.seen_code:
                # a line with a word is code: a '%' after it no longer opens the program
                # (blank lines are not; plain lines hold only words and blanks)
                interp.seen_code = bool(
                    src.data[int(src.starts[i]) : int(src.ends[nxt - 1])].strip())
            return nxt
        state[1] = i + rest
        state[2] = min(rest * 2, 4096)
        return i

    def _drain(self) -> int:
        """Hand the motions made so far to the sink; returns the motions the bound
        ``max_motions`` still leaves, less those drained (the run's bound check counts
        the motions the buffer holds)."""
        interp = self.interp
        assert self.sink is not None
        self.sink(interp.out.drain(tuple(interp.call_stacks), tuple(interp.path_modes)))
        return interp.max_motions - interp.out.base

    def _at_end(self, key: str, src: Source) -> None:
        """The end of a file: an error if a skip or a subroutine file is unfinished."""
        flow = self.flow
        sub = flow.skipping_to_sub
        if sub is not None:
            raise _StopError(max(src.nlines, 1), 1, f"subroutine o<{sub}> called at line "
                             f"{flow.skip_started} is not defined in the program and no file "
                             f"{sub}.ngc is in the subroutine folders")
        if flow.skipping_o is not None:
            raise _StopError(max(src.nlines, 1), 1, "the file ends before the O-word that "
                             f"line {flow.skip_started} skips to (the 'sub', 'endif', "
                             "'endwhile'... with the same label)")
        if key:
            raise _StopError(self.interp.line, 1, f"the subroutine file {self.names[key]} "
                             "ends before its 'endsub'")

    def _step(self, ow: OWord, here: Position, line: int) -> Position:
        self.interp.keep_lines = True
        return self.flow.step(ow, here, line)

    def _after_error(self, key: str, src: Source, i: int) -> bool:
        """Whether the run stops, now that the program has errors (line ``i`` of ``src``
        the one just run).

        Without ``partial``, errors are collected to :data:`MAX_ERRORS`, or to the first
        once lines run again (a loop would repeat it). With ``partial``, a line with new
        errors is refused: the run goes on after it only when :func:`_effect_known` holds
        (the line changed nothing), in the main file, before any O-word has run; else it
        stops there (:attr:`stopped`).
        """
        interp = self.interp
        if not self.partial:
            return interp.keep_lines or len(interp.diags) >= MAX_ERRORS
        if len(interp.diags) == self.passed:
            return False  # no new error: the errors are of lines passed before
        if (key == "" and not interp.keep_lines and len(interp.diags) < MAX_ERRORS
                and not src.too_long(i) and _effect_known(src.text(i))):
            self.passed = len(interp.diags)
            return False
        self.stopped = i + 1
        return True

    def run(self) -> tuple[str, int]:
        """Run to the end; returns where it stopped (source key, line index)."""
        interp, flow = self.interp, self.flow
        out = interp.out
        max_motions, max_lines = interp.max_motions, self.max_lines
        # the motions are streamed out every `drain_at` (a chunk); `max_motions` counts
        # against the motions held, less those streamed out already
        drain_at = self.chunk if self.sink is not None else sys.maxsize
        not_plain = self.not_plain
        key, i = "", 0
        src = self.sources[key]
        nlines = src.nlines
        fast_state = [-1, 0, 1, MIN_CHUNK]
        executed = 0
        lang_get = interp.lang_cache.get
        params = interp.params
        quick = interp.quick_move
        while not interp.ended:
            if i >= nlines:
                self.executed = executed
                self._at_end(key, src)
                break
            if flow.skipping_o is not None:
                interp.line = i + 1
                ow = self._oword_at(key, src, i)
                nxt = self._step(ow, (key, i), i + 1) if ow is not None else (key, i + 1)
            else:
                lang = lang_get((key, i))
                if lang is None and key == "" and self.fast and not not_plain[i]:
                    self.executed = executed
                    j = self._fast_run(src, i, fast_state)
                    executed = self.executed
                    if j > i:
                        i = j
                        interp.line = j  # the last line the fast path read (1-based)
                        self._budget()
                        if out.n >= drain_at:
                            max_motions = self._drain()
                        continue
                executed += 1
                interp.line = params.line = i + 1
                if lang is not None and lang.quick and quick(lang):
                    # a motion line of the language read before: the short way
                    if out.n + len(out.rows) + interp.extra_turns > max_motions:
                        self.executed = executed
                        self._budget()
                    if out.n + len(out.rows) >= drain_at:
                        max_motions = self._drain()
                    i += 1
                    continue
                ow = interp.run_line(src, i, key)
                if interp.diags and self._after_error(key, src, i):
                    break
                if ow is None:
                    if (executed > max_lines
                            or out.n + len(out.rows) + interp.extra_turns > max_motions):
                        self.executed = executed
                        self._budget()
                    if out.n + len(out.rows) >= drain_at:
                        max_motions = self._drain()
                    i += 1
                    continue
                nxt = self._step(ow, (key, i), i + 1)
                if executed > max_lines:
                    self.executed = executed
                    self._budget()
            if nxt[0] != key:
                key = nxt[0]
                src = self.sources[key]
                nlines = src.nlines
                interp.name = self.names[key]
            i = nxt[1]
        self.executed = executed
        return key, i


def run(source: str | bytes, machine: MachineSetup, tools: ToolTable | None, *,
        name: str = "<program>", fast: bool = True, max_motions: int = DEFAULT_MAX_MOTIONS,
        max_lines: int = DEFAULT_MAX_LINES, subroutine_dirs: SubroutineDirs = (),
        subroutine_sources: SubroutineSources | None = None,
        bound_settings: Mapping[str, str] | None = None,
        partial: bool = False, sink: MotionSink | None = None,
        chunk: int = 0) -> InterpretedProgram:
    """See :func:`interpret`; ``fast=False`` uses the general path only."""
    try:
        data = _as_bytes(source)
    except Exception:  # pragma: no cover - str.encode with surrogatepass does not fail
        raise GcodeError([Diagnostic(1, 1, "the program is not text", name)]) from None
    refuse_binary(data, name)
    if tools is None:
        tools = machine_tool_table(machine)
    runner = _Runner(data, machine, tools, name, fast, max_motions, max_lines,
                     subroutine_dirs, subroutine_sources or {}, bound_settings, partial,
                     sink, chunk)
    try:
        interp = runner.interp
        try:
            key, i = runner.run()
        except BlockError as exc:
            interp.error(interp.line, exc.column, exc.message)
            runner.stopped = runner.stopped or interp.line
            key, i = "", 0
        except _StopError as exc:
            if exc.bound is not None and (partial or not interp.diags):
                # a program beyond a bound is refused whole, refused lines before it or not
                diags = [*interp.diags[:MAX_ERRORS - 1],
                         Diagnostic(exc.line, exc.column, exc.message, interp.name)]
                raise BudgetError(diags, bound=exc.bound, limit=exc.limit,
                                  index=len(diags) - 1) from None
            interp.error(exc.line, exc.column, exc.message)
            flow = runner.flow
            skipping = flow.skipping_to_sub is not None or flow.skipping_o is not None
            # a skip that finds no end stops the run where it began (the call, the 'if')
            runner.stopped = runner.stopped or (flow.skip_started if skipping else exc.line)
            key, i = "", 0
        if not interp.diags:
            interp.finish()
        elif partial:
            before = len(interp.diags)
            # the motions compensation still holds go, as at an end of the program; after
            # a stop, what the flush finds wrong follows from the lines not read
            interp.finish()
            if runner.stopped:
                del interp.diags[before:]
            elif len(interp.diags) > before:
                runner.stopped = interp.diags[before].line
        if interp.diags:
            hit = interp.budget_hit
            if hit is not None and hit[2] < len(interp.diags):
                raise BudgetError(interp.diags[:MAX_ERRORS], bound=hit[0], limit=hit[1],
                                  index=hit[2])
            if not partial or not interp.out.count:
                # nothing was made to check: no report, the errors alone
                raise GcodeError(interp.diags[:MAX_ERRORS])
        main = runner.sources[""]
        n = main.nlines
        stopped = runner.stopped
        if not stopped:
            if interp.ended and key == "" and i < n and not runner.flow.offsets:
                after = next((k for k in range(i, n) if main.text(k).strip()), None)
                if after is not None:
                    interp.note("after-end", after + 1, "lines after the end of the program "
                                "(M2, M30 or '%') are not read")
            if not interp.ended:
                interp.note("no-end", max(n, 1), "the program has no M2 or M30: accepted "
                            "(rs274 rejects a file that ends without one)")
        motions = interp.out.build(tuple(interp.call_stacks), tuple(interp.path_modes))
        units = interp.state.first_motion_units or interp.state.units_name()
        return InterpretedProgram(motions=motions, notices=interp.notices_out(), lines=n,
                                  units=units, refused=tuple(interp.diags[:MAX_ERRORS]),
                                  stopped_at=stopped)
    finally:
        runner.release()


def interpret(source: str | bytes, machine: MachineSetup, tools: ToolTable | None = None,
              *, name: str = "<program>", max_motions: int = DEFAULT_MAX_MOTIONS,
              max_lines: int = DEFAULT_MAX_LINES, subroutine_dirs: SubroutineDirs = (),
              subroutine_sources: SubroutineSources | None = None,
              bound_settings: Mapping[str, str] | None = None,
              partial: bool = False, sink: MotionSink | None = None,
              chunk: int = 0) -> InterpretedProgram:
    """Turn a G-code program into the motions a LinuxCNC controller would execute.

    Parameters
    ----------
    source
        The program text (``bytes`` are read as UTF-8; anything may come in).
    machine
        Work offsets (G54-G59.3), stored positions (G28/G30) and the initial position,
        machine coordinates, mm; they also seed the predefined parameters. A
        :class:`~pkmcheck.kinematics.machine.MachineDescription`, or any
        :class:`~pkmcheck.kinematics.interpreter_view.MachineSetup`.
    tools
        Tool table for G43 H / M6 / G41 D (lengths mm), or ``None``: then the machine
        description's own ``tools``, if any; with no table at all, tools are checked with
        zero lengths and radii (a notice names each tool).
    name
        File name for diagnostics.
    max_motions
        Bound on the motions the program may make (an arc's extra turns and a canned
        cycle's repeats count before they are made): beyond it the program is an error
        naming the loop that runs on, never a hang.
    max_lines
        Bound on the lines executed (counting every pass through a loop).
    subroutine_dirs
        Folders searched for ``NAME.ngc`` when ``o<name> call`` calls a subroutine the
        program does not define (as LinuxCNC's ``SUBROUTINE_PATH``).
    subroutine_sources
        Extra subroutine files by name (``"name"`` or ``"name.ngc"`` -> text), searched
        before the folders.
    bound_settings
        What sets ``max_motions`` and ``max_lines`` for the user (``{"max_motions":
        "PKMCHECK_MAX_MOTIONS"}``, ``"--max-motions"``): the refusal of a program beyond
        a bound names it, so that the user knows what to raise.
    partial
        A program with errors is still interpreted as far as it can be: each erroneous
        line is refused (``refused``, none of its words run); the interpretation goes on
        after a refused line that holds a single unknown G or M code, and stops at any
        other (``stopped_at``), keeping the motions before it. A refused line inside a
        loop or subroutine, or after an O-word ran, stops it too.
    sink, chunk
        Stream the motions out: each time the program has made ``chunk`` motions or a
        few more (a run of the fast path ends a chunk) since the last chunk, they go to
        ``sink`` (in order; the interpreter's state carries on) and are no longer held,
        so that memory stays bounded however long the program. The motions left at the
        end are the result's; with ``partial``, those the sink was given are checked
        motions too. ``max_motions`` still counts every motion.

    Returns
    -------
    InterpretedProgram
        Motions ``(N,)``/``(N, 3)`` in machine coordinates, mm and mm/min (with a
        ``sink``, those made after the last chunk); notices.

    Raises
    ------
    GcodeError
        With every error found (at most 100), each with line, column and message;
        with ``partial``, only when no motion was made to check.
    BudgetError
        For a program beyond ``max_motions`` or ``max_lines`` (with ``partial`` too).
    """
    return run(source, machine, tools, name=name, max_motions=max_motions,
               max_lines=max_lines, subroutine_dirs=subroutine_dirs,
               subroutine_sources=subroutine_sources, bound_settings=bound_settings,
               partial=partial, sink=sink, chunk=chunk)
