"""The named suites of ``python -m bench run SUITE``.

Every suite is built by a function of ``quick`` (the minutes-long CI
variant), so its expansion is deterministic: the same name and options give
the same jobs in the same order.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from bench.harness.specs import (
    CaseSpec,
    CommandSpec,
    InstanceSpec,
    SpecError,
    Suite,
    colgen,
    lns,
    peer,
    planner,
    portfolio,
)
from tasking.families import FAMILIES

TWO_ROOMS = "instances/two_rooms.json"
ROBOCUP = "instances/robocup2009.json"
ROBOCUP_COMMANDS = "instances/commands/robocup2009_supervisor.json"


def two_rooms(quick: bool) -> Suite:
    return Suite(
        name="two_rooms",
        description=(
            "Two rooms (`instances/two_rooms.json`, 2 UAVs x 18 targets) at the full horizon p = 9: "
            "the best exact formulation and backend against the thesis formulation on HiGHS, "
            "in the same run and with the same time limit."
        ),
        cases=(CaseSpec(InstanceSpec(file=TWO_ROOMS, horizon=9)),),
        solvers=(planner("exact", "highs"), planner("circuit", "cpsat"), planner("thesis", "highs")),
        repeats=3,
        time_limit=5.0 if quick else 60.0,
        baseline="thesis/highs",
        quick=quick,
        notes=("Target: the proven optimum in under 1 s (wall, build + solve) with the best solver.",),
    )


def random_small(quick: bool) -> Suite:
    fams = ("uniform", "clustered") if quick else FAMILIES
    seeds = (0,) if quick else tuple(range(5))
    m = 12 if quick else 25
    cases = tuple(CaseSpec(InstanceSpec(family=f, n=3, m=m, seed=s)) for f in fams for s in seeds)
    return Suite(
        name="random_small",
        description=(
            f"Random 3 x {m} instances ({', '.join(fams)}; seeds {', '.join(map(str, seeds))}; "
            "default horizon ceil(1.25 m / n)) solved to proven optimality by the exact MILP on "
            "HiGHS and SCIP, the circuit model on CP-SAT and column generation with route "
            "enumeration (`colgen`)."
        ),
        cases=cases,
        solvers=(
            planner("exact", "highs"),
            planner("circuit", "cpsat"),
            planner("exact", "scip"),
            colgen(),
        ),
        repeats=1,
        time_limit=10.0 if quick else 60.0,
        baseline="exact/highs",
        quick=quick,
        notes=("Target: random 3 x 25 proven optimal in under 60 s.",),
    )


def large(quick: bool) -> Suite:
    sizes = ((10, 30),) if quick else ((10, 100), (20, 200))
    seeds = (0,) if quick else tuple(range(3))
    cases = tuple(
        CaseSpec(InstanceSpec(family=f, n=n, m=m, seed=s)) for n, m in sizes for f in FAMILIES for s in seeds
    )
    return Suite(
        name="large",
        description=(
            f"Large instances ({', '.join(f'{n} x {m}' for n, m in sizes)}; the four families; seeds "
            f"{', '.join(map(str, seeds))}): this library's anytime heuristic (`lns`, one core) and its "
            "portfolio (`portfolio`: lns and PyVRP side by side on two cores, both restarted from the best "
            "plan every quarter of the budget) against "
            "OR-Tools routing and PyVRP, all with the same wall-clock limit, every plan scored by this "
            "library's objective.  (The circuit model on CP-SAT finds no plan of 10 x 30 in 2 s, so it is "
            "left out here.)"
        ),
        cases=cases,
        solvers=(lns(), portfolio(), peer("ortools"), peer("pyvrp")),
        repeats=1,
        time_limit=2.0 if quick else 10.0,
        baseline="ortools",
        references=("ortools", "pyvrp"),
        quick=quick,
        notes=("Target: median quality ratio ours / peer <= 1.00 over seeds, per family and size.",),
    )


def commands(quick: bool) -> Suite:
    fams = ("uniform", "clustered")
    sizes = (12,) if quick else (12, 15, 18)
    seeds = (0,) if quick else (0, 1, 2)
    cases: list[CaseSpec] = []
    for m in sizes:
        for f in fams:
            for s in seeds:
                inst = InstanceSpec(family=f, n=3, m=m, seed=s)
                cases.append(CaseSpec(inst))
                cases.append(CaseSpec(inst, CommandSpec(count=3, seed=s)))
    return Suite(
        name="commands",
        description=(
            f"The thesis's central claim: time to the proven optimum with and without three hard "
            f"supervisor commands (Assign, Forbid, Group drawn from the seed) on random 3 x "
            f"{'/'.join(map(str, sizes))} instances ({', '.join(fams)}; seeds {', '.join(map(str, seeds))})."
        ),
        cases=tuple(cases),
        solvers=(planner("exact", "highs"), planner("circuit", "cpsat")),
        repeats=1,
        time_limit=10.0 if quick else 60.0,
        baseline=None,
        quick=quick,
        notes=("Ratio = wall seconds with commands / without, per instance and solver; < 1 means faster.",),
    )


def scenarios(quick: bool) -> Suite:
    files = (ROBOCUP, "instances/robocup2009_deadline14.json", "instances/robocup2009_deadline3_14.json")
    cases = [CaseSpec(InstanceSpec(file=f)) for f in files]
    cases.insert(1, CaseSpec(InstanceSpec(file=ROBOCUP), CommandSpec(file=ROBOCUP_COMMANDS)))
    return Suite(
        name="scenarios",
        description=(
            "The thesis scenarios of RoboCup 2009 (3 robots x 20 tasks, p = 4; with the supervisor's "
            "command file, and the deadline variants), exact and circuit against the thesis model."
        ),
        cases=tuple(cases),
        solvers=(planner("exact", "highs"), planner("circuit", "cpsat"), planner("thesis", "highs")),
        repeats=1,
        time_limit=10.0 if quick else 60.0,
        baseline="thesis/highs",
        quick=quick,
    )


def smoke(quick: bool) -> Suite:
    inst = InstanceSpec(family="uniform", n=2, m=5, seed=0)
    return Suite(
        name="smoke",
        description="Tiny sanity suite for CI: every solver kind on two small instances (one with commands).",
        cases=(
            CaseSpec(InstanceSpec(file="instances/tiny_line.json")),
            CaseSpec(inst),
            CaseSpec(inst, CommandSpec(count=2, seed=0)),
        ),
        solvers=(
            planner("exact", "highs"),
            planner("circuit", "cpsat"),
            lns(),
            peer("ortools"),
            peer("pyvrp"),
        ),
        repeats=1,
        time_limit=2.0,
        baseline="exact/highs",
        quick=quick,
    )


SUITES: dict[str, tuple[Callable[[bool], Suite], str]] = {
    "two_rooms": (two_rooms, "two_rooms.json at p = 9: exact/highs, circuit/cpsat vs thesis/highs"),
    "random_small": (random_small, "random 3 x 25, four families, 5 seeds: time to proven optimum"),
    "large": (large, "10 x 100 and 20 x 200: lns and the portfolio vs OR-Tools and PyVRP at 10 s"),
    "commands": (commands, "time to proven optimum with / without 3 hard supervisor commands"),
    "scenarios": (scenarios, "RoboCup 2009 scenarios (and supervisor commands) vs the thesis model"),
    "smoke": (smoke, "tiny sanity suite for CI (alias: quick)"),
}
"""Suite name -> (builder, one-line description)."""

ALIASES = {"quick": "smoke"}


def get_suite(
    name: str,
    quick: bool = False,
    *,
    repeats: int | None = None,
    time_limit: float | None = None,
    baseline: str | None = None,
    solvers: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
) -> Suite:
    """The suite ``name`` with the CLI overrides applied.

    ``solvers`` keeps only the solvers with these labels (in the suite's
    order); when the baseline is not among them, the first kept one is.
    ``seeds`` replaces the seeds of a suite of seeded random instances: each
    distinct case (family, size, commands) is run once per seed, and drawn
    commands keep their offset to the instance seed.

    Raises
    ------
    SpecError
        On an unknown suite or a bad override (the field is named).
    """
    key = ALIASES.get(name, name)
    if key not in SUITES:
        raise SpecError("suite", f"unknown suite {name!r}; choose from {', '.join([*SUITES, *ALIASES])}")
    suite = SUITES[key][0](quick)
    changes: dict[str, object] = {}
    if repeats is not None:
        changes["repeats"] = repeats
    if time_limit is not None:
        changes["time_limit"] = time_limit
    if baseline is not None:
        changes["baseline"] = baseline
    if solvers is not None:
        labels = [sv.label for sv in suite.solvers]
        unknown = [x for x in solvers if x not in labels]
        if unknown or not solvers:
            raise SpecError(
                "solvers", f"unknown solver(s) {', '.join(unknown)}; the suite has {', '.join(labels)}"
            )
        keep = tuple(sv for sv in suite.solvers if sv.label in solvers)
        changes["solvers"] = keep
        if changes.get("baseline", suite.baseline) not in solvers:
            changes["baseline"] = keep[0].label
        changes["references"] = tuple(r for r in suite.references if r in solvers)
    if seeds is not None:
        changes["cases"] = _reseeded(suite, seeds)
        changes["notes"] = (
            *suite.notes,
            f"Seeds set on the command line: {', '.join(map(str, seeds))} "
            "(the description above names the suite's own).",
        )
    return replace(suite, **changes) if changes else suite  # type: ignore[arg-type]


def _reseeded(suite: Suite, seeds: Sequence[int]) -> tuple[CaseSpec, ...]:
    if not seeds or any(isinstance(x, bool) or not isinstance(x, int) or x < 0 for x in seeds):
        raise SpecError("seeds", f"must be integers >= 0, got {list(seeds)}")
    if len(set(seeds)) != len(seeds):
        raise SpecError("seeds", f"repeated seed in {list(seeds)}")
    if not all(c.instance.family for c in suite.cases):
        raise SpecError("seeds", f"suite {suite.name!r} has instance files, not seeded random instances")
    templates: dict[tuple[InstanceSpec, CommandSpec | None], None] = {}
    for c in suite.cases:
        cmd = c.commands
        if cmd is not None and cmd.count:
            cmd = replace(cmd, seed=cmd.seed - c.instance.seed)  # offset to the instance seed
        templates[(replace(c.instance, seed=0), cmd)] = None
    out = []
    for inst, cmd in templates:
        for x in seeds:
            drawn = replace(cmd, seed=cmd.seed + x) if cmd is not None and cmd.count else cmd
            out.append(CaseSpec(replace(inst, seed=x), drawn))
    return tuple(out)
