"""RS274/NGC tables and tolerances, as LinuxCNC 2.9 defines them.

G codes are kept as ``round(10 * value)`` (G38.2 is 382). The modal groups are those of
``interp_array.cc``; the tolerances those of ``interp_internal.hh``.
"""

from __future__ import annotations

import math

__all__ = [
    "ARC_REL_TOL",
    "ARC_TOL_INCH_AS_MM",
    "ARC_TOL_MM",
    "AXES",
    "CYCLE_G",
    "G83_RAPID_DELTA_MM",
    "GROUP_OF_G",
    "GROUP_OF_M",
    "MAX_ERRORS",
    "MAX_MOTIONS_PER_BLOCK",
    "MAX_TURNS",
    "MM_PER_INCH",
    "MOTION_G",
    "NAN",
    "PROBE_G",
    "RADIUS_TOL_INCH_AS_MM",
    "RADIUS_TOL_MM",
    "TINY",
    "UNSUPPORTED_G",
]

MAX_ERRORS = 100
MM_PER_INCH = 25.4
NAN = math.nan

#: interp_internal.hh: CENTER_ARC_RADIUS_TOLERANCE_{MM,INCH} = 2 * 0.01 * sqrt(2) mm /
#: 2 * 0.001 * sqrt(2) in, the allowed difference of start and end radius.
ARC_TOL_MM = 2 * 0.01 * math.sqrt(2)
ARC_TOL_INCH_AS_MM = 2 * 0.001 * math.sqrt(2) * MM_PER_INCH
#: interp_internal.hh: SPIRAL_RELATIVE_TOLERANCE.
ARC_REL_TOL = 0.001
#: interp_internal.hh: RADIUS_TOLERANCE_INCH = 0.00005, RADIUS_TOLERANCE_MM = 0.00127:
#: smaller radii are "zero-radius arcs"; also the slack of R-format arcs.
RADIUS_TOL_MM = 0.00005 * MM_PER_INCH
RADIUS_TOL_INCH_AS_MM = 0.00005 * MM_PER_INCH
#: interp_internal.hh LINELEN = 255: read_text's fgets reads at most 254 bytes, and a line
#: whose bytes with its line feed reach that is refused ("Command too long"): at most 252
#: bytes before a line feed (a CR of a CRLF counts), 253 in a last line without one.
LINE_BYTES_MAX = 253
LINE_TOO_LONG = ("line too long: LinuxCNC reads at most 252 characters before a line's end "
                 "(253 in a last line without one) and refuses longer lines ('Command too long')")
#: What LinuxCNC drops inside a line (close_and_downcase: blanks and tabs; a CR is read as
#: a blank too, measured with rs274).
LINE_BLANKS = " \t\r"
#: What read_text strips from the end of a line: C's isspace (a vertical tab or a form
#: feed is refused anywhere else, "Bad character used").
LINE_TRAILING = " \t\r\n\v\f"
#: interp_internal.hh: TINY, for arc_data_r.
TINY = 1e-12
#: interp_internal.hh: G83_RAPID_DELTA = 0.010 in; G73/G83 back off this much.
G83_RAPID_DELTA_MM = 0.010 * MM_PER_INCH
#: No single block may make more motions than this (canned cycles with huge L or tiny Q).
MAX_MOTIONS_PER_BLOCK = 100_000
#: Largest P (turns) accepted for an arc: LinuxCNC rounds P to a C int.
MAX_TURNS = 2**31 - 1

# G codes, as round(10 * value).
MOTION_G = {0, 10, 20, 30, 50, 51, 52, 330, 331, 382, 383, 384, 385, 730, 800, 810, 820, 830,
            840, 850, 860, 870, 880, 890}
#: G38.2-G38.5: straight probe moves.
PROBE_G = frozenset((382, 383, 384, 385))
CYCLE_G = {730, 810, 820, 830, 840, 850, 860, 870, 880, 890}
GROUP_OF_G: dict[int, int] = {}
for _g in (0, 10, 20, 30, 330, 331, 382, 383, 384, 385, 730, 760, 800, 810, 820, 830, 840,
           850, 860, 870, 880, 890, 50, 51, 52, 740):
    GROUP_OF_G[_g] = 1
# G5.3 ends a NURBS block: group 0 in LinuxCNC (convert_modal_0), not a motion
for _g in (40, 53, 100, 280, 281, 300, 301, 520, 530, 920, 921, 922, 923):
    GROUP_OF_G[_g] = 0
for _g in (170, 180, 190, 171, 181, 191):
    GROUP_OF_G[_g] = 2
for _g in (900, 910):
    GROUP_OF_G[_g] = 3
for _g in (901, 911):
    GROUP_OF_G[_g] = 4
for _g in (930, 940, 950):
    GROUP_OF_G[_g] = 5
for _g in (200, 210):
    GROUP_OF_G[_g] = 6
for _g in (400, 410, 411, 420, 421):
    GROUP_OF_G[_g] = 7
for _g in (430, 431, 432, 490):
    GROUP_OF_G[_g] = 8
for _g in (980, 990):
    GROUP_OF_G[_g] = 10
for _g in (540, 550, 560, 570, 580, 590, 591, 592, 593):
    GROUP_OF_G[_g] = 12
for _g in (610, 611, 640):
    GROUP_OF_G[_g] = 13
for _g in (960, 970):
    GROUP_OF_G[_g] = 14
for _g in (70, 80):
    GROUP_OF_G[_g] = 15
for _g in (150, 160):
    GROUP_OF_G[_g] = 16

#: Why lathe codes are refused: the machines pkmcheck checks are mills.
_MILL = "this machine is a mill"
#: G codes pkmcheck refuses (code x 10 -> the reason, said at the code's column).
UNSUPPORTED_G: dict[int, str] = {
    70: f"G7 lathe diameter mode: {_MILL}",
    80: f"G8 lathe radius mode: {_MILL}",
    700: f"G70 lathe cycle (finishing): {_MILL}",
    710: f"G71 lathe cycle (roughing): {_MILL}",
    711: f"G71.1 lathe cycle (roughing): {_MILL}",
    712: f"G71.2 lathe cycle (roughing): {_MILL}",
    720: f"G72 lathe cycle (facing): {_MILL}",
    721: f"G72.1 lathe cycle (facing): {_MILL}",
    722: f"G72.2 lathe cycle (facing): {_MILL}",
    150: "G15 polar coordinates are not supported",
    160: "G16 polar coordinates are not supported",
    171: "G17.1 UV plane is not supported (the machine has X, Y, Z only)",
    181: "G18.1 WU plane is not supported (the machine has X, Y, Z only)",
    191: "G19.1 VW plane is not supported (the machine has X, Y, Z only)",
    740: "G74 left-hand tapping cycle is not supported",
    760: f"G76 lathe cycle (threading): {_MILL}",
    950: "G95 feed per revolution is not supported",
}

# M codes: LinuxCNC's modal groups (interp_array.cc, _ems).
GROUP_OF_M: dict[int, int] = {0: 4, 1: 4, 2: 4, 30: 4, 60: 4, 6: 6, 61: 6, 3: 7, 4: 7, 5: 7,
                              19: 7, 70: 7, 71: 7, 72: 7, 73: 7, 7: 8, 8: 8, 9: 8, 48: 9,
                              49: 9, 50: 9, 51: 9, 52: 9, 53: 9, 62: 5, 63: 5, 64: 5, 65: 5,
                              66: 5, 67: 5, 68: 5}

AXES = "xyz"
