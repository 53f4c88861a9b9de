"""The vectorized path: runs of plain modal G0/G1/G2/G3 lines, parsed and moved with numpy.

CAM output is almost entirely lines such as ``G1 X12.3456 Y-23.4567 Z-1.2345 F1000``.
This module takes a run of such lines in chunks of at most :data:`MAX_CHUNK`, reads their
words (:mod:`pkmcheck.gcode.words`: a few whole-chunk passes, no Python loop per line,
numbers exact: the same double ``float()`` gives), and computes
positions (``G90`` forward fill, ``G91`` cumulative sum, in the same order of
operations as :class:`pkmcheck.gcode.state.State`), arc centres and LinuxCNC's arc checks
for the whole run at once.

A line is left to the general interpreter whenever anything in it is not plain: other
letters or characters, comments, a G code other than 0-3, repeated letters, more than 15
digits, an arc that fails a check, a feed move without feed... The run stops before such
a line; the general interpreter executes it (and reports its error, if it is one) and
the next run starts after it. The differential tests hold both paths to the same output.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.gcode.motionbuf import MotionBuffer
from pkmcheck.gcode.motions import PLANE_AXES
from pkmcheck.gcode.rs274 import (
    ARC_REL_TOL,
    ARC_TOL_INCH_AS_MM,
    ARC_TOL_MM,
    LINE_BYTES_MAX,
    RADIUS_TOL_INCH_AS_MM,
    RADIUS_TOL_MM,
    TINY,
)
from pkmcheck.gcode.state import Notices, State
from pkmcheck.gcode.words import ALLOWED, NLET, parse_words

if TYPE_CHECKING:
    from concurrent.futures import Executor, Future

__all__ = ["Source", "run_fast"]


# table columns, in the order of LETTERS
G, X, Y, Z, I_, J_, K_, R, F, N, S = range(11)
assert NLET == 11

#: A comment without a nested '(' (what :meth:`Source.candidate` looks past).
_COMMENT = re.compile(rb"\([^()]*\)")

MIN_CHUNK = 64
#: Lines per call at most. With the compiled word scan, per-chunk work is mostly numpy's
#: per-call cost: 65,536 lines a chunk took 0.66 s instead of 0.75 s (16,384) to validate
#: the 10⁶-line benchmark program, medians of 9, for 3 MB more peak memory; 131,072 gained
#: nothing more.
MAX_CHUNK = 1 << 16


def _grown(size: int) -> int:
    """The size of the chunk after one of ``size`` lines that was plain to its end:
    doubled, up to :data:`MAX_CHUNK` (what :func:`run_fast` asks for next, and so what
    :meth:`Source.read_ahead` reads)."""
    return min(MAX_CHUNK, size * 2)


@dataclass
class Source:
    """A program as bytes with its line table.

    With a ``reader`` (a thread pool, set by the runner of a large program), the words of
    the next ``read_depth`` chunks of plain lines are read on it while the current chunk
    is executed (:meth:`read_ahead`): reading a chunk depends on its bytes only, and numpy
    releases the GIL in most of it. A table read ahead is used only for exactly the lines
    asked next, so the result is the same as reading in turn.
    """

    data: bytes
    starts: IntArray
    ends: IntArray
    lf_lines: bool  # lines end at LF (the fast path needs that)
    reader: Executor | None = None
    read_depth: int = 1  # chunks kept reading at once on the reader
    _ahead: deque[tuple[int, int, Future[tuple[FloatArray, BoolArray]]]] = field(
        default_factory=deque)

    def words(self, first: int, last: int) -> tuple[FloatArray, BoolArray]:
        """:func:`~pkmcheck.gcode.words.parse_words` of lines ``first..last - 1``."""
        if self._ahead and self._ahead[0][:2] == (first, last):
            return self._ahead.popleft()[2].result()
        self._drop_ahead()  # another range: read afresh
        return parse_words(self.data, int(self.starts[first]), int(self.ends[last - 1]),
                           self.starts[first:last])

    def read_ahead(self, first: int, size: int) -> None:
        """Keep ``read_depth`` chunks from line ``first`` on reading on the reader (if there
        is one): ``size`` lines, then twice as many each, as :func:`run_fast` asks for them
        (up to ``MAX_CHUNK``)."""
        if self.reader is None:
            return
        if self._ahead and self._ahead[0][0] != first:
            self._drop_ahead()
        nxt = self._ahead[-1][1] if self._ahead else first
        for _ in self._ahead:  # the chunks queued already
            size = _grown(size)
        while len(self._ahead) < self.read_depth and nxt < self.nlines:
            last = min(self.nlines, nxt + size)
            self._ahead.append((nxt, last, self.reader.submit(
                parse_words, self.data, int(self.starts[nxt]), int(self.ends[last - 1]),
                self.starts[nxt:last])))
            nxt, size = last, _grown(size)

    def _drop_ahead(self) -> None:
        for *_, future in self._ahead:
            future.cancel()  # a read already running just ends unused
        self._ahead.clear()

    @property
    def nlines(self) -> int:
        return int(self.starts.shape[0])

    def text(self, k: int) -> str:
        """Line ``k`` (0-based) decoded, without its terminator."""
        return self.data[int(self.starts[k]) : int(self.ends[k])].decode(
            "utf-8", errors="surrogateescape")

    def too_long(self, k: int) -> int:
        """0 if LinuxCNC reads line ``k`` (0-based) whole, else the column (1-based,
        characters) of its first byte beyond :data:`~pkmcheck.gcode.rs274.LINE_BYTES_MAX`
        (its line end counted)."""
        a, b = int(self.starts[k]), int(self.ends[k])
        ended = b < len(self.data)  # a line feed (or a classic Mac CR) follows
        keep = LINE_BYTES_MAX - 1 if ended else LINE_BYTES_MAX
        if b - a <= keep:
            return 0
        return len(self.data[a : a + keep].decode("utf-8", errors="surrogateescape")) + 1

    def candidate(self, k: int) -> bool:
        """Whether line ``k`` has only bytes the fast path reads (one C-level pass)."""
        if not self.lf_lines:
            return False
        line = self.data[int(self.starts[k]) : int(self.ends[k])]
        if b"(" in line or b")" in line:  # comments: whether they are plain, the reader says
            line = _COMMENT.sub(b" ", line)
        return not line.translate(None, ALLOWED)

    @staticmethod
    def from_bytes(data: bytes) -> Source:
        """Line table of ``data`` (see :mod:`pkmcheck.gcode.lexer` for the line-end rule)."""
        n = len(data)
        if n and data.find(b"\n") < 0 and data.find(b"\r") >= 0:
            # classic Mac line ends: lines at CR, general path only; such files are rare
            cr = _positions(data, 13)
            ends = cr if cr[-1] == n - 1 else np.append(cr, n)
            starts = np.concatenate(([0], cr + 1))[: ends.shape[0]]
            return Source(data, starts.astype(np.int64), ends.astype(np.int64), False)
        ends = _positions(data, 10)
        if n and data[-1] != 10:  # a last line without its LF
            ends = np.append(ends, n)
        starts = np.empty_like(ends)
        if starts.shape[0]:
            starts[0] = 0
            np.add(ends[:-1], 1, out=starts[1:])
        return Source(data, starts, ends, True)


def _positions(data: bytes, byte: int) -> IntArray:
    """Offsets of ``byte`` in ``data``, found a block at a time (no array as long as the
    text is made)."""
    arr = np.frombuffer(data, dtype=np.uint8)
    block = 1 << 20
    found = []
    for k in range(0, arr.shape[0], block):
        hits = np.flatnonzero(arr[k : k + block] == byte)
        hits += k
        found.append(hits)
    return np.concatenate(found) if found else np.zeros(0, dtype=np.int64)


def _ffill(values: FloatArray, initial: float) -> FloatArray:
    """Forward-fill NaNs of ``values`` with the last value before them (or ``initial``)."""
    n = values.shape[0]
    if n == 0 or not np.isnan(values.min()):  # no NaN (min propagates one): CAM's X, Y, Z
        return values
    # each present value repeated up to the next one: G and F words are sparse, so this
    # is two to three times cheaper than a running maximum of indices over every line
    present = np.flatnonzero(~np.isnan(values))
    out = np.empty(n)
    if present.shape[0] == 0:
        out.fill(initial)
        return out
    head = int(present[0])
    out[:head] = initial
    out[head:] = np.repeat(values[present], np.diff(present, append=n))
    return out


def _arc_centres(table: FloatArray, mode: FloatArray, pos: FloatArray, arc_rows: IntArray,
                 lines_a: IntArray, st: State, sc: float) -> tuple[FloatArray, FloatArray,
                                                                     BoolArray]:
    """Centres (plane coordinates, mm) of the arcs at ``pos[arc_rows]``, and which fail
    LinuxCNC's checks (the same as :mod:`pkmcheck.gcode.arcs`, vectorized)."""
    ia, ib, _inn = PLANE_AXES[st.plane]
    la, lb = I_ + ia, I_ + ib
    s = pos[arc_rows]
    e = pos[arc_rows + 1]
    sa, sb = s[:, ia], s[:, ib]
    ea, eb = e[:, ia], e[:, ib]
    rv = table[lines_a, R] * sc
    use_r = ~np.isnan(rv)
    inch = sc != 1.0
    rtol = RADIUS_TOL_INCH_AS_MM if inch else RADIUS_TOL_MM
    ca = np.empty_like(sa)
    cb = np.empty_like(sb)
    fail = np.zeros(arc_rows.shape[0], dtype=bool)
    ij = ~use_r
    if np.any(ij):
        iv = table[lines_a[ij], la] * sc
        jv = table[lines_a[ij], lb] * sc
        iv = np.where(np.isnan(iv), 0.0, iv)
        jv = np.where(np.isnan(jv), 0.0, jv)
        if st.ijk_absolute:
            cai, cbi = iv, jv
        else:
            cai, cbi = sa[ij] + iv, sb[ij] + jv
        r1 = np.hypot(cai - sa[ij], cbi - sb[ij])
        r2 = np.hypot(cai - ea[ij], cbi - eb[ij])
        with np.errstate(invalid="ignore", divide="ignore"):
            abs_err = np.abs(r1 - r2)
            rel_err = abs_err / np.maximum(r1, r2)
            tol = ARC_TOL_INCH_AS_MM if inch else ARC_TOL_MM
            bad_ij = ~((r1 >= rtol) & (r2 >= rtol)) | (abs_err > 100 * tol) | (
                (rel_err > ARC_REL_TOL) & (abs_err > tol)) | ~np.isfinite(abs_err)
        ca[ij] = cai
        cb[ij] = cbi
        fail[ij] = bad_ij
    if np.any(use_r):
        radius = rv[use_r]
        sra, srb, era, erb = sa[use_r], sb[use_r], ea[use_r], eb[use_r]
        with np.errstate(invalid="ignore", divide="ignore"):
            same = (era == sra) & (erb == srb)
            absr = np.abs(radius)
            mid_a = (era + sra) / 2.0
            mid_b = (erb + srb) / 2.0
            half = np.hypot(mid_a - era, mid_b - erb)
            too_small = ~(half - absr <= rtol)
            half = np.where((absr == 0.0) | (half / absr > 1 - TINY), absr, half)
            cw = mode[lines_a[use_r]] == 2.0
            flip = (cw & (radius > 0)) | (~cw & (radius < 0))
            theta = np.arctan2(erb - srb, era - sra) + np.where(flip, -math.pi / 2,
                                                               math.pi / 2)
            turn2 = np.where(absr > 0, np.arcsin(np.minimum(half / absr, 1.0)), 0.0)
            offset = absr * np.cos(turn2)
            ca[use_r] = mid_a + offset * np.cos(theta)
            cb[use_r] = mid_b + offset * np.sin(theta)
            fail[use_r] = same | too_small | ~np.isfinite(ca[use_r]) | ~np.isfinite(
                cb[use_r])
    return ca, cb, fail

