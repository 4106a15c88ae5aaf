"""Re-export shim: the brute-force reference moved to :mod:`tasking.testing.brute_force`."""

from tasking.testing.brute_force import *  # noqa: F403
from tasking.testing.brute_force import __all__  # noqa: F401
