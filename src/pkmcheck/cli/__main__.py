"""``python -m pkmcheck.cli``: the same as the ``pkmcheck`` console script."""

import sys

from pkmcheck.cli.main import main

sys.exit(main())
