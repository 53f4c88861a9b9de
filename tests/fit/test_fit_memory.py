"""The fit's memory is bounded by the program and capped grids, not by the machine's
size: the isotropic design scaled up to 50 times takes about what it takes at scale 1."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

#: Measured in a process of its own: its peak resident memory (MiB) and the answer.
_SCRIPT = """
import json, resource, sys
from pkmcheck.fit import fit_program
from pkmcheck.kinematics import machine_from_mapping
k = float(sys.argv[1])
d = json.loads(sys.argv[2])
for leg in d["legs"]:
    leg["length"] *= k
    leg["rail_origin"] = [v * k for v in leg["rail_origin"]]
machine = machine_from_mapping(d, name="scaled")
r = fit_program("G21 G90\\nG0 X0 Y0\\nG1 X20 Y10 F500\\nM2\\n", machine)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"peak_mb": peak, "fits": r.fits, "margin": r.margin_mm}))
"""


def _fit_at_scale(k: float) -> dict[str, float]:
    design = json.loads((REPO / "src/pkmcheck/kinematics/presets/isotropic.json").read_text())
    design["name"] = f"isotropic-x{k:g}"
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(k), json.dumps(design)],
                          capture_output=True, text=True, timeout=300, check=True, cwd=REPO)
    result: dict[str, float] = json.loads(proc.stdout)
    return result


def test_fit_memory_does_not_grow_with_the_machine() -> None:
    at_1, at_50 = _fit_at_scale(1.0), _fit_at_scale(50.0)
    assert at_1["fits"] and at_50["fits"]
    # the margin grows with the machine: the part sits in a zone 50 times as large
    assert at_50["margin"] > 20.0 * at_1["margin"]
    # 2,147 MB at scale 50 against 374 at scale 1 when the fine window had no cap
    assert at_50["peak_mb"] < at_1["peak_mb"] + 150.0, (at_1, at_50)
