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
