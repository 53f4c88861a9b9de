"""A program of any length validated in chunks, to the byte the report of the whole.

The interpreter streams a program's motions out in chunks (``interpret(..., sink=,
chunk=)``), so memory holds one chunk at a time. The report must be the one
:func:`~pkmcheck.validate.validate_program` makes of the whole program; what in it
depends on more than one chunk is carried across them here:

- the fast pass's tile grid is made from the whole program's vertex extent, number of
  motions and chaining, found by a first pass (:class:`ScanStream`), and a chunk's
  problems are enclosed by the numpy functions when the program has a spline (as the
  whole program's problem would be);
- violations are per motion, in program order (the chunks come in order, and the
  ``motion`` of each is its index in the program); events, counts, the verdict and the
  headline are made from the whole list, as for the whole program;
- the extent and the extremes seen are minima and maxima (exact in any order); the
  length and duration are summed as numpy sums the whole array (:class:`PairwiseSum`);
- the summary's branch and bound needs the candidates of the whole program: each chunk
  keeps the motions that can still beat the best value seen so far (the others never
  will: the best only falls) with their first-round bounds, and the search runs once at
  the end on exactly the candidates it would have had, in the same order.

Memory beyond a chunk: the violations (and the motions of the unreachable stretches'
ends), the summary's candidates (the id and bound, 16 bytes, of each motion whose
first-round bound can still beat the best value, and the rows of those a search may
still pick: at most its 4,096 lowest keys and their ties) and the leaf sums of the two
sums (one double per 64 to 128 motions).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.curves import Paths, curves_from_motions
from pkmcheck.errors import LimitError
from pkmcheck.gcode.motions import (
    InterpretedProgram,
    Motions,
    PathMode,
    concat_motions,
    motion_rows,
)
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.report import Extent, Notice, Report, Violation
from pkmcheck.validate import Checked, check_chunk, make_report, program_info, with_violations
from pkmcheck.validate.chords import ChordCheck
from pkmcheck.validate.extremes import (
    _SUMMARY_SEARCHES,
    SEARCH_CAP,
    _edge_values,
    lows_highs,
    refine_extremes,
    search_bests,
    search_candidates,
    search_keys,
    select_search,
    summary_of,
)
from pkmcheck.validate.fastpass import GridFrame
from pkmcheck.validate.machine_numbers import make_setup, parse_machine
from pkmcheck.validate.pave import Records
from pkmcheck.validate.problem import make_problem

__all__ = ["ChunkedValidation", "PairwiseSum", "ProgramScan", "ScanStream", "validate_in_chunks"]

#: The summary's tolerance (:func:`~pkmcheck.validate.extremes.global_extremes`).
_TOL = 1e-6
#: numpy's pairwise summation: blocks of at most this many values are summed with 8
#: accumulators (``PW_BLOCKSIZE`` of its ``loops_utils.h``)
_PW_BLOCK = 128


@dataclass(frozen=True)
class ProgramScan:
    """What the first pass over a program streamed in chunks found: the fast pass's
    :class:`~pkmcheck.validate.fastpass.GridFrame` and whether it has a spline."""

    frame: GridFrame
    any_spline: bool


class ScanStream:
    """The first pass: give it every chunk in order (:meth:`add`), then :meth:`scan`."""

    def __init__(self) -> None:
        self.motions = 0
        self.chained = True
        self.any_spline = False
        self._last_end: FloatArray | None = None
        self._starts: list[tuple[tuple[float, float], tuple[float, float]]] = []
        self._ends: list[tuple[tuple[float, float], tuple[float, float]]] = []

    def add(self, motions: Motions) -> None:
        """One chunk (not kept)."""
        n = len(motions)
        if n == 0:
            return
        start, end = motions.start, motions.end
        if self._last_end is not None:
            self.chained = self.chained and bool(np.array_equal(start[0], self._last_end))
        self.chained = self.chained and bool(np.array_equal(start[1:], end[:-1]))
        self._starts.append(_xy_range(start))
        self._ends.append(_xy_range(end))
        self._last_end = end[-1].copy()
        self.any_spline = self.any_spline or motions.first_spline() is not None
        self.motions += n

    def scan(self) -> ProgramScan:
        """What the chunks given make, as one program."""
        parts = list(self._starts)
        if self._last_end is not None:
            last = self._last_end[None, :]
            parts += [_xy_range(last)] if self.chained else self._ends
        x = (min((p[0][0] for p in parts), default=0.0), max((p[0][1] for p in parts), default=0.0))
        y = (min((p[1][0] for p in parts), default=0.0), max((p[1][1] for p in parts), default=0.0))
        return ProgramScan(GridFrame(self.motions, self.chained, x, y), self.any_spline)


def _xy_range(points: FloatArray) -> tuple[tuple[float, float], tuple[float, float]]:
    """The X and Y ranges of ``points`` ``(K, 3)``, K ≥ 1."""
    return ((float(points[:, 0].min()), float(points[:, 0].max())),
            (float(points[:, 1].min()), float(points[:, 1].max())))


def _leaves(n: int) -> tuple[IntArray, IntArray]:
    """Starts and lengths of the blocks numpy's pairwise summation of ``n`` values sums
    directly, in order (it halves a longer run, the first half a multiple of 8)."""
    starts: list[int] = []
    lengths: list[int] = []
    todo = [(0, n)] if n else []
    while todo:
        off, m = todo.pop()
        if m <= _PW_BLOCK:
            starts.append(off)
            lengths.append(m)
            continue
        half = m // 2
        half -= half % 8
        todo.append((off + half, m - half))  # popped after the first half
        todo.append((off, half))
    return np.array(starts, dtype=np.int64), np.array(lengths, dtype=np.int64)


def _leaf_sums(x: FloatArray) -> FloatArray:
    """numpy's sum of each row of ``x`` ``(K, m)``, ``m ≤ 128``: below 8 values one
    accumulator from 0, else 8 accumulators joined pairwise, then the remainder."""
    k, m = x.shape
    if m < 8:
        res = np.zeros(k)
        for j in range(m):
            res += x[:, j]
        return res
    r = x[:, :8].copy()
    stop = m - m % 8
    for i in range(8, stop, 8):
        r += x[:, i : i + 8]
    res = ((r[:, 0] + r[:, 1]) + (r[:, 2] + r[:, 3])) + ((r[:, 4] + r[:, 5]) + (r[:, 6] + r[:, 7]))
    for j in range(stop, m):
        res += x[:, j]
    out: FloatArray = res
    return out


class PairwiseSum:
    """The sum of ``n`` float64 values given in pieces, equal to the bit to numpy's
    ``sum`` of the whole contiguous array (pairwise summation: the blocks of
    :func:`_leaves` are summed as numpy sums them, then joined as it joins them).

    Memory: the values of one unfinished block and one double per block.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self._starts, self._lengths = _leaves(n)
        self._sums = np.zeros(self._starts.size)
        self._done = 0  # blocks summed
        self._pending = np.zeros(0)  # values of the blocks not summed yet
        self._offset = 0  # index of _pending[0]

    def add(self, values: FloatArray) -> None:
        """The next values, in order."""
        data = np.concatenate([self._pending, np.asarray(values, dtype=np.float64)])
        end = self._offset + data.size
        stop = int(np.searchsorted(self._starts + self._lengths, end, side="right"))
        if stop > self._done:
            s, ln = self._starts[self._done : stop], self._lengths[self._done : stop]
            for m in np.unique(ln).tolist():
                sel = np.flatnonzero(ln == m)
                rows = (s[sel] - self._offset)[:, None] + np.arange(m)[None, :]
                self._sums[self._done + sel] = _leaf_sums(data[rows])
            cut = int(s[-1] + ln[-1])
            self._pending = data[cut - self._offset :]
            self._offset = cut
            self._done = stop
        else:
            self._pending = data

    def total(self) -> float:
        """The sum (every value given)."""
        assert self._done == self._sums.size
        sums = self._sums.tolist()
        lengths = self._lengths.tolist()
        pos = 0

        def node(m: int) -> float:
            nonlocal pos
            if m <= _PW_BLOCK:
                assert lengths[pos] == m
                pos += 1
                return float(sums[pos - 1])
            half = m // 2
            half -= half % 8
            return node(half) + node(m - half)

        return node(self.n) if self.n else 0.0


