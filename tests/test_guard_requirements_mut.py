"""What `formulations/requirements.py` promises beyond a plan's optimum (issue 19, preset `requirements`).

`test_guard_requirements.py` and the files it builds on check that each requirement kind binds on
the planners, which fix the columns hard requirements rule out (`fix_columns`) and skip the
dominance speed-up for tasks a requirement touches.  That hides the rows themselves and the hooks.
Here, with HiGHS and CP-SAT where a solve is needed (CP-SAT cases skipped without OR-Tools):

- the hooks of every kind as their docstrings state them (`touched`, `blocked`, `symmetric`,
  `needs_timing`, `needs_positions`, `precedences`), `touched_tasks`, `precedence_arrays`,
  `supported_forms`, and `dominant_tasks` against the rule of its docstring written out here;
- the row blocks each kind adds: named by its equation, with its axes and shape, labelled with the
  command, slack columns on the constraint rows only (the names show in model files and in
  ``_describe_row`` explanations);
- the exact model *without* column fixing (`ExactFormulation(fix_columns=False)`) and the thesis
  model (no column fixing at all) against brute force, so that each row must do its work alone;
- each kind with slack (a requirement object handed over as it is) priced as brute force prices it;
- the MILP form's range checks.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from test_guard_commands import Routes, all_routes, instance
from test_guard_requirements import Given  # hands the model one requirement object as it is

from formulations.exact import ExactFormulation
from formulations.model import ProblemArrays
from formulations.requirements import (
    AssignReq,
    DifferentRobotsReq,
    ExcludeReq,
    ForbidReq,
    GroupReq,
    LinearReq,
    PrecedeReq,
    Requirement,
    RouteLimitReq,
    SameRobotReq,
    Term,
    dominant_tasks,
    precedence_arrays,
    supported_forms,
    touched_tasks,
)
from tasking import Instance, solve
from tasking.plan import Evaluation, Status, evaluate
from tasking.planning.backends import SolveOptions, get_backend

HAS_CPSAT = importlib.util.find_spec("ortools") is not None
OPTIONS = SolveOptions(presolve_stats=False)
I64 = np.int64


def _a(*v: int) -> np.ndarray:
    return np.array(v, dtype=I64)


# --------------------------------------------------------------------------------------- hooks


def _kinds() -> list[Requirement]:
    """One requirement of each kind on 3 robots and 5 tasks, with what its hooks must say below."""
    return [
        AssignReq("as", task=2, robots=(0, 1)),
        AssignReq("ad", task=3, robots=(0, 1, 2), deadline=4.0),
        AssignReq("aw", task=1, robots=(2,), within_first=2),
        ForbidReq("fo", robots=_a(0, 2), tasks=_a(1, 4)),
        GroupReq("gr", tasks=(0, 1, 3), min_tasks=2),
        ExcludeReq("ex", robots=_a(1, 2), a=_a(0, 3), b=_a(2, 4)),
        PrecedeReq("pr", before=4, after=1, lag=2.5),
        SameRobotReq("sr", tasks=(0, 4)),
        DifferentRobotsReq("dr", tasks=(1, 2, 3)),
        RouteLimitReq("rl", robots=(0, 1, 2), max_cost=3.0),
        RouteLimitReq("rt", robots=(1,), max_time=5.0),
        RouteLimitReq("rc", robots=(0, 1, 2), max_cost=3.0, costs=np.ones((3, 6, 5))),
        LinearReq("li", rows=(((Term("visit", 1, robot=0),), 0.0, 1.0),)),
        LinearReq("lt", rows=(((Term("completion", 1),), 0.0, 9.0),)),
        # a timed block whose row starts with a visit: its slack still counts time units
        LinearReq("lm", rows=(((Term("visit", 1, robot=0), Term("completion", 1)), 0.0, 9.0),)),
    ]


def _mask(m: int, *on: int) -> np.ndarray:
    out = np.zeros(m, dtype=bool)
    out[list(on)] = True
    return out


def test_each_kind_states_what_it_touches_blocks_and_needs() -> None:
    n, m = 3, 5
    every = np.ones(m, dtype=bool)
    touched = {
        "as": _mask(m),
        "ad": _mask(m, 3),  # a deadline can undo the dominance of its task
        "aw": _mask(m),
        "fo": _mask(m, 1, 4),
        "gr": _mask(m),  # counts only grow when a task is appended
        "ex": _mask(m, 2, 4),  # the task moved into
        "pr": _mask(m, 1),  # the later task
        "sr": _mask(m, 0, 4),
        "dr": _mask(m, 1, 2, 3),
        "rl": every,  # the default: every task
        "rt": every,
        "rc": every,
        "li": every,
        "lt": every,
        "lm": every,
    }
    blocked = np.zeros((n, m), dtype=bool)
    blocks = {"fo": [(0, 1), (2, 4)], "ex": [(1, 2), (2, 4)]}
    symmetric = {"as": False, "ad": True, "aw": False, "fo": False, "gr": True, "ex": False, "pr": True}
    symmetric |= {"sr": True, "dr": True, "rl": True, "rt": False, "rc": False, "li": False, "lt": False}
    symmetric["lm"] = False
    timing = {"ad", "pr", "rt", "lt", "lm"}
    for req in _kinds():
        lab = req.label
        np.testing.assert_array_equal(req.touched(m), touched[lab], err_msg=lab)
        want = blocked.copy()
        for i, j in blocks.get(lab, []):
            want[i, j] = True
        got = req.blocked(n, m)
        assert got.dtype == np.bool_ and got.shape == (n, m), lab
        np.testing.assert_array_equal(got, want, err_msg=lab)
        assert req.symmetric(n) is symmetric[lab], lab
        assert req.needs_timing() is (lab in timing), lab
        # slot positions only for a first-slots assignment shorter than the horizon
        assert req.needs_positions(3) is (lab == "aw"), lab
        assert req.needs_positions(2) is False, lab
        assert req.precedences() == (((4, 1, 2.5),) if lab == "pr" else ()), lab
        assert supported_forms(req) == {"milp", "circuit"}, lab
    # within_first counts at least one slot: a value of 0 means the first slot
    assert AssignReq("a0", task=0, robots=(0,), within_first=0).needs_positions(2) is True
    assert AssignReq("a0", task=0, robots=(0,), within_first=0).needs_positions(1) is False
    # one robot short of all: symmetry breaking is no longer valid
    assert AssignReq("a", task=0, robots=(0, 0, 1)).symmetric(3) is False
    assert RouteLimitReq("r", robots=(0, 1)).symmetric(3) is False


def test_the_base_hooks_are_the_conservative_ones() -> None:
    @dataclass(frozen=True)
    class Bare(Requirement):
        pass

    req = Bare("b")
    assert supported_forms(req) == frozenset()
    np.testing.assert_array_equal(req.touched(4), np.ones(4, dtype=bool))
    np.testing.assert_array_equal(req.blocked(2, 4), np.zeros((2, 4), dtype=bool))
    assert req.symmetric(2) is False and req.needs_timing() is False and req.needs_positions(3) is False
    assert req.precedences() == ()
    zero, one = req.fixed_zero(None)  # type: ignore[arg-type]
    assert zero.dtype == np.int64 and zero.shape == (0,) and one.dtype == np.int64 and one.shape == (0,)

    @dataclass(frozen=True)
    class MilpOnly(Requirement):
        def milp(self, mb: Any, index: Any) -> None:
            pass

    @dataclass(frozen=True)
    class CircuitOnly(Requirement):
        def circuit(self, index: Any) -> None:
            pass

    assert supported_forms(MilpOnly("m")) == frozenset({"milp"})
    assert supported_forms(CircuitOnly("c")) == frozenset({"circuit"})


def test_touched_tasks_is_the_union_and_precedence_arrays_list_every_coupling() -> None:
    reqs = [ForbidReq("f", robots=_a(0), tasks=_a(3)), PrecedeReq("p", before=0, after=1, lag=1.5)]
    np.testing.assert_array_equal(touched_tasks(reqs, 5), _mask(5, 1, 3))
    np.testing.assert_array_equal(touched_tasks([], 5), np.zeros(5, dtype=bool))
    reqs2 = [*reqs, GroupReq("g", tasks=(2,)), PrecedeReq("q", before=4, after=2)]
    before, after, lag = precedence_arrays(reqs2)
    assert before.dtype == np.int64 and after.dtype == np.int64 and lag.dtype == np.float64
    assert before.tolist() == [0, 4] and after.tolist() == [1, 2] and lag.tolist() == [1.5, 0.0]
    empty = precedence_arrays([])
    assert [a.shape for a in empty] == [(0,), (0,), (0,)]
    assert [a.dtype for a in empty] == [np.int64, np.int64, np.float64]
    # a task past the end is refused naming the label, not as an IndexError
    with pytest.raises(ValueError, match=r"^f: index out of range \(tasks 0\.\.4\)$"):
        touched_tasks([ForbidReq("f", robots=_a(0), tasks=_a(5))], 5)


# ------------------------------------------------------------------------------ dominant_tasks


def _dominant_reference(
    data: ProblemArrays, reqs: Sequence[Requirement], reach: np.ndarray | None
) -> np.ndarray:
    """`dominant_tasks` as its docstring states it, one task and robot at a time.

    A requirement that blocks a task for some robots (forbid, exclude) does not make it untouchable:
    the robots it blocks are just not able.
    """
    n, m, p = data.n, data.m, data.horizon
    out = np.zeros(m, dtype=bool)
    if m == 0 or (data.alpha_late > 0 and any(math.isfinite(t) for t in data.t_max)):
        return out
    blocked = np.zeros((n, m), dtype=bool)
    untouchable = np.zeros(m, dtype=bool)
    for req in reqs:
        mine = req.blocked(n, m)
        blocked |= mine
        for b in range(m):
            if req.touched(m)[b] and not mine[:, b].any():
                untouchable[b] = True
    for b in range(m):
        if untouchable[b] or (data.hard_deadline[b] and math.isfinite(data.t_max[b])):
            continue
        able = 0
        for i in range(n):
            if blocked[i, b]:
                continue
            ends = [0] + [a + 1 for a in range(m) if reach is None or reach[i, a]]
            ok = True
            for c in ends:
                if c == b + 1:
                    continue  # a route that ends in b schedules b
                k, e = float(data.K[i, c, b]), float(data.E[i, c, b])
                if not (math.isfinite(k) and math.isfinite(e)):
                    ok = False
                    break
                wait = max(0.0, float(data.t_min[b]) - data.t_now - e)
                if k + data.alpha_idle * wait > data.revenue[b]:
                    ok = False
                    break
            able += ok
        out[b] = able * p >= m
    return out


def _random_arrays(rng: np.random.Generator) -> ProblemArrays:
    n, m = int(rng.integers(1, 4)), int(rng.integers(1, 6))
    p = int(rng.integers(1, 4))
    K = rng.uniform(0.0, 6.0, (n, m + 1, m))
    E = rng.uniform(0.5, 4.0, (n, m + 1, m))
    gone = rng.random((n, m + 1, m)) < 0.08
    K[gone] = np.inf
    E[gone & (rng.random((n, m + 1, m)) < 0.5)] = np.inf  # sometimes only the time is infinite
    K[gone & np.isfinite(K)] = np.inf
    t_min = np.where(rng.random(m) < 0.4, rng.uniform(0.0, 8.0, m), 0.0)
    finite = rng.random(m) < 0.3
    t_max = np.where(finite, t_min + rng.uniform(1.0, 5.0, m), np.inf)
    hard = finite & (rng.random(m) < 0.7)
    return ProblemArrays(
        K=K,
        E=E,
        revenue=rng.uniform(2.0, 8.0, m),
        t_min=t_min,
        t_max=t_max,
        hard_deadline=hard,
        t_now=float(rng.choice([0.0, 1.0])),
        alpha_idle=float(rng.choice([0.0, 0.5, 2.0])),
        alpha_late=float(rng.choice([0.0, 0.0, 1.0])),
        horizon=p,
    )


def _random_reqs(rng: np.random.Generator, n: int, m: int) -> list[Requirement]:
    out: list[Requirement] = []
    for _ in range(int(rng.integers(0, 3))):
        kind = int(rng.integers(0, 6))
        t = int(rng.integers(0, m))
        i = int(rng.integers(0, n))
        if kind == 0:
            out.append(ForbidReq("f", robots=_a(i), tasks=_a(t)))
        elif kind == 1:
            out.append(ExcludeReq("e", robots=_a(i), a=_a(int(rng.integers(0, m))), b=_a(t)))
        elif kind == 2:
            out.append(AssignReq("a", task=t, robots=(i,), deadline=None if rng.random() < 0.5 else 3.0))
        elif kind == 3:
            out.append(GroupReq("g", tasks=(t,)))
        elif kind == 4:
            out.append(PrecedeReq("p", before=int(rng.integers(0, m)), after=t))
        else:
            out.append(SameRobotReq("s", tasks=(t,)))
    return out


def test_dominant_tasks_follow_their_rule() -> None:
    rng = np.random.default_rng(19)
    some = 0
    for _ in range(400):
        data = _random_arrays(rng)
        reqs = _random_reqs(rng, data.n, data.m)
        reach = None if rng.random() < 0.5 else rng.random((data.n, data.m)) < 0.6
        got = dominant_tasks(data, reqs, reach)
        assert got.dtype == np.bool_ and got.shape == (data.m,)
        want = _dominant_reference(data, reqs, reach)
        np.testing.assert_array_equal(got, want, err_msg=str((data, reqs, reach)))
        some += int(want.any())
    assert some > 60  # the rule does fire


def test_dominant_tasks_edge_cases() -> None:
    """No tasks; lateness charged anywhere; a hard deadline; the count of able robots at its threshold."""
    n, m = 2, 4
    base = ProblemArrays(
        K=np.ones((n, m + 1, m)),
        E=np.ones((n, m + 1, m)),
        revenue=np.full(m, 5.0),
        t_min=np.zeros(m),
        t_max=np.full(m, np.inf),
        hard_deadline=np.zeros(m, dtype=bool),
        t_now=0.0,
        alpha_idle=1.0,
        alpha_late=1.0,
        horizon=2,
    )
    from dataclasses import replace

    np.testing.assert_array_equal(dominant_tasks(base), np.ones(m, dtype=bool))  # 2 robots x 2 slots >= 4
    one_slot = replace(base, horizon=1)
    assert not dominant_tasks(one_slot).any()  # 2 x 1 < 4
    # a forbidden robot is not able: 1 x 2 < 4 for that task only
    got = dominant_tasks(base, [ForbidReq("f", robots=_a(0), tasks=_a(2))])
    np.testing.assert_array_equal(got, _mask(m, 0, 1, 3))
    late = replace(base, t_max=np.array([np.inf, 3.0, np.inf, np.inf]))
    assert not dominant_tasks(late).any()  # lateness of a task makes route ends matter
    hard = replace(late, alpha_late=0.0, hard_deadline=np.array([False, True, False, False]))
    np.testing.assert_array_equal(dominant_tasks(hard), _mask(m, 0, 2, 3))
    soft = replace(late, alpha_late=0.0)
    np.testing.assert_array_equal(dominant_tasks(soft), np.ones(m, dtype=bool))
    empty = ProblemArrays(
        K=np.zeros((n, 1, 0)),
        E=np.zeros((n, 1, 0)),
        revenue=np.zeros(0),
        t_min=np.zeros(0),
        t_max=np.zeros(0),
        hard_deadline=np.zeros(0, dtype=bool),
        t_now=0.0,
        alpha_idle=0.0,
        alpha_late=0.0,
        horizon=2,
    )
    got0 = dominant_tasks(empty)
    assert got0.shape == (0,) and got0.dtype == np.bool_
    # a move exactly as dear as the revenue still pays (cost <= revenue)
    even = replace(base, K=np.full((n, m + 1, m), 5.0))
    np.testing.assert_array_equal(dominant_tasks(even), np.ones(m, dtype=bool))
    dear = replace(base, K=np.full((n, m + 1, m), 5.0 + 1e-9))
    assert not dominant_tasks(dear).any()
    # waiting for t_min counts at alpha_idle: 1 + 1 * (4.5 - 0 - 1) = 4.5 <= 5; with t_now 0.4 less
    waits = replace(base, t_min=np.full(m, 4.5))
    np.testing.assert_array_equal(dominant_tasks(waits), np.ones(m, dtype=bool))
    assert not dominant_tasks(replace(waits, t_min=np.full(m, 5.5))).any()
    assert dominant_tasks(replace(waits, t_min=np.full(m, 5.5), t_now=0.6)).all()
    # a user's requirement that touches tasks 1 and 2 but blocks only (r0, t1): t1 stays a candidate
    # (r0 is just not able: 1 x 2 < 4, so it is not dominant), t2 is skipped, t0 and t3 are dominant

    @dataclass(frozen=True)
    class Mixed(Requirement):
        def touched(self, m: int) -> np.ndarray:
            return _mask(m, 1, 2)

        def blocked(self, n: int, m: int) -> np.ndarray:
            out = np.zeros((n, m), dtype=bool)
            out[0, 1] = True
            return out

    np.testing.assert_array_equal(dominant_tasks(base, [Mixed("x")]), _mask(m, 0, 3))
    np.testing.assert_array_equal(dominant_tasks(replace(base, horizon=4), [Mixed("x")]), _mask(m, 0, 1, 3))
    # an index past the end is refused naming the label (robots and tasks)
    with pytest.raises(ValueError, match=r"^f: index out of range \(robots 0\.\.1, tasks 0\.\.3\)$"):
        dominant_tasks(base, [ForbidReq("f", robots=_a(0), tasks=_a(4))])
    with pytest.raises(ValueError, match=r"^p: index out of range \(robots 0\.\.1, tasks 0\.\.3\)$"):
        dominant_tasks(base, [PrecedeReq("p", before=0, after=4)])


# ------------------------------------------------------------------------------ the row blocks

# label -> the row blocks of its requirement in _kinds(), in order: (name, shape, axes, relaxed);
# relaxed rows carry the requirement (slack, conflicts), the others only define auxiliary columns
MILP_BLOCKS: dict[str, list[tuple[str, tuple[int, ...], tuple[str, ...], bool]]] = {
    "as": [("(5.26)", (1,), ("cmd",), True)],
    "ad": [("(5.26)", (1,), ("cmd",), True), ("(5.28)", (1,), ("cmd",), True)],
    "aw": [("(5.27)", (1,), ("cmd",), True)],
    "fo": [("(5.29)", (2,), ("pair",), True)],
    "gr": [("(5.33)", (1,), ("cmd",), True), ("(5.32)", (3,), ("i",), True)],
    "ex": [("(5.34)", (2,), ("pair",), True)],
    "pr": [("(P1)", (1,), ("cmd",), True), ("(P2)", (1,), ("cmd",), False)],
    "sr": [("(S1)", (1,), ("cmd",), False), ("(S2)", (6,), ("i_j",), True)],
    "dr": [("(D1)", (3,), ("i",), True)],
    "rl": [("(R1)", (3,), ("i",), True)],
    "rt": [("(R3)", (5,), ("i_j",), True)],  # hard: one row a task
    "rc": [("(R1)", (3,), ("i",), True)],
    "li": [("(U)", (1,), ("row",), True)],
    "lt": [("(U)", (1,), ("row",), True)],
    "lm": [("(U)", (1,), ("row",), True)],
}
# label -> auxiliary columns (name, shape, axes)
MILP_AUX = {"gr": [("g", (3,), ("i",))], "sr": [("g", (3,), ("i",))]}


def _arrays(n: int = 3, m: int = 5, p: int = 3) -> ProblemArrays:
    return instance(7, n=n, m=m, p=p).arrays()


def _with_slack(req: Requirement, price: float) -> Requirement:
    from dataclasses import replace

    return replace(req, slack=price)


@pytest.mark.parametrize("slack", [None, 2.5])
def test_milp_rows_are_named_by_equation_and_labelled_by_command(slack: float | None) -> None:
    """`apply_requirements`: row blocks named by the equation, labelled with the requirement's label."""
    from formulations.thesis import ThesisFormulation

    data = _arrays()
    thesis_kinds = {"as", "ad", "aw", "fo", "gr", "ex"}
    for req0 in _kinds():
        req = _with_slack(req0, slack) if slack is not None else req0
        lab = req.label
        want = list(MILP_BLOCKS[lab])
        if lab == "rt" and slack is not None:  # soft: the route end e_i (R2) and its limit (R3)
            want = [("(R2)", (5,), ("i_j",), False), ("(R3)", (1,), ("i",), True)]
        forms: list[Any] = [ExactFormulation(), ExactFormulation(fix_columns=False)]
        if lab in thesis_kinds:
            forms.append(ThesisFormulation())
        for form in forms:
            model = form.build(data, [req])
            mine = [b for b in model.row_blocks if b.label == lab]
            got = [(b.name, b.shape, b.axes) for b in mine]
            assert got == [w[:3] for w in want], (lab, type(form).__name__, got)
            # every requirement row is labelled: no block of it carries its equation as label
            assert not [b for b in model.row_blocks if b.label in {w[0] for w in want}], lab
            aux = [(b.name, b.shape, b.axes) for b in model.col_blocks if b.name in ("g", "end")]
            want_aux = list(MILP_AUX.get(lab, []))
            if lab == "rt" and slack is not None:
                want_aux = [("end", (1,), ("i",))]
            assert aux == want_aux, (lab, aux)
            slacks = [(b.name, b.shape, b.label) for b in model.col_blocks if b.name.startswith("slack")]
            want_slack = []
            if slack is not None:
                for _name, shape, _axes, relaxed in want:
                    if relaxed:
                        want_slack += [("slack+", shape, lab), ("slack-", shape, lab)]
            assert slacks == want_slack, (lab, slacks)
            if slack is not None:
                assert (
                    model.c[
                        [
                            c
                            for b in model.col_blocks
                            if b.name.startswith("slack")
                            for c in range(b.start, b.stop)
                        ]
                    ]
                    == slack
                ).all()
            # the names show, with the axes, where a row is described
            for b in mine:
                assert model.row_name(b.start).startswith(f"{b.name}[{b.axes[0]}=0]"), lab


