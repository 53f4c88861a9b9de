"""The ``pkmcheck`` command line, one module per command.

:mod:`~pkmcheck.cli.main` builds the parser and runs the console script; each command
module (:mod:`~pkmcheck.cli.validate`, :mod:`~pkmcheck.cli.motions`,
:mod:`~pkmcheck.cli.zone`, :mod:`~pkmcheck.cli.serve`) registers its sub-commands and
imports the library only when its command runs, so that ``pkmcheck --help`` and every
command start without loading what they do not use. :mod:`~pkmcheck.cli.common` holds
what the commands share (``--machine``, ``--tools``, ``X,Y,Z`` vectors, reading files).
"""
