"""Group rows on the MILP and user-defined linear rows on both models, against brute force (issue 19).

`test_guard_commands.py` checks `Group` with the default method, which runs the circuit model, and
no fast test reached `formulations.requirements.LinearReq` (a user's constraint written as linear
rows over model quantities: visits, arcs, scheduled flags, completion times).  Here each case is
chosen so that the unconstrained optimum breaks it, the named method must make the plan, and its
objective must equal the enumerated optimum of the plans that meet the rule, whose meaning is
checked on the routes here, not through the library's code.  OR-Tools is optional: the circuit
cases are skipped without it, the MILP (HiGHS, core) cases always run.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
import pytest
from test_guard_commands import Routes, all_routes, instance

from formulations.requirements import LinearReq, Term
from tasking import Instance, solve, validate
from tasking.commands import Group
from tasking.constraints import Constraint, UnsupportedConstraintError
from tasking.plan import Evaluation, Status, evaluate

HAS_CPSAT = importlib.util.find_spec("ortools") is not None
METHODS = [
    "exact/highs",
    pytest.param("circuit/cpsat", marks=pytest.mark.skipif(not HAS_CPSAT, reason="needs ortools")),
]
SEEDS = range(4)
Ok = Callable[[Routes, Evaluation], bool]

# one term: (quantity, task id, coefficient, robot id or None, the task it follows or None)
TermSpec = tuple[str, str, float, str | None, str | None]
RowSpec = tuple[tuple[TermSpec, ...], float, float]


@dataclass(frozen=True)
class Rows(Constraint):
    """A user's constraint given as linear rows over task and robot ids (not in the package).

    Its meaning is computed here from the routes and their schedule (`value`), independently of
    the model's quantities.
    """

    kind: ClassVar[str] = "guard_rows"
    rows: tuple[RowSpec, ...] = ()

    def describe(self) -> str:
        return f"{len(self.rows)} linear rows"

    def task_ids(self) -> tuple[str, ...]:
        return tuple(sorted({t[1] for terms, _, _ in self.rows for t in terms}))

    def robot_ids(self) -> tuple[str, ...]:
        return tuple(sorted({t[3] for terms, _, _ in self.rows for t in terms if t[3] is not None}))

    def excess(self, routes: Mapping[str, Sequence[str]], ev: Evaluation) -> float:
        """Total amount by which the rows are broken (0 when all hold)."""
        out = 0.0
        for terms, lo, hi in self.rows:
            v = sum(c * value(q, t, r, a, routes, ev) for q, t, c, r, a in terms)
            out += max(0.0, lo - v, v - hi)
        return out

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        return [f"'{self.label}' does not hold"] if self.excess(routes, evaluation) > 1e-6 else []

    def violation(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> float:
        return self.excess(routes, evaluation)

    def requirements(self, instance: Instance) -> list[LinearReq]:
        def term(q: str, t: str, c: float, r: str | None, a: str | None) -> Term:
            return Term(
                q,
                instance.task_index(t),
                coef=c,
                robot=None if r is None else instance.robot_index(r),
                after=None if a is None else instance.task_index(a),
            )

        rows = tuple((tuple(term(*t) for t in terms), lo, hi) for terms, lo, hi in self.rows)
        return [LinearReq(self.label, rows=rows, slack=self.slack)]


def value(
    q: str, t: str, r: str | None, a: str | None, routes: Mapping[str, Sequence[str]], ev: Evaluation
) -> float:
    """The model quantity ``q`` read off the routes (completion: 0 when ``t`` is not scheduled)."""
    if q == "visit":
        return float(t in routes.get(r or "", ()))
    if q == "arc":
        route = list(routes.get(r or "", ()))
        return float(any((x, y) == (a, t) for x, y in itertools.pairwise(route)))
    if q == "scheduled":
        return float(any(t in ts for ts in routes.values()))
    return float(ev.completion_times.get(t, 0.0))


def meets(cmd: Rows) -> Ok:
    """The plans that meet ``cmd``'s rows (its meaning, read off the routes)."""
    return lambda r, e: cmd.excess(r, e) <= 1e-6


def brute(inst: Instance, ok: Ok = lambda r, e: True) -> tuple[float, Routes]:
    best, arg = math.inf, {}
    for routes in all_routes(inst):
        ev = evaluate(inst, routes)
        if not ev.violations and ok(routes, ev) and ev.objective < best - 1e-9:
            best, arg = ev.objective, routes
    return best, arg


