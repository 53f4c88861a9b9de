"""Cutter radius compensation (G40, G41/G42, G41.1/G42.1), in one place.

- :mod:`~pkmcheck.gcode.compensation.commands`: what the interpreter runs for the
  compensation words of a block (the radius from the tool table or D, the side, the modal
  changes forbidden while it is on) and the one :class:`Compensator` it keeps from
  G41/G42 to G40;
- :mod:`~pkmcheck.gcode.compensation.compensator`: the geometry, exactly as LinuxCNC
  computes it (entry moves, corners, arcs grown or shrunk by the radius).

This file imports neither: a program without compensation never loads the geometry.
"""
