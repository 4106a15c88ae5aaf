"""The library's error hierarchy: bad input, unsupported input, missing extras.

- :class:`InputError` (a :class:`ValueError`): the caller's data or options
  are wrong; the message names the field.  The CLI reports exactly this
  class (and :class:`MissingExtraError`) as one line with exit code 1; any
  other exception is a bug and keeps its traceback.  The validation errors
  of the library subclass it: :class:`tasking.instance.InstanceError`,
  :class:`tasking.commands.CommandError`, ``EventError``, ``QueryError``,
  ``NetError``, ``PeerError``, ...
- :class:`UnsupportedError` (an :class:`InputError`): valid input that the
  chosen method cannot honour (:class:`UnsupportedCommandError`,
  :class:`tasking.constraints.UnsupportedConstraintError`); another method can.
- :class:`MissingExtraError`: an optional dependency is not installed; the
  message says which ``pip install 'tasking[EXTRA]'`` provides it.  Its
  subclasses keep the built-in base they had (``BackendUnavailableError`` is
  still a :class:`RuntimeError`, ``McapUnavailableError`` an
  :class:`ImportError`, ...), so existing ``except`` clauses still match.

``formulations`` never imports ``tasking``, so its own errors
(``CostModelError``, ``RequirementFormError``) stay plain ``ValueError``;
``tasking`` validates its input before it reaches them.

This module imports nothing from the library: every layer may use it.
"""

from __future__ import annotations

__all__ = [
    "InputError",
    "MissingExtraError",
    "PlotUnavailableError",
    "TaskingError",
    "UnsupportedCommandError",
    "UnsupportedError",
]


class TaskingError(Exception):
    """Base of the errors this library raises on purpose."""


class InputError(TaskingError, ValueError):
    """Bad input (data, file or option); the message names what is wrong.

    A :class:`ValueError` for compatibility with code that caught that.
    """


class UnsupportedError(InputError):
    """Valid input that the chosen method cannot honour; the message names it (and what can)."""


class UnsupportedCommandError(UnsupportedError):
    """A hard command the chosen method (e.g. the local search) cannot honour, named in the message."""


class MissingExtraError(TaskingError):
    """An optional dependency is not installed; the message names the extra that provides it.

    Subclasses add the built-in base they had before this hierarchy
    (:class:`RuntimeError` or :class:`ImportError`).
    """


class PlotUnavailableError(MissingExtraError, ImportError):
    """matplotlib, needed for PNG rendering, is not installed (extra ``tasking[plot]``)."""