def solved_as(inst: Instance, cmd: Constraint | Group, method: str, want: float, ok: Ok) -> None:
    plan = solve(inst, commands=[cmd], method=method)
    # the named method made the plan: a crash of its model would fall back to the LNS or greedy
    assert plan.method == method and plan.reason == "named by the caller", plan.reason
    assert plan.status is Status.OPTIMAL, (plan.status, plan.message)
    assert plan.refused == () and validate(inst, plan) == []
    routes = {r: tuple(ts) for r, ts in plan.routes.items()}
    assert ok(routes, evaluate(inst, routes)), routes
    assert plan.objective == pytest.approx(want, abs=1e-5), routes


def _cases(inst: Instance, free: Routes) -> list[tuple[str, Rows]]:
    """Rows of each quantity kind that the free optimum ``free`` breaks."""
    ev = evaluate(inst, free)
    rids = [r.id for r in inst.robots]
    tids = [t.id for t in inst.tasks]
    own = {t: r for r, ts in free.items() for t in ts}
    out: list[tuple[str, Rows]] = []
    if own:
        # visit, with a lower bound: another robot must do a task the optimum gives to one robot
        t, r = next(iter(own.items()))
        other = next(x for x in rids if x != r)
        out.append(("visit_lo", Rows(rows=(((("visit", t, 1.0, other, None),), 1.0, math.inf),))))
        # visit with a coefficient and an upper bound: 2 x (r does t) <= 1
        out.append(("visit_hi", Rows(rows=(((("visit", t, 2.0, r, None),), -math.inf, 1.0),))))
    arcs = [(r, ts[k], ts[k + 1]) for r, ts in free.items() for k in range(len(ts) - 1)]
    if arcs:
        r, a, b = arcs[0]
        out.append(("arc", Rows(rows=(((("arc", b, 1.0, r, a),), -math.inf, 0.0),))))
    idle = [t for t in tids if t not in own]
    if len(own) >= 2:
        # at most one of two scheduled tasks
        a, b = sorted(own)[:2]
        out.append(
            (
                "scheduled_hi",
                Rows(
                    rows=(
                        (
                            (("scheduled", a, 1.0, None, None), ("scheduled", b, 1.0, None, None)),
                            -math.inf,
                            1.0,
                        ),
                    )
                ),
            )
        )
    if idle:
        out.append(("scheduled_lo", Rows(rows=(((("scheduled", idle[0], 1.0, None, None),), 1.0, 1.0),))))
    if own:
        # the latest task of the optimum must complete earlier (or be left out)
        t = max(own, key=lambda x: ev.completion_times[x])
        by = 0.8 * ev.completion_times[t]
        out.append(("completion", Rows(rows=(((("completion", t, 1.0, None, None),), -math.inf, by),))))
    if len(own) >= 2:
        # two rows in one block: both must hold
        (a, ra), (b, rb) = sorted(own.items())[:2]
        rows: tuple[RowSpec, ...] = (
            ((("visit", a, 1.0, ra, None),), -math.inf, 0.0),
            ((("visit", b, 1.0, rb, None),), -math.inf, 0.0),
        )
        out.append(("two_rows", Rows(rows=rows)))
    return out


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", SEEDS)
def test_user_linear_rows_bind_and_match_brute_force(method: str, seed: int) -> None:
    inst = instance(seed)
    free, free_routes = brute(inst)
    bound = set()
    for name, cmd in _cases(inst, free_routes):
        ok = meets(cmd)
        want, _ = brute(inst, ok)
        if not want > free + 1e-6:
            continue  # another plan meets the rows at the same objective: the case does not bind
        bound.add(name)
        solved_as(inst, cmd, method, want, ok)
    assert len(bound) >= 4, bound


def test_every_quantity_kind_binds_on_some_seed() -> None:
    # the test above must not pass by skipping: each kind of row binds on one of the seeds
    kinds: set[str] = set()
    for seed in SEEDS:
        inst = instance(seed)
        free, routes = brute(inst)
        for name, cmd in _cases(inst, routes):
            if brute(inst, meets(cmd))[0] > free + 1e-6:
                kinds.add(name)
    assert kinds >= {"visit_lo", "visit_hi", "arc", "scheduled_hi", "completion", "two_rows"}, kinds


