"""The ``tasking`` command line: one module per verb (or group of verbs).

- :mod:`~tasking.cli.dispatch`: the parser of every verb and :func:`main`;
- :mod:`~tasking.cli.solve`: ``solve`` and its alias ``anytime``;
  :mod:`~tasking.cli.incumbent_watch`: its ``--incumbents``/``--stop-when``/``--supervise``;
- :mod:`~tasking.cli.stats`, :mod:`~tasking.cli.mission`, :mod:`~tasking.cli.assign`,
  :mod:`~tasking.cli.sim`, :mod:`~tasking.cli.events`, :mod:`~tasking.cli.console`;
- :mod:`~tasking.cli.net`: ``robot`` and ``supervise``;
- :mod:`~tasking.cli.common` (plan printing, file loading, exit codes) and
  :mod:`~tasking.cli.argtypes` (checked numbers), shared by the verbs.

This package and :mod:`tasking.console` are the only code that prints.
Exit codes: 0 success; 1 bad input, with one line naming the problem; 2 the
problem is infeasible (``solve``) or commands were refused (``assign``);
3 no plan within the limits or a solver error.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["EXIT_INFEASIBLE", "EXIT_INPUT", "EXIT_NO_PLAN", "EXIT_OK", "main"]

EXIT_OK, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_NO_PLAN = 0, 1, 2, 3


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI (:func:`tasking.cli.dispatch.main`); returns the exit code."""
    from tasking.cli.dispatch import main as run

    return run(argv)
