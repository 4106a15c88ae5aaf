"""Make the test helpers (``brute_force``, ``strategies``) importable in every import mode."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

from hypothesis import Phase, settings

# CI runs derandomized (the same examples every run): HYPOTHESIS_PROFILE=ci, or CI set
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
# mutation testing (bench/mutation.py sets HYPOTHESIS_PROFILE=mutation): fewer examples, the same
# ones every run, and no shrinking -- a mutant is killed by the first failing example, unshrunk
settings.register_profile(
    "mutation",
    max_examples=25,
    phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.target),
    deadline=None,
    derandomize=True,
    database=None,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "default"))
MUTATION_MAX_EXAMPLES = 25


def pytest_collection_modifyitems(items: list[Any]) -> None:
    """Under the ``mutation`` profile only: cap the tests' own ``max_examples`` at 25 as well.

    A surviving mutant runs every example of every test that reaches it; a test's explicit
    ``@settings(max_examples=300)`` would otherwise override the profile.  No effect otherwise.
    """
    if os.environ.get("HYPOTHESIS_PROFILE") != "mutation":
        return
    for item in items:
        fn = getattr(item, "obj", None)
        own = getattr(fn, "_hypothesis_internal_use_settings", None)
        if own is not None and own.max_examples > MUTATION_MAX_EXAMPLES:
            fn._hypothesis_internal_use_settings = settings(own, max_examples=MUTATION_MAX_EXAMPLES)  # type: ignore[union-attr]


_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)


def _reject_constant(name: str) -> object:
    raise ValueError(f"not strict JSON: {name}")


def strict_json(text: str) -> Any:
    """``json.loads`` that rejects NaN and Infinity (Python's json accepts them; JSON does not).

    Every ``--json`` output the tests read goes through it: ``from conftest import strict_json``.
    """
    return json.loads(text, parse_constant=_reject_constant)
