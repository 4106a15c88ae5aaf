"""Lazy public attributes for a package (PEP 562), written once for every package that uses them.

A package lists where each public name lives; :func:`lazy_attributes` gives it the module-level
``__getattr__`` and ``__dir__`` that import a name's home module on first use and cache the value in
the package, so ``import tasking`` costs nothing until a name is used.  Old names can be kept as
deprecated aliases, which warn and resolve to their new name.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(
    package: str,
    homes: Mapping[str, str],
    public: Sequence[str],
    deprecated: Mapping[str, tuple[str, str]] | None = None,
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``; it must already be in ``sys.modules`` when a name is first used.
    homes : mapping of str to str
        Public name -> the module that defines it (absolute dotted path).
    public : sequence of str
        The package's ``__all__`` (listed by ``dir()`` before first use).
    deprecated : mapping of str to (str, str), optional
        Old name -> (new name, why), resolved to the new name with a ``DeprecationWarning``.

    Returns
    -------
    (callable, callable)
        ``__getattr__`` (raises ``AttributeError`` naming the package for an unknown name) and
        ``__dir__``.
    """
    old = dict(deprecated or {})

    def getattr_(name: str) -> Any:
        if name in old:
            new, why = old[name]
            warnings.warn(
                f"{package}.{name} is deprecated: use {new} ({why})", DeprecationWarning, stacklevel=2
            )
            return getattr_(new)
        home = homes.get(name)
        if home is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(home), name)
        setattr(sys.modules[package], name, value)  # later lookups do not come here
        return value

    def dir_() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(public))

    return getattr_, dir_