@dataclass
class _Kept:
    """Motions of the program kept for the summary: their global indices (sorted),
    rows and effective feeds."""

    ids: IntArray
    motions: Motions
    feeds: FloatArray

    def keep(self, needed: IntArray) -> _Kept:
        sel = np.flatnonzero(np.isin(self.ids, needed))
        return _Kept(self.ids[sel], motion_rows(self.motions, sel), self.feeds[sel])


def _merge_extent(a: Extent | None, b: Extent | None) -> Extent | None:
    if a is None or b is None:
        return a if b is None else b
    return Extent(
        min=(min(a.min[0], b.min[0]), min(a.min[1], b.min[1]), min(a.min[2], b.min[2])),
        max=(max(a.max[0], b.max[0]), max(a.max[1], b.max[1]), max(a.max[2], b.max[2])),
    )


class ChunkedValidation:
    """The second pass: every chunk in order (:meth:`add`), then :meth:`finish` makes
    the report :func:`~pkmcheck.validate.validate_program` makes of the whole program.

    Parameters
    ----------
    machine
        The machine (as for :func:`~pkmcheck.validate.validate_program`).
    scan
        The first pass's findings over the same program (:meth:`ScanStream.scan`).
    initial_position_source, workers
        As for :func:`~pkmcheck.validate.validate_program`.
    max_violations, violations_setting
        Most violations the report may hold (``None``: no bound) and what sets it: the
        report holds every violation (one object each, about a kilobyte), so a program
        of millions is refused (:class:`~pkmcheck.errors.LimitError` naming the setting)
        before they fill the memory.
    startup_path
        The controller's start-up mode ``(mode, P, Q)`` (``None``: the interpreter's):
        where G64 Q merges moves, the chords LinuxCNC runs are validated too
        (:class:`~pkmcheck.validate.chords.ChordCheck`), as the whole program's are.
    """

    def __init__(self, machine: MachineDescription | Machine, scan: ProgramScan, *,
                 initial_position_source: str = "the machine description",
                 workers: int = 1, max_violations: int | None = None,
                 violations_setting: str = "max_violations",
                 startup_path: PathMode | None = None) -> None:
        self.parsed = parse_machine(machine)
        self.resolved = self.parsed.description
        self.st = make_setup(self.parsed)
        self.scan = scan
        self.source = initial_position_source
        self.workers = workers
        self.max_violations = max_violations
        self.violations_setting = violations_setting
        self.count = 0
        self.violations: list[Violation] = []
        self.capped = False
        self.extent: Extent | None = None
        self.first: tuple[int, FloatArray] | None = None
        n = scan.frame.motions
        self.length = PairwiseSum(n)
        self.duration = PairwiseSum(n)
        self.seen_lo = np.full(5, np.inf)
        self.seen_hi = np.full(5, -np.inf)
        self.everywhere = True  # every motion so far wholly unreachable
        self.un: list[Records] = []
        nsearch = len(_SUMMARY_SEARCHES)
        #: per search: rest candidates and accepted (λ block) candidates, global ids
        self.rest_c: list[list[tuple[IntArray, FloatArray]]] = [[] for _ in range(nsearch)]
        self.extra_c: list[list[tuple[IntArray, FloatArray]]] = [[] for _ in range(nsearch)]
        self.rest_ids: list[IntArray] = []  # candidates that were not accepted
        self.kept: list[_Kept] = []
        #: the chords LinuxCNC runs where G64 Q merges moves, checked as they close (the
        #: tolerance sizes a trajectory only, which their validation does not make)
        self.chords = ChordCheck(self.resolved, tolerance=0.001,
                                 startup_path=startup_path, lines=0, units="mm")

    def add(self, motions: Motions) -> None:
        """The next chunk of the program's motions."""
        if len(motions) == 0:
            return
        first = self.count
        c = check_chunk(self.st, self.resolved, motions, self.workers, self.scan.frame, first,
                        reference=self.scan.any_spline)
        if self.first is None:
            self.first = (int(motions.line[0]), motions.start[0].copy())
        self.count += len(motions)
        self.violations.extend(c.violations)
        self.chords.add(motions, c.violations)
        bound = self.max_violations
        if bound is not None and len(self.violations) > bound:
            raise LimitError(
                "program",
                f"the program has more than {bound:,} violations by line "
                f"{self.violations[bound].line}: its report would hold them all (the bound "
                f"is set by {self.violations_setting})",
                limit=bound,
                setting=self.violations_setting,
            )
        self.capped = self.capped or c.capped
        self.extent = _merge_extent(self.extent, c.extent)
        self.length.add(c.paths.length)
        self.duration.add(c.durations_min)
        np.minimum(self.seen_lo, c.fast.seen_lo, out=self.seen_lo)
        np.maximum(self.seen_hi, c.fast.seen_hi, out=self.seen_hi)
        un = c.un
        whole = np.zeros(len(motions), dtype=bool)
        whole[un.motion[(un.s0 <= 0.0) & (un.s1 >= 1.0)]] = True
        self.everywhere = self.everywhere and bool(whole.all())
        self.un.append(Records(un.kind, un.motion + first, un.s0, un.s1))
        self._candidates(c, first, motions)

    def _candidates(self, c: Checked, first: int, motions: Motions) -> None:
        """Keep what the summary's search may need of the chunk ``c``, drop what it no
        longer can (the best values seen bound every search's threshold from above)."""
        bests = search_bests(self.seen_lo, self.seen_hi, None)
        for j in range(len(_SUMMARY_SEARCHES)):
            rc, rb, ec, eb = search_candidates(j, c.fast, c.rest, c.first_q, float(bests[j]),
                                               _TOL)
            self.rest_c[j].append((rc + first, rb))
            self.extra_c[j].append((ec + first, eb))
            limit = float(bests[j]) - _TOL
            with np.errstate(invalid="ignore"):
                self.rest_c[j] = [(i[~(b >= limit)], b[~(b >= limit)]) for i, b in self.rest_c[j]]
            self.extra_c[j] = [(i[b < limit], b[b < limit]) for i, b in self.extra_c[j]]
        self.rest_ids.append(c.rest + first)
        un = c.un
        edge = un.motion[(un.s0 > 0.0) | (un.s1 < 1.0)]  # the motions at a reach limit
        local = np.unique(np.concatenate(
            [edge] + [i - first for lst in (self.rest_c, self.extra_c) for per in lst
                      for i, _ in per[-1:]]
        ))
        self.kept.append(_Kept(local + first, motion_rows(motions, local), c.feeds[local]))
        needed = np.concatenate(
            [self._within_cap(j) for j in range(len(_SUMMARY_SEARCHES))]
            + [r.motion[(r.s0 > 0.0) | (r.s1 < 1.0)] for r in self.un]
        )
        self.kept = [k.keep(needed) for k in self.kept]
        self.rest_ids = [r[np.isin(r, needed)] for r in self.rest_ids]

    def _within_cap(self, j: int) -> IntArray:
        """The candidates of search ``j`` that its selection may still pick: a search
        refines the :data:`SEARCH_CAP` lowest keys, and that many keys stored bound the
        last picked key from above (more candidates only lower it). The others' rows are
        not kept; their ids and bounds are (the selection sees the same array)."""
        parts = self.rest_c[j] + self.extra_c[j]
        ids = np.concatenate([np.zeros(0, np.int64)] + [i for i, _ in parts])
        if ids.size <= SEARCH_CAP:
            return ids
        keys = search_keys(np.concatenate([b for _, b in parts]))
        last = np.partition(keys, SEARCH_CAP - 1)[SEARCH_CAP - 1]
        out: IntArray = ids[keys <= last]
        return out

    def _summary(self) -> tuple[
        dict[str, tuple[float, float]] | None, float | None, tuple[float, float] | None,
        list[Notice],
    ]:
        """:func:`~pkmcheck.validate.extremes.summary_extremes` of the whole program."""
        notices: list[Notice] = []  # none for an empty program
        if self.count == 0:
            return None, None, None, notices
        st = self.st
        ids = np.concatenate([k.ids for k in self.kept])
        sub = concat_motions([k.motions for k in self.kept])
        feeds = np.concatenate([k.feeds for k in self.kept])
        un_all = Records(*(np.concatenate([getattr(r, f) for r in self.un])
                           for f in ("kind", "motion", "s0", "s1")))
        unreachable = None if self.everywhere or un_all.kind.size == 0 else un_all
        edge_q = None
        if unreachable is not None:
            local = Records(un_all.kind, np.searchsorted(ids, un_all.motion), un_all.s0,
                            un_all.s1)
            edge_q = _edge_values(st, Paths.of(sub), feeds, local)
        bests = search_bests(self.seen_lo, self.seen_hi, edge_q)
        searches = []
        for j in range(len(_SUMMARY_SEARCHES)):
            best = float(bests[j])
            with np.errstate(invalid="ignore"):
                rest = [(i[~(b >= best - _TOL)], b[~(b >= best - _TOL)]) for i, b in self.rest_c[j]]
            extra = [(i[b < best - _TOL], b[b < best - _TOL]) for i, b in self.extra_c[j]]
            parts = rest + extra
            searches.append(select_search(
                np.concatenate([np.zeros(0, np.int64)] + [i for i, _ in parts]),
                np.concatenate([np.zeros(0)] + [b for _, b in parts]),
            ))
        union = np.unique(np.concatenate([np.zeros(0, np.int64)] + [c for c, _ in searches]))
        rows = np.searchsorted(ids, union)
        # the whole program's search runs on its paving's problem when every candidate is
        # in it (then enclosed by the numpy functions if the program has a spline), else
        # on a problem of the candidates
        rest_ids = np.concatenate([np.zeros(0, np.int64), *self.rest_ids])
        in_rest = bool(np.isin(union, rest_ids).all())
        pb = make_problem(st, curves_from_motions(motion_rows(sub, rows)), feeds[rows],
                          reference=in_rest and self.scan.any_spline)
        bests = refine_extremes(st, searches, bests, _TOL, unreachable, (union, pb))
        lows, highs = lows_highs(bests)
        return summary_of(st, lows, highs, self.everywhere)

    def finish(self, program: InterpretedProgram) -> Report:
        """The report, once every chunk was given; ``program`` the interpreter's result
        (its notices, lines, units, refused lines; its motions are not read)."""
        assert self.count == self.scan.frame.motions, "the chunks are not the scanned program"
        info = program_info(program, self.count, self.extent, float(self.length.total()),
                            float(self.duration.total()))
        report = make_report(program, self.parsed, info, self.violations, self.capped,
                             self._summary(), self.first, self.source)
        self.chords.lines, self.chords.units = program.lines, program.units
        return with_violations(report, self.chords.finish())


