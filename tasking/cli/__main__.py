"""``python -m tasking.cli``: the ``tasking`` command."""

import sys

from tasking.cli import main

sys.exit(main())