def run_fast(src: Source, first: int, st: State, out: MotionBuffer, notices: Notices,
             chunk: int, call_site: int = 0) -> tuple[int, int]:
    """Execute plain lines from ``first`` on; returns (next line, next chunk size).

    ``st`` is updated, the motions are appended to ``out`` (with ``call_site``).
    Returns ``first`` itself if the very first line is not plain (the caller runs it
    through the general path).
    """
    if (st.inverse_time or st.cutter_comp or st.tool_at is not None
            or st.rot[st.g5x_index] != 0.0
            or st.motion not in (-1, 0, 10, 20, 30)):
        return first, chunk
    last = min(src.nlines, first + chunk)
    if last <= first:
        return first, chunk
    nl = last - first
    table, bad = src.words(first, last)
    sc = st.scale
    # modal motion per line, 0..3 or -1
    gv = table[:, G]
    init_mode = float(st.motion // 10) if st.motion >= 0 else -1.0
    mode = _ffill(gv, init_mode)
    has_g = ~np.isnan(gv)
    has_x = ~np.isnan(table[:, X])
    has_y = ~np.isnan(table[:, Y])
    has_z = ~np.isnan(table[:, Z])
    axis = has_x | has_y | has_z
    moving = has_g | axis
    bad |= moving & (mode < 0)
    fv = table[:, F]
    bad |= fv < 0
    # an S word holds the motion queue (the task waits for the motion before it: see
    # interpreter/modes.py): the general path records the hold
    bad |= ~np.isnan(table[:, S])
    # a line LinuxCNC may refuse as too long goes to the general path, which says so
    bad |= src.ends[first:last] - src.starts[first:last] >= LINE_BYTES_MAX
    feed = _ffill(fv * sc if sc != 1.0 else fv, st.feed)
    is_arc = moving & (mode >= 2)
    bad |= moving & (mode >= 1) & (feed == 0.0)
    has_ijkr = ~np.isnan(table[:, I_:R + 1])
    bad |= np.any(has_ijkr, axis=1) & ~is_arc
    ia, ib, inn = PLANE_AXES[st.plane]
    has_r = has_ijkr[:, 3]
    has_a = has_ijkr[:, ia]
    has_b = has_ijkr[:, ib]
    has_in = has_a | has_b
    bad |= is_arc & (has_ijkr[:, inn] | (has_r & has_in) | ~(has_r | has_in))
    plane_axis = [has_x, has_y, has_z]
    bad |= is_arc & has_r & ~(plane_axis[ia] | plane_axis[ib])
    if st.ijk_absolute:
        bad |= is_arc & ~has_r & ~(has_a & has_b)

    def stop_at(mask: BoolArray) -> int:
        hits = np.flatnonzero(mask)
        return int(hits[0]) if hits.shape[0] else nl

    f = stop_at(bad)
    if f == nl:
        # the whole chunk is plain: the next call will most likely ask for the next chunk
        # (of the size returned below), read it meanwhile
        src.read_ahead(last, _grown(chunk))
    # positions; arcs are checked after, which may move the stop earlier
    while True:
        if f == 0:
            return first, max(MIN_CHUNK, chunk // 2)
        mv = np.flatnonzero(moving[:f])
        every = mv.shape[0] == f  # every line moves: columns are read as slices
        pos = np.empty((mv.shape[0] + 1, 3))
        pos[0] = st.pos
        for a, col in enumerate((X, Y, Z)):
            v = table[:f, col] if every else table[mv, col]
            if sc != 1.0:
                v = v * sc
            if st.incremental:
                d = np.where(np.isnan(v), 0.0, v)
                pos[1:, a] = np.cumsum(np.concatenate(([st.pos[a]], d)))[1:]
            else:
                pos[1:, a] = _ffill(v, st.pos[a])
        arc_rows = np.flatnonzero(is_arc[mv])
        if arc_rows.shape[0] == 0:
            break
        ca, cb, fail = _arc_centres(table, mode, pos, arc_rows, mv[arc_rows], st, sc)
        if np.any(fail):
            f = int(mv[arc_rows][np.flatnonzero(fail)[0]])
            continue
        break

    # --- outputs ----------------------------------------------------------------------------
    nm = mv.shape[0]
    g92 = st.g92
    o = st.g5x[st.g5x_index]
    t = st.tool_offset
    # machine = ((program + g92) + g5x) + tool, the order of State.to_machine; written
    # straight into the output arrays
    k0 = out.take(nm)
    k1 = k0 + nm
    A = out.arrays
    end: FloatArray = A["end"][k0:k1]  # type: ignore[assignment]
    np.add(pos[1:], np.asarray(g92), out=end)
    end += np.asarray(o)
    end += np.asarray(t)
    start = A["start"][k0:k1]
    if nm:
        start[0] = st.to_machine(st.pos)
        start[1:] = end[:-1]
    kind = A["kind"][k0:k1]
    np.minimum(mode[mv], 2.0, out=kind, casting="unsafe")
    center = A["center"][k0:k1]
    center.fill(np.nan)
    plane = A["plane"][k0:k1]
    plane.fill(0)
    direction = A["direction"][k0:k1]
    direction.fill(0)
    if arc_rows.shape[0]:
        cprog = pos[arc_rows].copy()
        cprog[:, ia] = ca
        cprog[:, ib] = cb
        center[arc_rows] = ((cprog + np.asarray(g92)) + np.asarray(o)) + np.asarray(t)
        plane[arc_rows] = st.plane
        direction[arc_rows] = np.where(mode[mv[arc_rows]] == 3.0, 1, -1)
    feed_out = A["feed"][k0:k1]
    np.copyto(feed_out, feed[mv])
    feed_out[kind == 0] = np.nan
    out.fill("turns", k0, k1, 0)
    out.fill("inverse_time", k0, k1, np.nan)
    out.fill("work_offset", k0, k1, np.asarray(st.offset()))
    np.add(mv, first + 1, out=A["line"][k0:k1])
    out.fill("xy_rotation", k0, k1, 0.0)
    out.fill("call_site", k0, k1, call_site)
    out.fill("path", k0, k1, st.path)
    # --- state after the run ----------------------------------------------------------------
    if nm:
        st.pos = [float(v) for v in pos[-1]]
        if st.first_motion_units is None:
            st.first_motion_units = st.units_name()
    st.feed = float(feed[f - 1])
    g_lines = np.flatnonzero(has_g[:f])
    if g_lines.shape[0]:
        st.motion = int(gv[g_lines[-1]]) * 10
        st.cycle_il_flag = False
    st.version += 1
    nxt = first + f
    grow = _grown(chunk) if f == nl else max(MIN_CHUNK, 2 * f)
    return nxt, grow
