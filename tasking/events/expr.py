"""Small, safe arithmetic expressions over an event's parameters.

Used where a definition needs a value computed from an event: the timespan
of a sequence derived from the velocity in its first event
(``"0.75 / max(velocity, 0.05)"``), the condition of a filter
(``"count == 3 and own > opponent"``), a computed parameter
(``"stable / unstable if unstable > 0 else None"``).

The source is parsed once with :mod:`ast` and compiled into closures; only
numbers, ``True``/``False``/``None``, parameter names, arithmetic
(``+ - * / // % **``), comparisons, ``and``/``or``/``not``, ``x if c else y``
and the functions ``abs min max sqrt floor ceil round`` are allowed. Nothing
is passed to :func:`eval`.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from tasking.events.errors import EventError

__all__ = ["Expression"]

_Fn = Callable[[Mapping[str, Any]], Any]

_BIN: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
    ast.Pow: operator.pow,
}
_CMP: dict[type[ast.cmpop], Callable[[Any, Any], Any]] = {
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
}
_FUNCS: dict[str, Callable[..., Any]] = {
    "abs": abs,
    "min": min,
    "max": max,
    "sqrt": math.sqrt,
    "floor": math.floor,
    "ceil": math.ceil,
    "round": round,
}


class _UnknownNameError(Exception):
    def __init__(self, name: str) -> None:
        self.name = name


def _compile(node: ast.AST, names: set[str]) -> _Fn:
    if isinstance(node, ast.Expression):
        return _compile(node.body, names)
    if isinstance(node, ast.Constant):
        v = node.value
        if v is not None and (isinstance(v, str | bytes | complex) or v is Ellipsis):
            raise ValueError(f"constant {v!r} is not allowed")
        return lambda env: v
    if isinstance(node, ast.Name):
        key = node.id
        names.add(key)

        def name(env: Mapping[str, Any]) -> Any:
            try:
                return env[key]
            except KeyError:
                raise _UnknownNameError(key) from None

        return name
    if isinstance(node, ast.BinOp):
        bin_fn = _BIN.get(type(node.op))
        if bin_fn is None:
            raise ValueError(f"operator {type(node.op).__name__} is not allowed")
        op_fn: Callable[[Any, Any], Any] = bin_fn
        a, b = _compile(node.left, names), _compile(node.right, names)
        return lambda env: op_fn(a(env), b(env))
    if isinstance(node, ast.UnaryOp):
        x = _compile(node.operand, names)
        if isinstance(node.op, ast.USub):
            return lambda env: -x(env)
        if isinstance(node.op, ast.UAdd):
            return lambda env: +x(env)
        if isinstance(node.op, ast.Not):
            return lambda env: not x(env)
        raise ValueError(f"operator {type(node.op).__name__} is not allowed")
    if isinstance(node, ast.BoolOp):
        parts = [_compile(v, names) for v in node.values]
        if isinstance(node.op, ast.And):

            def all_(env: Mapping[str, Any]) -> Any:
                out: Any = True
                for p in parts:
                    out = p(env)
                    if not out:
                        return out
                return out

            return all_

        def any_(env: Mapping[str, Any]) -> Any:
            out: Any = False
            for p in parts:
                out = p(env)
                if out:
                    return out
            return out

        return any_
    if isinstance(node, ast.Compare):
        first = _compile(node.left, names)
        ops = []
        for op, comp in zip(node.ops, node.comparators, strict=True):
            fn = _CMP.get(type(op))
            if fn is None:
                raise ValueError(f"comparison {type(op).__name__} is not allowed")
            ops.append((fn, _compile(comp, names)))

        def compare(env: Mapping[str, Any]) -> bool:
            left = first(env)
            for fn, right in ops:
                r = right(env)
                if not fn(left, r):
                    return False
                left = r
            return True

        return compare
    if isinstance(node, ast.IfExp):
        test, yes, no = (_compile(n, names) for n in (node.test, node.body, node.orelse))
        return lambda env: yes(env) if test(env) else no(env)
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in _FUNCS or node.keywords:
            what = node.func.id if isinstance(node.func, ast.Name) else "this call"
            raise ValueError(f"{what}() is not allowed (functions: {', '.join(sorted(_FUNCS))})")
        f = _FUNCS[node.func.id]
        args = [_compile(a, names) for a in node.args]
        return lambda env: f(*(a(env) for a in args))
    raise ValueError(f"{type(node).__name__} is not allowed")


@dataclass(frozen=True)
class Expression:
    """A compiled expression; ``names`` are the parameters it reads.

    Parameters
    ----------
    source : str
        The expression text, e.g. ``"0.75 / max(velocity, 0.05)"``.

    Raises
    ------
    EventError
        If the text does not parse or uses something not allowed (field ``expression``).
    """

    source: str
    names: frozenset[str] = field(init=False, compare=False)
    _fn: _Fn = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.source, str) or not self.source.strip():
            raise EventError("expression", f"must be a non-empty string, got {self.source!r}")
        try:
            tree = ast.parse(self.source.strip(), mode="eval")
        except SyntaxError as exc:
            raise EventError("expression", f"{self.source!r} does not parse ({exc.msg})") from None
        names: set[str] = set()
        try:
            fn = _compile(tree, names)
        except ValueError as exc:
            raise EventError("expression", f"{self.source!r}: {exc}") from None
        object.__setattr__(self, "names", frozenset(names))
        object.__setattr__(self, "_fn", fn)

    def evaluate(self, env: Mapping[str, Any], where: str = "expression") -> Any:
        """The value for the parameters ``env``.

        Raises
        ------
        EventError
            Naming ``where`` if a name is not in ``env`` or the arithmetic fails.
        """
        try:
            return self._fn(env)
        except _UnknownNameError as exc:
            raise EventError(where, f"{self.source!r}: the event has no parameter {exc.name!r}") from None
        except (ArithmeticError, TypeError, ValueError) as exc:
            raise EventError(where, f"{self.source!r} failed: {exc}") from None

    def number(self, env: Mapping[str, Any], where: str = "expression") -> float:
        """The value as a finite float (bools refused)."""
        v = self.evaluate(env, where)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise EventError(where, f"{self.source!r} gave {v!r}, not a finite number")
        return float(v)
