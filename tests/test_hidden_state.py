"""No hidden global state: the HiGHS scheduler, declared callback protocols, matplotlib untouched."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import scipy.sparse as sp

from formulations.model import MilpModel
from tasking.plan import Status
from tasking.planning.backends import SolveOptions
from tasking.planning.backends.base import CallbackGuard, PollingCallback
from tasking.planning.milp import SupervisedCallback


def _knapsack() -> MilpModel:
    """max 5a + 4b + 3c s.t. 2a + 3b + c <= 4, binaries: optimum a, c (objective -8 as a minimum)."""
    return MilpModel(
        c=np.array([-5.0, -4.0, -3.0]),
        offset=0.0,
        A=sp.csr_matrix(np.array([[2.0, 3.0, 1.0]])),
        row_lo=np.array([-np.inf]),
        row_hi=np.array([4.0]),
        col_lo=np.zeros(3),
        col_hi=np.ones(3),
        integrality=np.ones(3, dtype=bool),
        col_blocks=(),
        row_blocks=(),
    )


def test_highs_solves_with_changing_thread_counts_across_backend_instances():
    from tasking.planning.backends.highs import HighsBackend

    model = _knapsack()
    first, second = HighsBackend(), HighsBackend()
    # the process's scheduler keeps the first count; a new backend instance knows nothing of it,
    # so the count must be asked of HiGHS (a per-instance memory alone would get kError here)
    for backend, threads in ((first, 1), (second, 2), (first, 2), (second, 1), (HighsBackend(), 2)):
        res = backend.solve(model, SolveOptions(threads=threads, presolve_stats=False))
        assert res.status is Status.OPTIMAL and res.objective == pytest.approx(-8.0), (threads, res.message)


def test_highs_module_holds_no_mutable_state():
    import tasking.planning.backends.highs as highs

    assert not [
        k for k, v in vars(highs).items() if isinstance(v, list | dict | set) and not k.startswith("__")
    ]


class _Polled:
    def __init__(self, answer: bool) -> None:
        self.answer, self.polls = answer, 0

    def __call__(self, inc: object) -> bool:
        return False

    def poll(self) -> bool:
        self.polls += 1
        return self.answer


def test_a_polling_callback_is_polled_and_a_plain_function_is_not():
    polled = _Polled(True)
    assert isinstance(polled, PollingCallback)
    assert CallbackGuard(polled).should_stop() and polled.polls == 1
    assert not isinstance(lambda inc: None, PollingCallback)
    assert not CallbackGuard(lambda inc: None).should_stop()


def test_the_supervisors_are_supervised_callbacks():
    from tasking.cli.incumbent_watch import SolveWatch

    assert isinstance(SolveWatch(), SupervisedCallback) and isinstance(SolveWatch(), PollingCallback)
    assert not isinstance(_Polled(False), SupervisedCallback)  # no ``chosen``


def test_rendering_an_arena_leaves_matplotlib_as_it_was():
    pytest.importorskip("matplotlib")
    code = textwrap.dedent(
        """
        import sys
        import matplotlib
        matplotlib.use("svg")
        from pathlib import Path
        from tasking.arena import load_arena, render_arena
        arena = load_arena(Path("instances/arenas/robocup2009.txt"))
        png = render_arena(arena)
        print(png[:4] == b"\\x89PNG", matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
        """
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert res.stdout.split() == ["True", "svg", "False"], res.stdout + res.stderr
