"""Moved to :mod:`tests.support.rs274`; kept so that imports of the old place still work."""

from tests.support.rs274 import *  # noqa: F403
from tests.support.rs274 import __all__  # noqa: F401
