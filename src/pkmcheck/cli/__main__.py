"""``python -m pkmcheck.cli``: the same as the ``pkmcheck`` console script."""

from pkmcheck.cli.main import run

run()