def test_a_milp_formulation_without_the_quantities_says_which_and_where_to_go() -> None:
    from formulations.requirements import RequirementFormError
    from formulations.thesis import ThesisFormulation

    data = _arrays()
    for req in (
        PrecedeReq("pr", before=0, after=1),
        RouteLimitReq("rl", robots=(0,), max_cost=1.0),
        LinearReq("li", rows=(((Term("scheduled", 1),), 0.0, 1.0),)),
    ):
        with pytest.raises(
            RequirementFormError,
            match=r"^(pr|rl|li): this MILP formulation has no 'scheduled' quantity; "
            r"use the 'exact' formulation$",
        ):
            ThesisFormulation().build(data, [req])


CIRCUIT_BLOCKS: dict[str, list[tuple[str, tuple[int, ...], tuple[str, ...], bool]]] = {
    **MILP_BLOCKS,
    "aw": [("(5.27)def", (2,), ("cmd",), False), ("(5.27)", (1,), ("cmd",), True)],
    "pr": [("(P1)", (1,), ("cmd",), True)],  # (P2) is structural in the circuit model
    "rt": [("(R2)", (5,), ("i_j",), False), ("(R3)", (1,), ("i",), True)],
}
CIRCUIT_AUX = {
    "aw": [("ok", (1,), ("cmd",))],
    "gr": [("g", (3,), ("i",))],
    "sr": [("g", (3,), ("i",))],
    "rt": [("end", (1,), ("i",))],
}
# rows whose violation counts in time or cost units (solver units per unit: the model's scale)
SCALED = {"(5.28)", "(R1)", "(R3)"}


