"""Argument types shared by the CLI subcommands: numbers checked with one-line messages."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["integer", "number"]


def integer(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {v}")
        return v

    return parse


def number(low: float, *, strict: bool) -> Callable[[str], float]:
    """An argparse type: a finite number > ``low`` (``strict``) or >= ``low``."""
    want = f"a finite number {'>' if strict else '>='} {low:g}"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {want}, got {text!r}") from None
        if math.isnan(v) or math.isinf(v) or v < low or (strict and v == low):
            raise argparse.ArgumentTypeError(f"expected {want}, got {text}")
        return v

    return parse