@pytest.mark.parametrize("method", METHODS)
def test_soft_linear_rows_price_their_violation(method: str) -> None:
    inst = instance(0)
    free, routes = brute(inst)
    t, r = next((t, r) for r, ts in routes.items() for t in ts)
    for penalty in (0.5, 500.0):
        cmd = Rows(rows=(((("visit", t, 1.0, r, None),), -math.inf, 0.0),), hard=False, penalty=penalty)
        best = math.inf
        for rs in all_routes(inst):
            ev = evaluate(inst, rs)
            if not ev.violations:
                best = min(best, ev.objective + penalty * cmd.excess(rs, ev))
        plan = solve(inst, commands=[cmd], method=method)
        assert plan.method == method and plan.reason == "named by the caller"
        assert plan.status is Status.OPTIMAL
        got = evaluate(inst, {k: tuple(v) for k, v in plan.routes.items()})
        price = penalty * cmd.excess(plan.routes, got)
        assert got.objective + price == pytest.approx(best, abs=1e-5), penalty
        assert (price > 0) is (penalty < 1.0), penalty  # cheap: broken; dear: kept
        # the broken rows are reported under the constraint's label, by the amount
        want_violated = ((f"#0 {cmd.label}", cmd.excess(plan.routes, got)),) if price > 0 else ()
        assert [lab for lab, _ in plan.violated] == [lab for lab, _ in want_violated]
        for (_, amount), (_, excess) in zip(plan.violated, want_violated, strict=True):
            assert amount == pytest.approx(excess, abs=1e-6)
    # an impossible hard row is explained by the constraint's label
    never = Rows(rows=(((("visit", t, 1.0, r, None),), 2.0, math.inf),))  # a visit is at most 1
    explained = solve(inst, commands=[never], method=method, on_infeasible="explain")
    assert explained.status is Status.INFEASIBLE
    assert explained.explanation == (f"conflicting command: #0 {never.label}",)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("least", [None, 2])
def test_group_binds_on_each_method(method: str, seed: int, least: int | None) -> None:
    # three tasks no robot of the optimum does all (or two of, with min_tasks=2): one robot must
    inst = instance(seed, m=4, p=3) if least is None else instance(seed, m=5, p=2)
    _, free = brute(inst)
    k = 3 if least is None else least
    tids = next(
        c
        for c in itertools.combinations([t.id for t in inst.tasks], 3)
        if not any(len(set(c) & set(ts)) >= k for ts in free.values())
    )

    def ok(r: Routes, e: Evaluation) -> bool:
        return any(len(set(tids) & set(ts)) >= k for ts in r.values())

    want, _ = brute(inst, ok)
    assert want > brute(inst)[0] + 1e-6
    solved_as(inst, Group(tasks=tids, min_tasks=least), method, want, ok)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"quantity": "time", "task": 0}, "Term.quantity: unknown quantity 'time'"),
        ({"quantity": "visit", "task": 0}, "Term.robot: a visit term needs a robot"),
        ({"quantity": "arc", "task": 0}, "Term.robot: a arc term needs a robot"),
        ({"quantity": "arc", "task": 0, "robot": 0}, "Term.after: an arc term needs the task it follows"),
    ],
)
def test_a_term_missing_its_robot_or_predecessor_is_refused(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}$"):
        Term(**kwargs)
    # what each quantity needs is enough
    assert Term("scheduled", 0).coef == 1.0 and Term("completion", 1).robot is None
    assert Term("visit", 0, robot=1).after is None and Term("arc", 0, robot=1, after=2).after == 2


@pytest.mark.skipif(not HAS_CPSAT, reason="needs ortools")
def test_a_fractional_coefficient_has_no_circuit_form() -> None:
    inst = instance(0)
    cmd = Rows(rows=(((("visit", "t0", 0.5, "r0", None),), -math.inf, 0.0),))
    plan = solve(inst, commands=[cmd], method="circuit/cpsat")
    assert plan.method != "circuit/cpsat"
    assert plan.reason.endswith(
        "circuit/cpsat failed: RequirementFormError: "
        "#0 1 linear rows: the circuit form needs integer coefficients"
    ), plan.reason


@dataclass(frozen=True)
class Given(Constraint):
    """A user's constraint that hands the model a requirement object as it is (bad indices too)."""

    kind: ClassVar[str] = "guard_given"
    req: Any = None

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        return []

    def requirements(self, instance: Instance) -> list[Any]:
        return [self.req]


