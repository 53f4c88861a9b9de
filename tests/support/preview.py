"""LinuxCNC's own preview interpreter (the ``gcode`` module of linuxcnc-uspace, which its
AXIS display uses) as a reference for the points of a NURBS curve.

Its canon turns a G5.2/G5.3 block into straight feeds through the curve's points at
knot parameters ``u = i·u_max/div`` (``div`` 15 per control point; ``u`` accumulated by
repeated addition, as its ``NURBS_FEED`` does), computed by LinuxCNC's own B-spline
functions, and reports every point in inches as a double: no printed rounding. The
module belongs to the system's Python (``/usr/bin/python3``), so it runs in a
subprocess with a small canon of our own that records the feeds.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

from tests.support.references import require

__all__ = ["SYSTEM_PYTHON", "available", "preview_feeds", "require_preview"]

SYSTEM_PYTHON = "/usr/bin/python3"
_MODULE_DIR = "/usr/lib/python3/dist-packages"

#: The subprocess (argv: the program, the module's folder): a canon recording straight
#: moves (kind, line, x, y, z in inches); every other canon call is accepted and ignored.
_SCRIPT = r"""
import json, sys
sys.path.append(sys.argv[2])
import gcode

class Canon:
    parameter_file = ""
    def __init__(self):
        self.moves, self.line = [], 0
    def __getattr__(self, name):
        return lambda *args, **kw: None
    def next_line(self, state):
        self.line = state.sequence_number
    def straight_feed(self, *a):
        self.moves.append(("feed", self.line, a[0], a[1], a[2]))
    def straight_traverse(self, *a):
        self.moves.append(("rapid", self.line, a[0], a[1], a[2]))
    def get_external_angular_units(self): return 1.0
    def get_external_length_units(self): return 1.0
    def get_axis_mask(self): return 7
    def get_block_delete(self): return 0
    def check_abort(self): return False
    def get_tool(self, idx): return (idx, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)

canon = Canon()
result = gcode.parse(sys.argv[1], canon, "", "")
json.dump({"result": list(result), "moves": canon.moves}, sys.stdout)
"""


def available() -> bool:
    """Whether LinuxCNC's preview module can be run here."""
    return os.path.exists(SYSTEM_PYTHON) and any(
        p.name.startswith("gcode.") for p in Path(_MODULE_DIR).glob("gcode.*.so"))


def require_preview() -> None:
    """Skip (locally) or fail (in CI) when the module is not installed."""
    require(available(), "LinuxCNC's gcode preview module", "apt-get install linuxcnc-uspace")


def preview_feeds(program: str) -> list[tuple[str, int, float, float, float]]:
    """The straight moves LinuxCNC's preview makes of ``program``: (``"feed"`` or
    ``"rapid"``, its 0-based line, X, Y, Z in mm)."""
    with tempfile.TemporaryDirectory(prefix="preview-") as tmp:
        path = Path(tmp) / "p.ngc"
        path.write_text(program)
        proc = subprocess.run([SYSTEM_PYTHON, "-c", _SCRIPT, str(path), _MODULE_DIR], cwd=tmp,
                              env=dict(os.environ, HOME=tmp), capture_output=True,
                              timeout=60, check=True)
    out = json.loads(proc.stdout)
    return [(k, int(line), 25.4 * x, 25.4 * y, 25.4 * z) for k, line, x, y, z in out["moves"]]
