"""The machines the service knows by name: the presets and ``PKMCHECK_MACHINES_DIR``.

A file ``NAME.json`` or ``NAME.toml`` in that folder is served as machine ``NAME``. The
catalog is read once at start-up (restart to pick up new files); a bad file stops the
start-up with its name and field, rather than being skipped without a word.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pkmcheck.errors import MachineError
from pkmcheck.kinematics import PRESET_NAMES, MachineDescription, load_machine, preset

__all__ = ["CatalogEntry", "MachineCatalog"]


@dataclass(frozen=True)
class CatalogEntry:
    """One named machine and where it comes from."""

    name: str
    description: MachineDescription
    source: Literal["builtin", "file"]


class MachineCatalog:
    """Named machines, presets first, then the files of ``machines_dir`` by name."""

    def __init__(self, machines_dir: Path | None = None) -> None:
        self.entries: dict[str, CatalogEntry] = {
            name: CatalogEntry(name, preset(name), "builtin") for name in PRESET_NAMES
        }
        if machines_dir is None:
            return
        if not machines_dir.is_dir():
            raise MachineError(
                "", "PKMCHECK_MACHINES_DIR is not a folder", source=str(machines_dir)
            )
        for path in sorted(machines_dir.iterdir()):
            if path.suffix.lower() not in (".json", ".toml") or not path.is_file():
                continue
            name = path.stem
            if name in self.entries:
                raise MachineError(
                    "", f"the name {name!r} is taken by a built-in machine", source=str(path)
                )
            self.entries[name] = CatalogEntry(name, load_machine(path), "file")

    def get(self, name: str) -> CatalogEntry | None:
        """The entry named ``name``, or ``None``."""
        return self.entries.get(name)

    def worker_config(self) -> dict[str, Any]:
        """The machines as JSON data, for the worker processes' initializer."""
        return {name: e.description.model_dump(mode="json") for name, e in self.entries.items()}
