"""Motion storage shared by the general interpreter (rows) and the fast path (slices).

The arrays are allocated once for about one motion per source line and grown if a
program makes more (canned cycles); the fast path writes its results straight into
them, so no second copy of the output is ever made (the interpreter's memory budget is
300 bytes per source line).

The columns that are one value for a whole program in the usual case (turns, G93 time,
work offset, rotation, call site) are not allocated until a motion needs another value:
then :meth:`MotionBuffer.build` returns a read-only broadcast view of the value, and
neither the memory nor the time to write a million copies of it is spent.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from pkmcheck.gcode.motions import DEFAULT_PATH_MODES, Motions, PathMode

__all__ = ["COLS", "FIELDS", "LAZY", "MotionBuffer"]

#: Column layout of one motion row in the general path:
#: kind, start(3), end(3), center(3), plane, direction, turns, feed, inverse_time,
#: offset(3), line, rotation, call site (index into the interpreter's call stacks), path
#: control mode (index into the interpreter's path modes).
COLS = 22

#: Field name, first column, width, dtype.
FIELDS: tuple[tuple[str, int, int, type], ...] = (
    ("kind", 0, 1, np.int8),
    ("start", 1, 3, np.float64),
    ("end", 4, 3, np.float64),
    ("center", 7, 3, np.float64),
    ("plane", 10, 1, np.int8),
    ("direction", 11, 1, np.int8),
    ("turns", 12, 1, np.int64),
    ("feed", 13, 1, np.float64),
    ("inverse_time", 14, 1, np.float64),
    ("work_offset", 15, 3, np.float64),
    ("line", 18, 1, np.int64),
    ("xy_rotation", 19, 1, np.float64),
    ("call_site", 20, 1, np.int64),
    ("path", 21, 1, np.int16),
)

Array = npt.NDArray[np.generic]

#: Columns kept as one value until a motion differs (see the module's docstring).
LAZY = frozenset({"turns", "inverse_time", "work_offset", "xy_rotation", "call_site",
                  "path"})
_WIDTH = {name: width for name, _col, width, _dtype in FIELDS}
_DTYPE = {name: dtype for name, _col, _width, dtype in FIELDS}


def _same(values: Array, constant: Array) -> bool:
    """Whether every row of ``values`` is ``constant`` (NaN equals NaN)."""
    return bool(np.all((values == constant) | (np.isnan(values) & np.isnan(constant))))


def _rows_by_index(rows: Mapping[int, tuple[float, ...]], n: int, width: int,
                   base: int = 0) -> Array | None:
    """An ``(n, width)`` column holding ``rows`` at their motion indices less ``base`` (the
    motions drained before), NaN elsewhere; ``None`` when there are none (the usual case:
    no memory spent)."""
    if not rows:
        return None
    out = np.full((n, width), np.nan)
    at = np.fromiter(rows.keys(), np.int64, len(rows)) - base
    out[at] = np.array(list(rows.values()), dtype=np.float64)
    return out


class MotionBuffer:
    """Growable struct-of-arrays store of motions."""

    def __init__(self, capacity: int = 1024) -> None:
        self.rows: list[tuple[float, ...]] = []
        self.n = 0
        #: motions already handed out by :meth:`drain` (``count`` includes them)
        self.base = 0
        #: the source line of the last motion drained (what :meth:`line_of` says of one)
        self.drained_line = 0
        self.capacity = 0
        self.arrays: dict[str, Array] = {}
        #: value of each lazy column not allocated yet (None: no motion so far)
        self.constant: dict[str, Array | None] = dict.fromkeys(LAZY)
        #: the second inner control point of each spline, by motion index (machine mm):
        #: splines are rare, so they widen no row of the general path
        self.controls: dict[int, tuple[float, float, float]] = {}
        #: the weights of each rational spline (a NURBS piece), by motion index
        self.weights: dict[int, tuple[float, float, float, float]] = {}
        #: the dwells (s) before each motion, by the index of the motion they precede
        #: (the next one made): dwells are rare, so they widen no row either
        self.dwells: dict[int, float] = {}
        #: the motions before which G64 Q's chain is ended (flush_segments) without a
        #: hold, by index (rare, as the dwells)
        self.flushes: set[int] = set()
        self._grow(max(capacity, 16))

    @property
    def count(self) -> int:
        """Motions made so far (pending rows and drained motions included)."""
        return self.base + self.n + len(self.rows)

    def _grow(self, capacity: int) -> None:
        for name, _col, width, dtype in FIELDS:
            if name in self.constant:
                continue
            shape = (capacity, 3) if width == 3 else (capacity,)
            new: Array = np.empty(shape, dtype=dtype)
            old = self.arrays.get(name)
            if old is not None:
                new[: self.n] = old[: self.n]
            self.arrays[name] = new
        self.capacity = capacity

    def _materialize(self, name: str) -> Array:
        """Allocate lazy column ``name``, its first motions set to its constant."""
        shape = (self.capacity, 3) if _WIDTH[name] == 3 else (self.capacity,)
        arr: Array = np.empty(shape, dtype=_DTYPE[name])
        constant = self.constant.pop(name)
        if constant is not None:
            arr[: self.n] = constant
        self.arrays[name] = arr
        return arr

    def fill(self, name: str, k0: int, k1: int, value: float | Array) -> None:
        """Set column ``name`` of motions ``k0:k1`` (reserved by :meth:`take`) to ``value``."""
        if name in self.constant:
            constant = self.constant[name]
            v: Array = np.array(value, dtype=_DTYPE[name])
            if constant is None and k0 + self.base == 0:
                self.constant[name] = v
                return
            if constant is not None and _same(v, constant):
                return
            self._materialize(name)
        self.arrays[name][k0:k1] = value

    def line_of(self, k: int) -> int:
        """The source line of motion ``k`` (0-based, ``< count``; of a motion drained
        already, the line of the last one drained: its own is no longer held)."""
        self.flush()
        if k < self.base:
            return self.drained_line
        return int(self.arrays["line"][k - self.base])

    def add(self, row: tuple[float, ...]) -> None:
        """One motion, laid out as :data:`COLS` (kept as a row until the next flush)."""
        self.rows.append(row)
        if len(self.rows) >= 4096:
            self.flush()

    def add_spline(self, row: tuple[float, ...], control: tuple[float, float, float],
                   weights: tuple[float, float, float, float] | None = None) -> None:
        """One cubic Bézier motion: ``row`` as for :meth:`add` (its centre the first inner
        control point), ``control`` its second inner control point, machine mm; the
        ``weights`` of its four control points when it is rational."""
        if weights is not None:
            self.weights[self.count] = weights
        self.controls[self.count] = control
        self.add(row)

    def add_dwell(self, seconds: float) -> None:
        """A dwell of ``seconds`` before the next motion made (added to any before it);
        0 for a command the task only waits for the motion before (spindle, coolant,
        tool change): the motion queue runs dry there all the same."""
        self.dwells[self.count] = self.dwells.get(self.count, 0.0) + seconds

    def add_segment_flush(self) -> None:
        """LinuxCNC's canon ends G64 Q's chain of merged moves before the next motion
        made (``flush_segments``), the queue running on."""
        self.flushes.add(self.count)

    def flush(self) -> None:
        """Write pending rows into the arrays."""
        if not self.rows:
            return
        a = np.array(self.rows, dtype=np.float64).reshape(-1, COLS)
        self.rows = []
        k = self.take(a.shape[0])
        for name, col, width, _dtype in FIELDS:
            values = a[:, col] if width == 1 else a[:, col : col + width]
            if name in self.constant:
                constant = self.constant[name]
                if constant is None and k + self.base == 0:
                    constant = self.constant[name] = np.array(values[0], dtype=_DTYPE[name])
                if constant is not None and _same(values, constant):
                    continue
                self._materialize(name)
            self.arrays[name][k : k + a.shape[0]] = values

    def take(self, count: int) -> int:
        """Reserve ``count`` motions at the end; returns the index of the first.

        The caller fills every field of ``arrays[name][k : k + count]``, the columns of
        :data:`LAZY` through :meth:`fill`.
        """
        if self.rows:
            self.flush()
        need = self.n + count
        if need > self.capacity:
            self._grow(max(need, self.capacity + self.capacity // 2))
        k = self.n
        self.n = need
        return k

    def build(self, call_stacks: tuple[tuple[int, ...], ...] = ((),),
              path_modes: tuple[PathMode, ...] = DEFAULT_PATH_MODES) -> Motions:
        """All motions (since the last :meth:`drain`), in order; ``call_stacks[k]`` are the
        call lines of call site ``k``, ``path_modes[k]`` path control mode ``k``; the
        dwells after the last motion are its ``final_dwell``."""
        self.flush()
        n = self.n
        # keep the allocation when it is mostly used; otherwise free the slack
        motions = self._motions(n, call_stacks, path_modes, copy=n < self.capacity // 2)
        final = self.dwells.pop(self.count, 0.0)
        if final:
            motions = replace(motions, final_dwell=final)
        self.arrays = {}
        self.constant = dict.fromkeys(LAZY)
        return motions

    def drain(self, call_stacks: tuple[tuple[int, ...], ...] = ((),),
              path_modes: tuple[PathMode, ...] = DEFAULT_PATH_MODES) -> Motions:
        """The motions made since the last drain (copies), handed out so that the buffer
        starts again at its first row: a program streamed in chunks holds one chunk at a
        time. The columns kept as one value stay so; :attr:`count` goes on counting."""
        self.flush()
        n = self.n
        motions = self._motions(n, call_stacks, path_modes, copy=True)
        if n:
            self.drained_line = int(motions.line[-1])
        self.base += n
        self.n = 0
        return motions

    def _motions(self, n: int, call_stacks: tuple[tuple[int, ...], ...],
                 path_modes: tuple[PathMode, ...], *, copy: bool) -> Motions:
        """The first ``n`` rows as :class:`Motions` (``copy``: arrays of their own)."""
        out: dict[str, Array] = {}
        for name, _col, width, dtype in FIELDS:
            if name in self.constant:
                constant = self.constant[name]
                if constant is None:
                    constant = np.zeros(width, dtype=dtype) if width == 3 else dtype(0)
                shape = (n, 3) if width == 3 else (n,)
                out[name] = np.broadcast_to(np.asarray(constant, dtype=dtype), shape)
                continue
            arr = self.arrays[name]
            out[name] = arr[:n].copy() if copy else arr[:n]
        rotation = out.pop("xy_rotation")
        rotated = bool(np.any(rotation != 0.0))
        site = out.pop("call_site")
        called = bool(np.any(site != 0))
        # the keys count every motion made (count), the rows only those since the last drain
        control = _rows_by_index(self.controls, n, 3, self.base)
        weights = _rows_by_index(self.weights, n, 4, self.base)
        self.controls, self.weights = {}, {}
        # a dwell before a motion not made yet (after the last) stays for the next chunk
        end = self.base + n
        before = {k: v for k, v in self.dwells.items() if k < end}
        self.dwells = {k: v for k, v in self.dwells.items() if k >= end}
        dwell = None
        if before:
            dwell = np.full(n, np.nan)
            dwell[np.fromiter(before.keys(), np.int64, len(before)) - self.base] = list(
                before.values())
        # (a flush after the last motion ends no chain: kept for the next chunk's first)
        flushed = [k - self.base for k in self.flushes if k < end]
        self.flushes = {k for k in self.flushes if k >= end}
        segment_flush = None
        if flushed:
            segment_flush = np.zeros(n, dtype=bool)
            segment_flush[flushed] = True
        return Motions(
            kind=out["kind"],  # type: ignore[arg-type]
            start=out["start"],  # type: ignore[arg-type]
            end=out["end"],  # type: ignore[arg-type]
            center=out["center"],  # type: ignore[arg-type]
            plane=out["plane"],  # type: ignore[arg-type]
            direction=out["direction"],  # type: ignore[arg-type]
            turns=out["turns"],  # type: ignore[arg-type]
            feed=out["feed"],  # type: ignore[arg-type]
            inverse_time=out["inverse_time"],  # type: ignore[arg-type]
            work_offset=out["work_offset"],  # type: ignore[arg-type]
            line=out["line"],  # type: ignore[arg-type]
            xy_rotation=rotation if rotated else None,  # type: ignore[arg-type]
            call_site=site if called else None,  # type: ignore[arg-type]
            call_stacks=call_stacks if called else ((),),
            control=control,  # type: ignore[arg-type]
            weights=weights,  # type: ignore[arg-type]
            path=out["path"],  # type: ignore[arg-type]
            path_modes=path_modes,
            dwell=dwell,
            segment_flush=segment_flush,
        )