def _bad(robot: int, task: int) -> list[tuple[Any, str]]:
    """Each requirement kind with ``robot``/``task`` as one index, and the error it must give.

    ``"robot"``/``"task"``: the documented ``ValueError`` of the range check; ``"mask"``: a task
    index past the end that the model's ``touched``/``blocked`` masks read before the range check,
    refused there with the same ``ValueError`` naming the label (it was an ``IndexError``, against
    what ``CircuitFormulation.extend`` documents).
    """
    from formulations.requirements import (
        AssignReq,
        DifferentRobotsReq,
        ExcludeReq,
        ForbidReq,
        GroupReq,
        PrecedeReq,
        RouteLimitReq,
        SameRobotReq,
    )

    r, t, zero, one = np.array([robot]), np.array([task]), np.array([0]), np.array([1])
    late = "mask" if task >= 0 else "task"  # a negative index wraps in the masks
    return [
        (AssignReq("g", task=task, robots=(0,)), "task"),
        (AssignReq("g", task=0, robots=(robot,)), "robot"),
        (ForbidReq("g", robots=r, tasks=zero), "robot"),
        (ForbidReq("g", robots=zero, tasks=t), late),
        (GroupReq("g", tasks=(0, task)), "task"),
        (ExcludeReq("g", robots=r, a=zero, b=one), "robot"),
        (ExcludeReq("g", robots=zero, a=t, b=one), "task"),
        (ExcludeReq("g", robots=zero, a=one, b=t), late),
        (PrecedeReq("g", before=task, after=0), "task"),
        (PrecedeReq("g", before=0, after=task), late),
        (SameRobotReq("g", tasks=(0, task)), late),
        (DifferentRobotsReq("g", tasks=(task, 0)), late),
        (RouteLimitReq("g", robots=(robot,), max_cost=5.0), "robot"),
    ]


@pytest.mark.skipif(not HAS_CPSAT, reason="needs ortools")
@pytest.mark.parametrize(("robot", "task"), [(2, 4), (-1, -1), (2, -1), (-1, 4)])
def test_the_circuit_model_refuses_an_index_out_of_range(robot: int, task: int) -> None:
    inst = instance(0)  # 2 robots, 4 tasks
    for req, what in _bad(robot, task):
        plan = solve(inst, commands=[Given(req=req)], method="circuit/cpsat", time_limit=0.05)
        # the model fails: the plan falls back to another method, or none is found
        said = plan.reason if plan.method != "circuit/cpsat" else plan.message
        assert plan.method != "circuit/cpsat" or plan.status is Status.NO_SOLUTION
        if what == "mask":
            assert "circuit/cpsat failed: ValueError: g: index out of range (" in said, (req, said)
            assert "tasks 0..3)" in said and "IndexError" not in said, (req, said)
        else:
            n = {"robot": 1, "task": 3}[what]
            assert said.endswith(f"circuit/cpsat failed: ValueError: g: {what} index out of range 0..{n}"), (
                req,
                said,
            )


SOFT_KINDS = ("same_robot", "different_robots", "precede", "route_cost", "route_time")


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", SEEDS)
def test_soft_constraint_kinds_price_their_violation(method: str, seed: int) -> None:
    """Each constraint kind of `test_guard_formulations.py`, soft: the slack rows of its requirement.

    The optimum must be that of ``objective + penalty * violation`` over every plan (the kind's own
    `violation`, from `tasking.constraints`, not from the model); a cheap penalty breaks the rule,
    a dear one keeps it.  `plan.objective` excludes the penalty.
    """
    from test_guard_formulations import _binding

    inst = instance(seed)
    plans = list(all_routes(inst))
    broken = 0
    for name, cmd, _ok, _prec in _binding(inst):
        if name not in SOFT_KINDS:
            continue
        for penalty in (0.3, 300.0):
            soft: Any = replace(cmd, hard=False, penalty=penalty)  # type: ignore[call-arg]
            prec = soft.schedule_precedences(inst)
            best = math.inf
            for rs in plans:
                ev = evaluate(inst, rs, precedences=prec)
                if not ev.violations:
                    best = min(best, ev.objective + penalty * soft.violation(inst, rs, ev))
            plan = solve(inst, commands=[soft], method=method)
            assert plan.method == method and plan.reason == "named by the caller", (name, plan.reason)
            lagged = method == "circuit/cpsat" and name == "precede"
            # known defect (test_guard_formulations.py): with a lag, circuit/cpsat reports CP-SAT's
            # scaled objective, so its status is 'feasible' and its objective is off by ~5e-4
            assert plan.status is Status.OPTIMAL or lagged, (name, plan.status, plan.message)
            routes = {r: tuple(ts) for r, ts in plan.routes.items()}
            ev = evaluate(inst, routes, precedences=prec)
            price = penalty * soft.violation(inst, routes, ev)
            assert ev.objective + price == pytest.approx(best, abs=1e-5), (name, penalty, routes)
            if not lagged:
                assert plan.objective == pytest.approx(ev.objective, abs=1e-5), (name, penalty)
            broken += price > 0
    assert broken >= 3  # cheap penalties do get paid


