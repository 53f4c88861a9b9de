"""pkmcheck: certified toolpath validation for planar parallel XY tables."""

__version__ = "0.1.0"