@pytest.mark.parametrize("slack", [None, 2.5])
def test_circuit_rows_are_named_labelled_and_relaxed_as_documented(slack: float | None) -> None:
    """The circuit form: blocks by equation and command, auxiliary rows never relaxed, slack in real units."""
    from formulations.circuit import CircuitFormulation

    data = _arrays()
    for req0 in _kinds():
        req = _with_slack(req0, slack) if slack is not None else req0
        lab = req.label
        want = CIRCUIT_BLOCKS[lab]
        model = CircuitFormulation().build(data, [req])
        mine = [b for b in model.row_blocks if b.label == lab]
        assert [(b.name, b.shape, b.axes) for b in mine] == [w[:3] for w in want], lab
        aux = [(b.name, b.shape, b.axes) for b in model.col_blocks if b.label == lab and b.name != "slack"]
        assert aux == CIRCUIT_AUX.get(lab, []), (lab, aux)
        slack_blocks = [b for b in model.col_blocks if b.name == "slack"]
        relaxed = [w for w in want if w[3]]
        assert len(slack_blocks) == (len(relaxed) if slack is not None else 0), lab
        for b, w in zip(mine, want, strict=True):
            rows = range(b.start - model.struct_rows, b.stop - model.struct_rows)
            # an open side is -inf below and +inf above (the documented encoding), never the other
            lo, hi = model.req_lo[list(rows)], model.req_hi[list(rows)]
            assert (np.isfinite(lo) | np.isneginf(lo)).all(), lab
            assert (np.isfinite(hi) | np.isposinf(hi)).all(), lab
            assert model.req_relax[list(rows)].tolist() == [w[3]] * len(rows), (lab, b.name)
            cols = model.req_slack_col[list(rows)]
            if slack is None or not w[3]:
                assert (cols == -1).all(), (lab, b.name)
                continue
            assert (cols >= 0).all(), (lab, b.name)
            assert np.allclose(model.c[cols], slack), (lab, b.name)
            timed = b.name in SCALED or lab in ("lt", "lm")
            unit = model.scale if timed else 1
            assert (model.x_scale[cols] == unit).all(), (lab, b.name, model.x_scale[cols], model.scale)
        for sb in slack_blocks:
            assert sb.label == lab and sb.axes == ("row",)


