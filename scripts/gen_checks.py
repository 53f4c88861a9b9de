"""Write ``src/pkmcheck/validate/_checks.h`` and ``service/static/checks.js`` from the
checks' declaration.

The C kernel's margin rows and parameter order come from :mod:`pkmcheck.checks` and
:data:`pkmcheck.validate.layout.PARAMS`; run this after changing either (then reinstall,
``pip install -e .``, to rebuild the kernel). ``tests/validate/test_layout.py`` fails while
the checked-in files differ from what this writes.

    python scripts/gen_checks.py
"""

from __future__ import annotations

import sys
from pathlib import Path

from pkmcheck.checks import page_table
from pkmcheck.validate.layout import HEADER, c_header

#: The page's table of the checks.
PAGE_TABLE = Path(__file__).resolve().parents[1] / "service" / "static" / "checks.js"


def main() -> None:
    for path, text in ((HEADER, c_header()), (PAGE_TABLE, page_table())):
        path.write_text(text, encoding="utf-8", newline="\n")
        sys.stdout.write(f"wrote {path}\n")


if __name__ == "__main__":
    main()
