"""Helpers shared by the test suite: the rs274 reference and the brute-force oracle."""