@pytest.mark.parametrize("method", METHODS)
def test_a_conflicting_group_is_explained_or_priced_by_its_label(method: str) -> None:
    """Group t0-t2 on one robot, r0 forbidden t0 and t1, r1 forbidden t1 and t2: each robot can take one.

    ``explain`` must name the group (its rows carry its label).  ``slack`` must pay one unit: giving
    up the choice of a robot (5.33) costs 1, while a chosen robot two tasks short (5.32) would cost 2.
    """
    from tasking.commands import Forbid

    inst = instance(0)
    group = Group(tasks=("t0", "t1", "t2"))
    cmds = [group, Forbid(robots=("r0",), tasks=("t0", "t1")), Forbid(robots=("r1",), tasks=("t1", "t2"))]
    explained = solve(inst, commands=cmds, method=method, on_infeasible="explain")
    assert explained.status is Status.INFEASIBLE
    assert explained.explanation == ("conflicting command: #0 group t0, t1, t2 (one robot takes 3)",)
    priced = solve(inst, commands=cmds, method=method, on_infeasible="slack")
    assert priced.status is Status.OPTIMAL, priced.message
    assert [lab for lab, _ in priced.violated] == ["#0 group t0, t1, t2 (one robot takes 3)"]
    assert priced.violated[0][1] == pytest.approx(1.0)
    assert not {"t0", "t1"} & set(priced.routes["r0"]) and not {"t1", "t2"} & set(priced.routes["r1"])


@pytest.mark.parametrize("method", METHODS)
def test_a_row_without_terms_is_a_constant_that_holds(method: str) -> None:
    """A user's row with no terms (0 within [lo, hi]) adds nothing: the free optimum."""
    inst = instance(1)
    free, _ = brute(inst)
    cmd = Rows(rows=(((), -1.0, 1.0),))
    plan = solve(inst, commands=[cmd], method=method)
    assert plan.method == method and plan.reason == "named by the caller", plan.reason
    assert plan.status is Status.OPTIMAL and plan.objective == pytest.approx(free, abs=1e-5)


def test_a_requirement_without_forms_says_so() -> None:
    """The base translations raise naming the label and the class; the planners refuse it first."""
    from formulations.requirements import Requirement, RequirementFormError

    @dataclass(frozen=True)
    class Bare(Requirement):
        pass

    with pytest.raises(RequirementFormError, match=r"^g: Bare has no MILP form$"):
        Bare("g").milp(None, None)  # type: ignore[arg-type]
    with pytest.raises(RequirementFormError, match=r"^g: Bare has no CP-SAT circuit form$"):
        Bare("g").circuit(None)  # type: ignore[arg-type]
    with pytest.raises(UnsupportedConstraintError, match=r"Bare has no milp form"):
        solve(instance(0), commands=[Given(req=Bare("g"))], method="exact/highs")