# ------------------------------------------------------------- the rows alone, against brute force

Idx = list[list[int]]


def _idx(inst: Instance, routes: Mapping[str, Sequence[str]]) -> Idx:
    return [[inst.task_index(t) for t in routes.get(r.id, ())] for r in inst.robots]


def _ids(inst: Instance, idx: Sequence[Sequence[int]]) -> Routes:
    return {r.id: tuple(inst.tasks[j].id for j in idx[i]) for i, r in enumerate(inst.robots)}


def breach(req: Requirement, inst: Instance, idx: Idx, ev: Evaluation) -> float:
    """The least total slack ``req``'s rows need for the plan ``idx`` (0: the plan meets it).

    Written from the requirement's meaning, on the routes: forbidden visits, excluded moves done;
    an assignment missed (1), plus its lateness; a group's count short of ``min_tasks`` (at most 1,
    the price of choosing no robot).
    """
    done = {j: i for i, ts in enumerate(idx) for j in ts}
    if isinstance(req, ForbidReq):
        return float(sum(int(j) in idx[int(i)] for i, j in zip(req.robots, req.tasks, strict=True)))
    if isinstance(req, ExcludeReq):
        return float(
            sum(
                any((x, y) == (int(a), int(b)) for x, y in itertools.pairwise(idx[int(i)]))
                for i, a, b in zip(req.robots, req.a, req.b, strict=True)
            )
        )
    if isinstance(req, AssignReq):
        within = None if req.within_first is None else max(1, req.within_first)
        ok = any(req.task in idx[i][:within] for i in req.robots)
        out = 0.0 if ok else 1.0
        if req.deadline is not None and req.task in done:
            out += max(0.0, ev.completion_times[inst.tasks[req.task].id] - req.deadline)
        return out
    if isinstance(req, GroupReq):
        most = max(sum(j in ts for j in req.tasks) for ts in idx)
        return float(min(1, max(0, req.min_tasks - most)))
    raise AssertionError(req)


def _plans(inst: Instance) -> list[tuple[Idx, Evaluation]]:
    out = []
    for routes in all_routes(inst):
        ev = evaluate(inst, routes)
        if not ev.violations:
            out.append((_idx(inst, routes), ev))
    return out


def _reqs_broken_by(inst: Instance, free: Idx, ev: Evaluation) -> list[Requirement]:
    """Requirements of the kinds with column fixing that the free optimum ``free`` breaks."""
    n, m = inst.n, inst.m
    own = {j: i for i, ts in enumerate(free) for j in ts}
    out: list[Requirement] = []
    if own:
        j, i = min(own.items())
        spare = next(jj for jj in range(m) if jj != j)
        # two pairs: the one the optimum uses, and one more
        out.append(ForbidReq("fo", robots=_a(i, 1 - i), tasks=_a(j, spare)))
        out.append(AssignReq("as", task=j, robots=(1 - i,)))
        # within the first p slots: no slot limit at all (no positions needed)
        out.append(AssignReq("ap", task=j, robots=(1 - i,), within_first=inst.horizon))
    arcs = [(i, ts[k], ts[k + 1]) for i, ts in enumerate(free) for k in range(len(ts) - 1)]
    if arcs:
        i, a, b = arcs[0]
        out.append(ExcludeReq("ex", robots=_a(i, 1 - i), a=_a(a, b), b=_a(b, a)))
        # the second task of a route must come first on its robot (or on the other)
        out.append(AssignReq("aw", task=b, robots=(i,), within_first=1))
        out.append(AssignReq("a2", task=b, robots=(0, 1), within_first=1))
    if own:
        last = max(own, key=lambda j: ev.completion_times[inst.tasks[j].id])
        dl = round(0.8 * ev.completion_times[inst.tasks[last].id], 2)
        out.append(AssignReq("ad", task=last, robots=tuple(range(n)), deadline=dl))
    split = [(a, b) for a in own for b in own if a < b and own[a] != own[b]]
    if split:
        out.append(GroupReq("gr", tasks=split[0], min_tasks=2))
    return out


def _solve_rows(inst: Instance, req: Requirement, form: Any) -> tuple[float, Idx]:
    data = inst.arrays()
    model = form.build(data, [req])
    res = get_backend("highs").solve(model, OPTIONS)
    assert res.status is Status.OPTIMAL, (req, res.message)
    assert res.x is not None
    return float(res.objective), [list(r) for r in form.decode(data, model, res.x)]


@pytest.mark.parametrize("seed", range(4))
def test_hard_rows_hold_without_column_fixing(seed: int) -> None:
    """`ExactFormulation(fix_columns=False)`: the rows of forbid, exclude, assign and group alone."""
    inst = instance(seed)
    plans = _plans(inst)
    free_obj, free_idx, free_ev = min(((ev.objective, ix, ev) for ix, ev in plans), key=lambda x: x[0])
    bound = set()
    for req in _reqs_broken_by(inst, free_idx, free_ev):
        want = min((ev.objective for ix, ev in plans if breach(req, inst, ix, ev) < 1e-9), default=math.inf)
        if not want > free_obj + 1e-6:
            continue
        bound.add(req.label)
        for form in (
            ExactFormulation(fix_columns=False),
            ExactFormulation(fix_columns=False, dominance=False),
        ):
            got, idx = _solve_rows(inst, req, form)
            ev = evaluate(inst, _ids(inst, idx))
            assert breach(req, inst, idx, ev) < 1e-9, (req, idx)
            assert got == pytest.approx(want, abs=1e-5), (req, idx)
            assert ev.objective == pytest.approx(want, abs=1e-5), (req, idx)
    assert len(bound) >= 4, bound


def test_the_cases_bind_on_every_kind() -> None:
    labels: set[str] = set()
    for seed in range(4):
        inst = instance(seed)
        plans = _plans(inst)
        free_obj, free_idx, free_ev = min(((ev.objective, ix, ev) for ix, ev in plans), key=lambda x: x[0])
        for req in _reqs_broken_by(inst, free_idx, free_ev):
            want = min(
                (ev.objective for ix, ev in plans if breach(req, inst, ix, ev) < 1e-9), default=math.inf
            )
            if want > free_obj + 1e-6:
                labels.add(req.label)
    assert labels == {"fo", "as", "ap", "ex", "aw", "a2", "ad", "gr"}, labels


