"""Write ``src/pkmcheck/validate/_checks.h`` from the checks' declaration.

The C kernel's margin rows and parameter order come from :mod:`pkmcheck.checks` and
:data:`pkmcheck.validate.layout.PARAMS`; run this after changing either (then reinstall,
``pip install -e .``, to rebuild the kernel). ``tests/validate/test_layout.py`` fails while
the checked-in header differs from what this writes.

    python scripts/gen_checks_header.py
"""

from __future__ import annotations

import sys

from pkmcheck.validate.layout import HEADER, c_header


def main() -> None:
    HEADER.write_text(c_header(), encoding="utf-8", newline="\n")
    sys.stdout.write(f"wrote {HEADER}\n")


if __name__ == "__main__":
    main()
