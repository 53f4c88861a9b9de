"""Regenerate ``src/pkmcheck/kinematics/presets/NAME.zone.json``: the presets' useful zones.

The zone is a pure function of the machine's geometry (:func:`pkmcheck.zone.geometry_key`),
so the presets' zones are computed here once and shipped as data next to the presets,
each with the key it was computed for; :func:`pkmcheck.zone.useful_zone` uses a file only
when the key matches exactly. Run after changing a preset or the zone algorithm
(``tests/zone/test_zone_presets.py`` fails until then)::

    python scripts/gen_zone_presets.py
"""

from __future__ import annotations

import json
from pathlib import Path

from pkmcheck.kinematics.machine import PRESET_NAMES, preset
from pkmcheck.kinematics.morphologies import morphology
from pkmcheck.zone import compute_spatial_zone, compute_useful_zone, geometry_key, zone_to_record
from pkmcheck.zone.spatial import spatial_zone_to_record

OUT = Path(__file__).resolve().parents[1] / "src" / "pkmcheck" / "kinematics" / "presets"


def main() -> None:
    for name in PRESET_NAMES:
        machine = preset(name)
        key = geometry_key(machine)
        if morphology(machine.morphology).spatial:
            record = spatial_zone_to_record(compute_spatial_zone(key))
        else:
            record = zone_to_record(compute_useful_zone(key))
        data = {
            "generated_by": "scripts/gen_zone_presets.py (do not edit)",
            "geometry_key": key,
            "zone": record,
        }
        path = OUT / f"{name}.zone.json"
        path.write_text(json.dumps(data, separators=(",", ":")) + "\n", encoding="utf-8")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