def validate_in_chunks(
    run: Callable[[Callable[[Motions], None]], InterpretedProgram],
    scan: ScanStream,
    last: InterpretedProgram,
    machine: MachineDescription | Machine,
    *,
    initial_position_source: str = "the machine description",
    workers: int = 1,
    max_violations: int | None = None,
    violations_setting: str = "max_violations",
    startup_path: PathMode | None = None,
) -> tuple[InterpretedProgram, Report]:
    """The second pass over a program whose first pass streamed chunks to ``scan`` and
    ended with ``last`` (the motions after its last chunk): ``run(sink)`` interprets the
    program again, streaming its chunks to ``sink``, the same way. Returns the second
    pass's result (its motions dropped: they were checked chunk by chunk) and the report,
    the one :func:`~pkmcheck.validate.validate_program` makes of the whole program (and
    the chords' violations, :func:`pkmcheck.pipeline.check`'s); ``max_violations`` and
    ``startup_path``: see :class:`ChunkedValidation`."""
    scan.add(last.motions)
    checker = ChunkedValidation(machine, scan.scan(), workers=workers,
                                initial_position_source=initial_position_source,
                                max_violations=max_violations,
                                violations_setting=violations_setting,
                                startup_path=startup_path)
    again = run(checker.add)
    checker.add(again.motions)
    return replace(again, motions=Motions.empty()), checker.finish(again)
