"""Moved to :mod:`tests.support.bruteforce`; kept so that imports of the old place still work."""

from tests.support.bruteforce import *  # noqa: F403
from tests.support.bruteforce import __all__  # noqa: F401