METHODS = [
    "exact/highs",
    pytest.param("circuit/cpsat", marks=pytest.mark.skipif(not HAS_CPSAT, reason="needs ortools")),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", range(3))
def test_each_kind_with_slack_is_priced_like_brute_force(method: str, seed: int) -> None:
    """Forbid, exclude, assign (any robot, first slot, deadline) and group with a price per unit.

    The optimum must be that of ``objective + price * breach`` over every plan, and the plan must
    report the breach of its routes under the requirement's label; a cheap price breaks the rule.
    """
    inst = instance(seed)
    plans = _plans(inst)
    free_obj, free_idx, free_ev = min(((ev.objective, ix, ev) for ix, ev in plans), key=lambda x: x[0])
    paid = 0
    # the circuit model counts time on a grid of 1/scale (its completion times are rounded)
    tol = 1e-4 if method == "exact/highs" else 3e-3
    for req0 in _reqs_broken_by(inst, free_idx, free_ev):
        want = min((ev.objective for ix, ev in plans if breach(req0, inst, ix, ev) < 1e-9), default=math.inf)
        gain = want - free_obj
        if not gain > 1e-6:
            continue
        for price in (0.4 * gain, 0.7 * gain, 3.0 * gain):
            req = _with_slack(req0, price)
            best = min(ev.objective + price * breach(req, inst, ix, ev) for ix, ev in plans)
            plan = solve(inst, commands=[Given(req=req)], method=method)
            assert plan.method == method and plan.reason == "named by the caller", plan.reason
            # circuit: a bound above the rounded plan's objective is discarded ('feasible')
            assert plan.status is Status.OPTIMAL or method != "exact/highs", (req, plan.message)
            assert plan.status in (Status.OPTIMAL, Status.FEASIBLE), (req, plan.message)
            idx = _idx(inst, plan.routes)
            ev = evaluate(inst, plan.routes)
            amount = breach(req, inst, idx, ev)
            assert ev.objective + price * amount == pytest.approx(best, abs=tol * (1 + price)), (req, idx)
            assert plan.objective == pytest.approx(ev.objective, abs=tol), req
            want_violated = [(req.label, amount)] if amount > 1e-6 else []
            assert [lab for lab, _ in plan.violated] == [lab for lab, _ in want_violated], (
                req,
                plan.violated,
            )
            for (_, got), (_, exp) in zip(plan.violated, want_violated, strict=True):
                assert got == pytest.approx(exp, abs=tol), (req, plan.violated)
            paid += amount > 0
    assert paid >= 3


# ------------------------------------------------------------------ refusals of the MILP forms


def test_extending_a_model_without_completion_times_is_refused_naming_the_label() -> None:
    """`ExactFormulation.extend` on a model built without timing (no windows, no timed command)."""
    data = instance(0).arrays()
    form = ExactFormulation()
    model = form.build(data)
    assert not model.has_col_block("tbar")
    rebuild = "the model has no completion times; rebuild it with this requirement"
    cases: list[tuple[Requirement, str]] = [
        (AssignReq("ad", task=1, robots=(0,), deadline=3.0), f"ad: {rebuild}"),
        (PrecedeReq("pr", before=0, after=1), f"pr: {rebuild}"),
        (RouteLimitReq("rt", robots=(0,), max_time=3.0), f"rt: {rebuild}"),
        (RouteLimitReq("rs", robots=(0,), max_time=3.0, slack=1.0), f"rs: {rebuild}"),
        (
            LinearReq("li", rows=(((Term("completion", 1),), 0.0, 3.0),)),
            "li: the model has no completion times",
        ),
    ]
    for req, message in cases:
        with pytest.raises(ValueError, match=f"^{message}$"):
            form.extend(data, model, [req])
    # without a time limit or deadline the same kinds need no timing
    form.extend(
        data, model, [AssignReq("a", task=1, robots=(0,)), RouteLimitReq("r", robots=(0,), max_cost=9.0)]
    )


@pytest.mark.parametrize("form", ["exact", "exact-nofix"])
def test_the_milp_form_refuses_an_index_out_of_range(form: str) -> None:
    """The range checks of the MILP forms (precedence, route limit) name the label and the range."""
    data = instance(0).arrays()  # 2 robots, 4 tasks
    f = ExactFormulation(fix_columns=form == "exact")
    for req, what, top in [
        (PrecedeReq("g", before=4, after=0), "task", 3),
        (PrecedeReq("g", before=0, after=-1), "task", 3),
        (PrecedeReq("g", before=-1, after=0), "task", 3),
        (RouteLimitReq("g", robots=(2,), max_cost=5.0), "robot", 1),
        (RouteLimitReq("g", robots=(-1,), max_time=5.0), "robot", 1),
        (RouteLimitReq("g", robots=(0, 2), max_time=5.0, slack=1.0), "robot", 1),
    ]:
        with pytest.raises(ValueError, match=rf"^g: {what} index out of range 0\.\.{top}$"):
            f.build(data, [req])
    # the last index of each range is fine
    f.build(data, [PrecedeReq("g", before=3, after=0), RouteLimitReq("g", robots=(1,), max_cost=5.0)])


def test_route_limit_counts_its_own_costs_or_the_models() -> None:
    """(R1) with the model's costs, and with the requirement's own matrix (infinite entries count 0)."""
    inst = instance(2)
    plans = _plans(inst)
    data = inst.arrays()

    def travel(C: np.ndarray, idx: Idx, i: int) -> float:
        out, prev = 0.0, 0
        for j in idx[i]:
            c = float(C[i, prev, j])
            out += c if math.isfinite(c) else 0.0
            prev = j + 1
        return out

    rng = np.random.default_rng(5)
    own = rng.uniform(1.0, 6.0, data.K.shape)
    own[0, 0, 1] = np.inf  # possible for the model, free for the limit
    for C, costs in ((data.K, None), (own, own)):
        for limit in (4.0, 7.0):
            req = RouteLimitReq("rl", robots=(0, 1), max_cost=limit, costs=costs)
            want = min(
                (ev.objective for ix, ev in plans if all(travel(C, ix, i) <= limit + 1e-9 for i in (0, 1))),
                default=math.inf,
            )
            for form in (ExactFormulation(), ExactFormulation(dominance=False)):
                got, idx = _solve_rows(inst, req, form)
                assert got == pytest.approx(want, abs=1e-5), (limit, costs is None, idx)
                assert all(travel(C, idx, i) <= limit + 1e-6 for i in (0, 1)), idx
            plan = solve(inst, commands=[Given(req=req)], method="exact/highs")
            assert plan.objective == pytest.approx(want, abs=1e-5)


# ---------------------------------------------------------------------------- fixed_zero


def _visits(model: Any, n: int, m: int, robot: int, task: int, layers: range | None = None) -> set[int]:
    """Columns of the exact model where ``robot`` does ``task`` (first move, or at the layers given)."""
    f1, f = model.col_block("f1"), model.col_block("f")
    L = f.shape[0]
    out = {f1.start + robot * m + task}
    for k in range(L) if layers is None else layers:
        out |= {f.start + ((k * n + robot) * m + a) * m + task for a in range(m)}
    return out


def test_column_fixing_rules_out_what_each_hard_requirement_does() -> None:
    """`fixed_zero`: the visits a forbid, an assignment (other robots, later slots) and an exclusion rule out.

    Checked on the built model (`ExactFormulation(fix_columns=True)` against ``False``): exactly those
    columns get an upper bound of 0, and an assignment fixes its task as scheduled.
    """
    inst = instance(3, n=3, m=4, p=3)
    data = inst.arrays()
    n, m = 3, 4
    base = ExactFormulation(dominance=False, fix_columns=False).build(data)
    f = base.col_block("f")
    L = f.shape[0]
    assert L == 2
    cases: list[tuple[Requirement, set[int], set[int]]] = [
        (
            ForbidReq("fo", robots=_a(0, 2), tasks=_a(1, 3)),
            _visits(base, n, m, 0, 1) | _visits(base, n, m, 2, 3),
            set(),
        ),
        (
            ExcludeReq("ex", robots=_a(1), a=_a(0), b=_a(2)),
            {f.start + ((k * n + 1) * m + 0) * m + 2 for k in range(L)},
            set(),
        ),
        (
            AssignReq("as", task=2, robots=(0, 2)),
            _visits(base, n, m, 1, 2),
            {base.col_block("v").start + 2},
        ),
        (
            AssignReq("aw", task=1, robots=(1,), within_first=2),
            _visits(base, n, m, 0, 1)
            | _visits(base, n, m, 2, 1)
            | _visits(base, n, m, 1, 1, range(1, L)) - _visits(base, n, m, 1, 1, range(0, 1)),
            {base.col_block("v").start + 1},
        ),
        (
            AssignReq("a1", task=3, robots=(0, 1, 2), within_first=1),
            set().union(
                *(_visits(base, n, m, i, 3) - {base.col_block("f1").start + i * m + 3} for i in range(n))
            ),
            {base.col_block("v").start + 3},
        ),
    ]
    live = base.col_hi > 0
    for req, zero, one in cases:
        fixed = ExactFormulation(dominance=False).build(data, [req])
        loose = ExactFormulation(dominance=False, fix_columns=False).build(data, [req])
        k = base.num_cols  # the requirement's own columns come after the base model's
        got_zero = set(np.flatnonzero((fixed.col_hi[:k] == 0) & (loose.col_hi[:k] > 0)).tolist())
        assert got_zero == {c for c in zero if live[c]}, req.label
        got_one = set(np.flatnonzero(fixed.col_lo[:k] > loose.col_lo[:k]).tolist())
        assert got_one == one, req.label
        # with slack the requirement may be broken: nothing is fixed
        soft = ExactFormulation(dominance=False).build(data, [_with_slack(req, 1.0)])
        np.testing.assert_array_equal(soft.col_hi[:k], loose.col_hi[:k])
        np.testing.assert_array_equal(soft.col_lo[:k], loose.col_lo[:k])


class _VisitsOnly:
    """A MILP index with visits only (`RequirementIndex`, no scheduled flags): column ``i * m + j``."""

    def __init__(self, n: int, m: int) -> None:
        self.n, self.m = n, m

    def visit(
        self, robots: np.ndarray, tasks: np.ndarray, within: int | None
    ) -> tuple[np.ndarray, np.ndarray]:
        robots, tasks = np.asarray(robots, dtype=I64), np.asarray(tasks, dtype=I64)
        return np.arange(robots.size, dtype=I64), robots * self.m + tasks


def test_an_assignment_fixes_no_scheduled_flag_on_an_index_without_them() -> None:
    zero, one = AssignReq("a", task=1, robots=(2,)).fixed_zero(_VisitsOnly(3, 4))  # type: ignore[arg-type]
    assert sorted(zero.tolist()) == [0 * 4 + 1, 1 * 4 + 1]
    assert one.dtype == np.int64 and one.shape == (0,)


# ---------------------------------------------------------------- user rows: the circuit form


def _linear_cases(seed: int) -> list[tuple[str, Instance, Any]]:
    """User rows the free optimum breaks, in the forms the circuit translation treats apart."""
    from test_guard_requirements import Rows, brute

    out: list[tuple[str, Instance, Any]] = []
    lean = instance(seed, m=4, p=1)  # two of the four tasks are left out
    _, free = brute(lean)
    on = sorted(t for ts in free.values() for t in ts)
    off = sorted(t.id for t in lean.tasks if t.id not in on)
    # a timed block (one completion row): every row counts 1/scale, the lower bound of the other too
    rows = (
        ((("completion", on[0], 1.0, None, None),), -math.inf, 1e3),
        ((("scheduled", off[0], 1.0, None, None), ("scheduled", off[1], 1.0, None, None)), 2.0, math.inf),
    )
    out.append(("timed_lo", lean, Rows(rows=rows)))
    # the same with visits and a coefficient: 2 x (r does on[0]) + completion <= 1e3 and x <= 0
    r = next(r for r, ts in free.items() if on[0] in ts)
    rows2 = (
        ((("visit", on[0], 2.0, r, None), ("completion", on[0], 1.0, None, None)), -math.inf, 1e3),
        ((("visit", on[0], 1.0, r, None),), -math.inf, 0.0),
    )
    out.append(("timed_visit", lean, Rows(rows=rows2)))
    inst = instance(seed)
    _, free2 = brute(inst)
    for rid, ts in sorted(free2.items(), reverse=True):  # r1 first: the robot of an arc term counts
        if len(ts) >= 2:
            arc = ((("arc", ts[1], 1.0, rid, ts[0]),), -math.inf, 0.0)
            out.append(("arc_" + rid, inst, Rows(rows=(arc,))))
            # an absent arc (a task after itself) adds nothing; the next term of its row still counts
            both = ((("arc", ts[0], 1.0, rid, ts[0]), ("visit", ts[0], 1.0, rid, None)), -math.inf, 0.0)
            out.append(("absent_arc", inst, Rows(rows=(both,))))
            # an arc term in a timed block (every row of it counts 1/scale)
            timed_arc = (
                ((("completion", ts[0], 1.0, None, None),), -math.inf, 1e3),
                ((("arc", ts[1], 1.0, rid, ts[0]),), -math.inf, 0.0),
            )
            out.append(("timed_arc", inst, Rows(rows=timed_arc)))
            break
    return out


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", range(3))
def test_user_rows_of_every_form_bind_on_each_model(method: str, seed: int) -> None:
    from test_guard_requirements import brute, meets, solved_as

    names = set()
    for name, inst, cmd in _linear_cases(seed):
        ok = meets(cmd)
        want, _ = brute(inst, ok)
        free, _ = brute(inst)
        assert want > free + 1e-6, name
        names.add(name)
        solved_as(inst, cmd, method, want, ok)
    assert {"timed_lo", "timed_visit", "absent_arc", "timed_arc"} <= names
    assert any(n.startswith("arc_") for n in names)


def test_a_coefficient_within_the_tolerance_of_an_integer_is_rounded_not_refused() -> None:
    pytest.importorskip("ortools")
    from test_guard_requirements import Rows

    inst = instance(0)
    for coef in (1e-9, 1.0 + 1e-10, 2.0):
        cmd = Rows(rows=(((("visit", "t0", coef, "r0", None),), -math.inf, 5.0),))
        plan = solve(inst, commands=[cmd], method="circuit/cpsat")
        assert plan.method == "circuit/cpsat" and plan.reason == "named by the caller", (coef, plan.reason)


# ---------------------------------------------------------------- the new kinds, corner cases


@pytest.mark.parametrize("method", METHODS)
def test_same_robot_with_slack_pays_every_task_off_the_main_robot(method: str) -> None:
    """All four tasks on one robot, price per task off it: a 2-2 split costs 2 (not 1, robots used - 1)."""
    inst = instance(1)
    plans = _plans(inst)
    req0 = SameRobotReq("sr", tasks=(0, 1, 2, 3))

    def off(idx: Idx) -> float:
        counts = [len(ts) for ts in idx]
        return float(sum(counts) - max(counts))

    splits = 0
    for price in (0.5, 2.0, 6.0, 20.0):
        req = _with_slack(req0, price)
        best = min(ev.objective + price * off(ix) for ix, ev in plans)
        plan = solve(inst, commands=[Given(req=req)], method=method)
        assert plan.method == method and plan.reason == "named by the caller", plan.reason
        idx = _idx(inst, plan.routes)
        ev = evaluate(inst, plan.routes)
        assert ev.objective + price * off(idx) == pytest.approx(best, abs=1e-3 * (1 + price)), (price, idx)
        assert sum(v for _, v in plan.violated) == pytest.approx(off(idx), abs=1e-3), (price, plan.violated)
        splits += off(idx) == 2
    assert splits >= 1  # a 2-2 split is optimal at some price


def test_a_route_limit_counts_infinite_entries_of_its_costs_as_free() -> None:
    """`costs` with infinite entries where the model has moves: those moves count 0 against the limit."""
    inst = instance(0)
    plans = _plans(inst)
    data = inst.arrays()
    free = min(ev.objective for _, ev in plans)
    costs = np.full(data.K.shape, np.inf)
    req = RouteLimitReq("rl", robots=(0, 1), max_cost=0.0, costs=costs)
    plan = solve(inst, commands=[Given(req=req)], method="exact/highs")
    assert plan.status is Status.OPTIMAL and plan.objective == pytest.approx(free, abs=1e-6)
    if HAS_CPSAT:
        plan2 = solve(inst, commands=[Given(req=req)], method="circuit/cpsat")
        assert plan2.method == "circuit/cpsat" and plan2.objective == pytest.approx(free, abs=1e-3)


def test_a_route_time_limit_with_slack_charges_no_idle_robot() -> None:
    """An end time below every completion: only robots with tasks pay; an idle robot ends nothing."""
    inst = instance(0)
    for method in ("exact/highs", *(["circuit/cpsat"] if HAS_CPSAT else [])):
        req = RouteLimitReq("rt", robots=(0, 1), max_time=0.0, slack=1e3)
        plan = solve(inst, commands=[Given(req=req)], method=method)
        assert plan.method == method and plan.reason == "named by the caller", plan.reason
        assert plan.routes == {"r0": (), "r1": ()} and plan.violated == (), (method, plan.violated)
    # a limit below zero (outside the commands' range, which is >= 0, but a requirement object takes
    # it): the MILP form keeps the robot idle and charges nothing (its route end is a free variable;
    # the circuit form's end starts at 0, so it would charge the idle robot: not asserted)
    req = RouteLimitReq("rt", robots=(0, 1), max_time=-1.0, slack=1e3)
    plan = solve(inst, commands=[Given(req=req)], method="exact/highs")
    assert plan.routes == {"r0": (), "r1": ()} and plan.violated == (), plan.violated
    # hard, on one robot: r0 stays idle, r1 plans as if alone (no bound on the tasks r0 does not do)
    hard = RouteLimitReq("rt", robots=(0,), max_time=-100.0)
    plan = solve(inst, commands=[Given(req=hard)], method="exact/highs")
    assert plan.method == "exact/highs" and plan.status is Status.OPTIMAL, plan.message
    want = min(ev.objective for ix, ev in _plans(inst) if not ix[0])
    assert plan.routes["r0"] == () and plan.objective == pytest.approx(want, abs=1e-6)


def test_a_soft_precedence_with_a_long_lag_leaves_the_later_task_its_deadline() -> None:
    """One robot, one slot: doing ``after`` alone breaks (P1) only; (P2) must not delay it past its deadline.

    The lag exceeds half the time bound here (one move a route), where a big-M of ``T_hi - lag``
    would bind (P2) on a plan without ``before``.
    """
    from tasking import Robot, Task
    from tasking.constraints import Precede

    inst = Instance(
        robots=(Robot("r0", "robot", location=(0.0, 0.0), speed=1.0),),
        tasks=(
            Task("a", "task", revenue=5.0, location=(1.0, 0.0), service_time=0.0),
            Task(
                "b",
                "task",
                revenue=30.0,
                location=(0.0, 1.0),
                service_time=0.0,
                t_max=4.0,
                hard_deadline=True,
            ),
        ),
        horizon=1,
    )
    cmd = Precede(before="a", after="b", lag=50.0, hard=False, penalty=0.5)
    plan = solve(inst, commands=[cmd], method="exact/highs")
    assert plan.status is Status.OPTIMAL, plan.message
    assert plan.routes == {"r0": ("b",)}, plan.routes
    assert [lab for lab, _ in plan.violated] == [f"#0 {cmd.label}"]


class _NoCosts:
    """The exact model's index without its cost matrix ``K`` (a user's index may have none)."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        if name == "K":
            raise AttributeError(name)
        return getattr(self._inner, name)


def test_a_route_limit_on_an_index_without_costs() -> None:
    """(R1) takes the requirement's own costs, or counts nothing when neither it nor the index has any."""
    from formulations.exact import _ExactIndex
    from formulations.model import ModelBuilder

    data = instance(0).arrays()
    base = ExactFormulation().build(data)
    for costs in (np.full(data.K.shape, 2.0), None):
        mb = ModelBuilder(base=base)
        RouteLimitReq("rl", robots=(0, 1), max_cost=3.0, costs=costs).milp(
            mb, _NoCosts(_ExactIndex(data, base))
        )
        model = mb.build()
        (blk,) = [b for b in model.row_blocks if b.name == "(R1)"]
        A = model.A.tocsr()[blk.start : blk.stop]
        if costs is not None:
            assert A.nnz > 0 and np.allclose(A.data, 2.0)
        else:
            assert A.nnz == 0
        assert np.allclose(model.row_hi[blk.start : blk.stop], 3.0)


# ------------------------------------------------------------ the circuit form: the time grid


def _on_grid(moves: float = 2.0, times: float = 1.0) -> Instance:
    """Instance 0 with every move costing ``moves`` and taking ``times`` (on the circuit model's grid)."""
    inst = instance(0)
    n, m = inst.n, inst.m
    return Instance(
        robots=inst.robots,
        tasks=inst.tasks,
        costs=np.full((n, m + 1, m), moves),
        times=np.full((n, m + 1, m), times),
        horizon=2,
    )


def test_the_circuit_model_is_exact_only_while_every_bound_is_on_its_grid() -> None:
    """Deadlines, route costs and end times off the grid of ``1/scale`` make the model inexact (rounded)."""
    from formulations.circuit import CircuitFormulation

    data = _on_grid().arrays()
    form = CircuitFormulation()
    assert form.build(data).exact and form.build(data).scale == 1000
    every = (0, 1)
    cases: list[tuple[Requirement, bool]] = [
        (AssignReq("a", task=0, robots=every, deadline=2.0), True),
        (AssignReq("a", task=0, robots=every, deadline=2.0 + 1e-10), True),  # within the tolerance
        (AssignReq("a", task=0, robots=every, deadline=2.0 + 1e-8), False),
        (AssignReq("a", task=0, robots=every, deadline=2.0005), False),
        (AssignReq("a", task=0, robots=every, deadline=0.0), True),
        (RouteLimitReq("r", robots=every, max_cost=3.0), True),
        (RouteLimitReq("r", robots=every, max_cost=3.0005), True),  # a limit is floored, never inexact
        (RouteLimitReq("r", robots=every, max_cost=3.0, costs=np.full(data.K.shape, 2.0005)), False),
        (RouteLimitReq("r", robots=every, max_cost=3.0, costs=np.full(data.K.shape, 2.0 + 1e-10)), True),
        (RouteLimitReq("r", robots=every, max_cost=3.0, costs=np.full(data.K.shape, 2.0 + 1e-8)), False),
        (RouteLimitReq("r", robots=every, max_time=3.0), True),
        (RouteLimitReq("r", robots=every, max_time=3.0 + 1e-10), True),
        (RouteLimitReq("r", robots=every, max_time=3.0 + 1e-8), False),
        (RouteLimitReq("r", robots=every, max_time=3.0005), False),
    ]
    for req, exact in cases:
        assert form.build(data, [req]).exact is exact, req
    # at the tolerance itself (1e-9 solver units off 0) the bound is still exact; off by 1.5e-9 of one
    # solver unit it is not (the tolerance is 1e-9 of the bound, or of 1 unit when it is smaller)
    for t, exact in ((1e-12, True), (0.001 + 1.5e-12, False)):
        assert form.build(data, [RouteLimitReq("r", robots=every, max_time=t)]).exact is exact, t
        assert form.build(data, [AssignReq("a", task=0, robots=every, deadline=t)]).exact is exact, t
    # tiny costs: the tolerance is 1e-9 of the largest entry, or of 1 solver unit when all are smaller
    tiny = np.full(data.K.shape, 0.001 + 1.5e-12)  # 1.0000000015 units: off by more than 1e-9
    assert form.build(data, [RouteLimitReq("r", robots=every, max_cost=3.0, costs=tiny)]).exact is False
    # a robot without a possible move: its (R1) row is empty, and the model builds
    stuck = _on_grid().arrays()
    K0 = stuck.K.copy()
    K0[0] = np.inf
    from dataclasses import replace as _replace

    stuck = _replace(stuck, K=K0)
    assert form.build(stuck, [RouteLimitReq("r", robots=every, max_cost=3.0)]).exact
    # a matrix with infinite entries (free moves) stays exact
    K = np.full(data.K.shape, 2.0)
    K[0, 0, 1] = np.inf
    assert form.build(data, [RouteLimitReq("r", robots=every, max_cost=3.0, costs=K)]).exact


@pytest.mark.skipif(not HAS_CPSAT, reason="needs ortools")
def test_circuit_limits_exactly_on_a_plan_allow_it() -> None:
    """A route cost or end time equal to the free optimum's, or a deadline equal to a completion time."""
    inst = _on_grid()
    plans = _plans(inst)
    free_obj, free_idx, free_ev = min(((ev.objective, ix, ev) for ix, ev in plans), key=lambda x: x[0])
    assert max(len(ts) for ts in free_idx) == 2  # every move costs 2: a route of two costs 4
    last = max(free_ev.completion_times.values())
    j = inst.task_index(max(free_ev.completion_times, key=lambda t: free_ev.completion_times[t]))
    for req in (
        RouteLimitReq("r", robots=(0, 1), max_cost=4.0),
        RouteLimitReq("r", robots=(0, 1), max_time=last),
        AssignReq("a", task=j, robots=(0, 1), deadline=last),
    ):
        plan = solve(inst, commands=[Given(req=req)], method="circuit/cpsat")
        assert plan.method == "circuit/cpsat" and plan.status is Status.OPTIMAL, (req, plan.message)
        assert plan.objective == pytest.approx(free_obj, abs=1e-6), req
    # just below: the free optimum is cut off
    for req in (
        RouteLimitReq("r", robots=(0, 1), max_cost=3.999),
        RouteLimitReq("r", robots=(0, 1), max_time=last - 0.001),
    ):
        plan = solve(inst, commands=[Given(req=req)], method="circuit/cpsat")
        assert plan.objective > free_obj + 1e-6, req


@pytest.mark.parametrize("method", METHODS)
def test_first_two_slots_of_three_and_an_exclusion_with_an_absent_move(method: str) -> None:
    """``within_first=2`` below the horizon (slot positions), and (5.34) over a move no model has."""
    seen = set()
    for seed in range(6):
        inst = instance(seed, m=4, p=3)
        plans = _plans(inst)
        free_obj, free_idx, _ = min(((ev.objective, ix, ev) for ix, ev in plans), key=lambda x: x[0])
        reqs: list[Requirement] = []
        for i, ts in enumerate(free_idx):
            if len(ts) == 3:
                reqs.append(AssignReq("w2", task=ts[2], robots=(i,), within_first=2))
            if len(ts) >= 2:
                reqs.append(ExcludeReq("ex", robots=_a(i, i), a=_a(ts[0], ts[0]), b=_a(ts[0], ts[1])))
        for req in reqs:
            want = min(
                (ev.objective for ix, ev in plans if breach(req, inst, ix, ev) < 1e-9), default=math.inf
            )
            if not want > free_obj + 1e-6:
                continue
            seen.add(req.label)
            plan = solve(inst, commands=[Given(req=req)], method=method)
            assert plan.method == method and plan.status is Status.OPTIMAL, (req, plan.message)
            idx = _idx(inst, plan.routes)
            assert breach(req, inst, idx, evaluate(inst, plan.routes)) == 0.0, (req, idx)
            assert plan.objective == pytest.approx(want, abs=1e-5), (req, idx)
        if seen == {"w2", "ex"}:
            break
    assert seen == {"w2", "ex"}


class _BareCircuit:
    """A circuit index (`CircuitIndex`) without the model's cost matrix: records the rows it gets."""

    n, m, p, scale, t_hi = 2, 2, 2, 10, 100

    def __init__(self) -> None:
        self.rows: list[tuple[str, list[Any], int]] = []
        self.exact = True

    def moves(self, robots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # robot i: from the start to task 0 (column 10 + i) and from task 0 to task 1 (column 20 + i)
        i = int(robots[0])
        return _a(0, 0), _a(10 + i, 20 + i), _a(0, 1), _a(0, 1)

    def add_rows(
        self, name: str, rows: Any, *, relax: bool = True, axes: Any = ("cmd",), unit: int = 1
    ) -> None:
        self.rows.append((name, list(rows), unit))

    def inexact(self) -> None:
        self.exact = False


def test_a_circuit_route_limit_needs_costs_from_itself_or_the_index() -> None:
    with pytest.raises(ValueError, match=r"^g: the circuit form needs the route limit's costs$"):
        RouteLimitReq("g", robots=(1,), max_cost=1.0).circuit(_BareCircuit())  # type: ignore[arg-type]
    idx = _BareCircuit()
    costs = np.array([[[0.5, 9.0], [9.0, 0.25], [9.0, 9.0]], [[1.5, 9.0], [9.0, np.inf], [9.0, 9.0]]])
    RouteLimitReq("g", robots=(0, 1), max_cost=1.25, costs=costs).circuit(idx)  # type: ignore[arg-type]
    ((name, rows, unit),) = idx.rows
    assert name == "(R1)" and unit == 10 and idx.exact is False  # 0.25 and 1.25 are off the grid of 1/10
    (c0, v0, lo0, hi0), (c1, v1, lo1, hi1) = rows
    assert list(c0) == [10, 20] and list(v0) == [5, 2] and lo0 == -math.inf and hi0 == 12.0
    assert list(c1) == [11, 21] and list(v1) == [15, 0] and lo1 == -math.inf and hi1 == 12.0


# ------------------------------------------------------------------- empty index sequences


def test_requirements_given_empty_sequences() -> None:
    """Empty tuples where index arrays go (the translations convert them): no pair, no robot."""
    no_pairs: list[Requirement] = [
        ForbidReq("f", robots=(), tasks=()),  # type: ignore[arg-type]
        ExcludeReq("e", robots=(), a=(), b=()),  # type: ignore[arg-type]
    ]
    for req in no_pairs:
        np.testing.assert_array_equal(req.blocked(2, 3), np.zeros((2, 3), dtype=bool))
        np.testing.assert_array_equal(req.touched(3), np.zeros(3, dtype=bool))
    inst = instance(0)
    free = min(ev.objective for _, ev in _plans(inst))
    for method in ("exact/highs", *(["circuit/cpsat"] if HAS_CPSAT else [])):
        # an assignment to no robot cannot hold: explained by its label, or priced once with slack
        nobody = AssignReq("nobody", task=0, robots=())
        plan = solve(inst, commands=[Given(req=nobody)], method=method, on_infeasible="explain")
        assert plan.method == method and plan.status is Status.INFEASIBLE, (method, plan.reason)
        assert plan.explanation == ("conflicting command: nobody",), plan.explanation
        soft = solve(inst, commands=[Given(req=_with_slack(nobody, 2.0))], method=method)
        assert soft.method == method and soft.violated == (("nobody", 1.0),), (method, soft.violated)
        assert soft.objective == pytest.approx(free, abs=1e-3)
        # a route limit on no robot limits nothing
        limits = (RouteLimitReq("r", robots=(), max_cost=0.0), RouteLimitReq("r", robots=(), max_time=0.0))
        for limit in limits:
            plan = solve(inst, commands=[Given(req=limit)], method=method)
            assert plan.method == method and plan.reason == "named by the caller", plan.reason
            assert plan.objective == pytest.approx(free, abs=1e-3), (method, limit)


def test_exclusions_of_unequal_lengths_are_refused_by_the_circuit_form() -> None:
    from formulations.circuit import CircuitFormulation

    data = _arrays()
    bad = ExcludeReq("e", robots=_a(0, 1), a=_a(0), b=_a(1))
    with pytest.raises(ValueError, match="zip"):
        CircuitFormulation().build(data, [bad])