def _assign_cases(inst: Instance) -> list[tuple[str, Any, Ok]]:
    """Assignments the free optimum breaks: a deadline it misses, a first slot, a robot it does not use."""
    from test_guard_commands import _served_late

    from tasking.commands import Assign

    _, free = brute(inst)
    out: list[tuple[str, Any, Ok]] = []
    found = _served_late(inst, free, evaluate(inst, free))
    if found is not None:
        tid, rid, dl = found

        def by(r: Routes, e: Evaluation, t: str = tid, dl: float = dl) -> bool:
            return any(t in ts for ts in r.values()) and e.completion_times[t] <= dl + 1e-9

        out.append(("deadline", Assign(task=tid, deadline=dl), by))
    later = [(t, r) for r, ts in free.items() for t in ts[1:]]
    if later:
        tid, rid = later[0]

        def first(r: Routes, e: Evaluation, t: str = tid, rid: str = rid) -> bool:
            return t in r[rid][:1]

        out.append(("within_first", Assign(task=tid, robot=rid, within_first=1), first))
    owned = [(t, r) for r, ts in free.items() for t in ts]
    if owned:
        tid, rid = owned[0]
        other = next(x.id for x in inst.robots if x.id != rid)

        def moved(r: Routes, e: Evaluation, t: str = tid, o: str = other) -> bool:
            return t in r[o]

        out.append(("robot", Assign(task=tid, robot=other), moved))
    return out


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", SEEDS)
def test_hard_assignments_bind_on_each_method(method: str, seed: int) -> None:
    """`test_guard_commands.py` checks these with the default method; here each model by name."""
    inst = instance(seed, m=4, p=3)
    free, _ = brute(inst)
    bound = 0
    for _name, cmd, ok in _assign_cases(inst):
        want, _ = brute(inst, ok)
        if not want > free + 1e-6:
            continue
        bound += 1
        solved_as(inst, cmd, method, want, ok)
    assert bound >= 2


@pytest.mark.parametrize("method", METHODS)
def test_an_impossible_assignment_is_explained_or_priced(method: str) -> None:
    """A deadline no robot can meet: ``explain`` names the assignment; ``slack`` pays the cheaper breach.

    Leaving t0 out breaks the assignment row (5.26) by 1; doing it late breaks (5.28) by the
    lateness (about 1.9 here): slack pays 1.
    """
    from tasking.commands import Assign

    inst = instance(0)
    earliest = float(inst.times[:, 0, 0].min())
    cmd = Assign(task="t0", deadline=earliest / 2)
    explained = solve(inst, commands=[cmd], method=method, on_infeasible="explain")
    assert explained.explanation == (f"conflicting command: #0 assign t0 to any robot by t={earliest / 2:g}",)
    assert earliest / 2 > 1.0
    for deadline in (earliest / 2, earliest - 0.4):  # late by more than 1 (left out), by 0.4 (done late)
        cmd = Assign(task="t0", deadline=deadline)
        priced = solve(inst, commands=[cmd], method=method, on_infeasible="slack")
        assert priced.status in (Status.OPTIMAL, Status.FEASIBLE), priced.message
        ((label, amount),) = priced.violated
        assert label.startswith("#0 assign t0")
        assert amount == pytest.approx(min(1.0, earliest - deadline), abs=1e-4), deadline


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", SEEDS)
def test_a_precedence_on_a_task_left_out_binds_p1(method: str, seed: int) -> None:
    """One task a robot (p = 1): ``after`` is scheduled by the free optimum, ``before`` is left out.

    (P1) then forces a choice: drop ``after`` or schedule ``before`` too (with the wait); brute force
    over the plans meeting that meaning gives the optimum.  The soft form pays 1 per breach of (P1).
    """
    from tasking.constraints import Precede

    inst = instance(seed, m=4, p=1)
    free, routes = brute(inst)
    on = [t for ts in routes.values() for t in ts]
    off = [t.id for t in inst.tasks if t.id not in on]
    assert on and off
    before, after = off[0], on[0]
    prec = ((before, after, 0.0),)

    def ok(r: Routes, e: Evaluation) -> bool:
        return after not in e.completion_times or before in e.completion_times

    best = math.inf
    for rs in all_routes(inst):
        ev = evaluate(inst, rs, precedences=prec)
        if not ev.violations and ok(rs, ev):
            best = min(best, ev.objective)
    assert best > free + 1e-6
    plan = solve(inst, commands=[Precede(before=before, after=after)], method=method)
    assert plan.method == method and plan.reason == "named by the caller", plan.reason
    routes_got = {r: tuple(ts) for r, ts in plan.routes.items()}
    ev = evaluate(inst, routes_got, precedences=prec)
    assert ok(routes_got, ev) and ev.objective == pytest.approx(best, abs=1e-5), routes_got
    cheap = Precede(before=before, after=after, hard=False, penalty=0.001)
    soft = solve(inst, commands=[cheap], method=method)
    assert soft.status in (Status.OPTIMAL, Status.FEASIBLE)
    assert [lab for lab, _ in soft.violated] == [f"#0 {cheap.label}"]  # cheap: broken, and said so
