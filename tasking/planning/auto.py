"""``method="auto"``: the method chosen from the instance's features and the commands.

The rules are a table (:data:`RULES`), tried in order; the first whose
condition holds and whose method is installed is chosen.  They come from the
measured benchmarks on the 2-core machine (``bench/results/``):

- ``two_rooms.md``: two rooms at p = 9 is proven in 0.43 s by circuit/CP-SAT,
  2.8 s by exact/HiGHS;
- ``random_small.md``: random 3 x 25 without time windows is proven by
  circuit/CP-SAT in 0.9-15.5 s (exact/HiGHS up to 50 s); with time windows
  colgen proves 5/5 (6-42 s), circuit/CP-SAT 3/5 in 60 s;
- ``solve_entry.md``: 5 x 50 without time windows: circuit/CP-SAT ends 60 s
  within 0.2 % of its bound; ``solve_entry_medium_tw_auto.md``: 5 x 50 with
  time windows, colgen ends 60 s with its Lagrangian bound, gaps 0.3-21.5 %;
- ``large.md``: at 10 x 100 and 20 x 200 with 10 s the portfolio (LNS + PyVRP)
  is the best plan; CP-SAT finds no plan of 10 x 30 in 2 s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from tasking.planning.registry import COLGEN_MAX_TASKS, METHODS, TAKES_DONE, is_available

__all__ = [
    "EXACT_MAX_TASKS",
    "PORTFOLIO_MAX_MOVES",
    "RULES",
    "Choice",
    "Features",
    "Rule",
    "choose",
    "features",
]

EXACT_MAX_TASKS = COLGEN_MAX_TASKS
"""Up to this many tasks ``auto`` plans with an exact method; above it with the LNS or the portfolio."""

PORTFOLIO_MAX_MOVES = 20_000_000
"""Above this many robot moves ``n (m + 1) m`` the portfolio is not chosen: the LNS alone plans better.

Memory no longer binds: the peers read the shared form (one PyVRP profile per robot class), and
the portfolio planned 100 robots of 2 classes x 2000 tasks (4e8 moves) with a process-tree peak
RSS of 0.96-1.13 GB.  But there, with --time-limit 40, the LNS alone was better than 3 of 4
portfolio runs (seed 0: -29104.5 vs -29074.5 and -29196.0; seed 1: -28581.3 vs -28517.7 twice)
and the portfolio ran 61-70 s against the LNS's 46-48 s (its peer rebuilds a 2000-task model
every epoch), over the 60 s target
(``bench/results/scale_memory.md``).  Sizes between 20 x 200 (portfolio best) and 100 x 2000 are
not measured, so the limit stays."""


@dataclass(frozen=True)
class Features:
    """What ``auto`` looks at.

    Attributes
    ----------
    n, m : int
        Robots and tasks of the instance that is planned (commands applied).
    time_windows : bool
        Some task has a release time after ``t_now`` or a finite deadline.
    hard_kinds : frozenset of str
        Hard thesis commands with MILP rows in force (class names).
    constraints : tuple
        Constraint objects in force (:mod:`tasking.constraints`).
    policy : str
        The ``on_infeasible`` policy.
    done : bool
        Tasks are already done and commands are in force (the rolling horizon).
    """

    n: int
    m: int
    time_windows: bool = False
    hard_kinds: frozenset[str] = frozenset()
    constraints: tuple[Any, ...] = ()
    policy: str = "reject"
    done: bool = False


@dataclass(frozen=True)
class Choice:
    """The chosen method and the rule that chose it (``reason``: human words)."""

    method: str
    rule: str
    reason: str


def _can(method: str, f: Features) -> bool:
    """Whether ``method``'s declared capabilities cover ``f`` (commands, constraints, size)."""
    from tasking.constraints import UnsupportedConstraintError, check_methods

    caps = METHODS[method].capabilities
    if not f.hard_kinds <= caps.hard_commands:
        return False
    if f.constraints:
        if caps.constraint_form is None:
            return False
        try:
            check_methods(f.constraints, caps.constraint_form)
        except UnsupportedConstraintError:
            return False
    if caps.max_tasks is not None and f.m > caps.max_tasks:
        return False
    if f.done and method not in TAKES_DONE:
        return False
    if not (f.hard_kinds or f.constraints) or f.policy in caps.policies:
        return True
    # a search heuristic meets the hard commands or fails (then the fallback chain plans);
    # an exact method without the policy would prove "infeasible" where the caller asked otherwise
    return f.policy == "reject" and not caps.exact


@dataclass(frozen=True)
class Rule:
    """One row of the ``auto`` table: when it applies, the method, and why (from the benchmarks)."""

    name: str
    when: Callable[[Features], bool]
    method: str
    why: str


def _small(f: Features) -> bool:
    return f.m <= EXACT_MAX_TASKS


def _peer_fits(f: Features) -> bool:
    return f.n * (f.m + 1) * f.m <= PORTFOLIO_MAX_MOVES


RULES: tuple[Rule, ...] = (
    Rule(
        "policy-needs-milp",
        lambda f: _small(f) and f.policy != "reject" and bool(f.hard_kinds or f.constraints),
        "exact/highs",
        "explain/slack of conflicting commands: the MILP's IIS and slack rows are the reference",
    ),
    Rule(
        "time-windows",
        lambda f: _small(f) and f.time_windows and _can("colgen", f),
        "colgen",
        "time windows: colgen proved random 3 x 25 time_windows 5/5 (6-42 s), circuit/CP-SAT 3/5 in 60 s",
    ),
    Rule(
        "small",
        lambda f: _small(f) and _can("circuit/cpsat", f),
        "circuit/cpsat",
        "small: circuit/CP-SAT proved two rooms p = 9 in 0.43 s (exact/HiGHS 2.8 s) and random 3 x 25 "
        "in 0.9-15.5 s (exact/HiGHS up to 50 s)",
    ),
    Rule(
        "small-milp",
        lambda f: _small(f) and _can("exact/highs", f),
        "exact/highs",
        "small, and a command or constraint only the exact MILP enforces (or CP-SAT is not installed)",
    ),
    Rule(
        "large",
        lambda f: _can("portfolio", f) and is_available("pyvrp") and _peer_fits(f),
        "portfolio",
        "large: the portfolio (LNS + PyVRP, two cores) gave the best 10 s plans on 10 x 100 and 20 x 200",
    ),
    Rule(
        "large-one-core",
        lambda f: _can("lns", f),
        "lns",
        "large, PyVRP not installed or above the size where the portfolio beat the LNS: the LNS",
    ),
    Rule(
        "fallback",
        lambda f: True,
        "exact/highs",
        "the commands need the exact MILP (e.g. a hard group at scale); greedy start, heuristic fallback",
    ),
)
"""The ``auto`` table, tried in order (``docs/concepts/auto.md``)."""


_REQ_KINDS = {
    "AssignReq": "Assign",
    "ForbidReq": "Forbid",
    "GroupReq": "Group",
    "ExcludeReq": "ExcludeSequence",
}
"""Hard thesis command behind each requirement row (interrupts become forbid rows)."""


def features(prep: Any, done: Sequence[str] = (), policy: str = "reject") -> Features:
    """The :class:`Features` of a prepared problem (:func:`tasking.commands.application.prepare`)."""
    import numpy as np

    inst = prep.instance
    constraint_labels = {c.label for c in prep.directives.constraints}
    hard = frozenset(
        _REQ_KINDS.get(type(r).__name__, "Group")  # an unknown row kind: assume the strictest
        for r in prep.requirements
        if r.slack is None and r.label not in constraint_labels
    )
    t_min = np.array([t.t_min for t in inst.tasks], dtype=float)
    t_max = np.array([t.t_max for t in inst.tasks], dtype=float)
    tw = bool(inst.tasks) and bool(np.any(t_min > inst.t_now) or np.any(np.isfinite(t_max)))
    constraints = tuple(prep.directives.constraints)
    return Features(
        n=inst.n,
        m=inst.m,
        time_windows=tw,
        hard_kinds=hard,
        constraints=constraints,
        policy=policy,
        done=bool(done) and bool(prep.directives.labels),
    )


def choose(f: Features) -> Choice:
    """The first rule of :data:`RULES` that applies to ``f`` and whose method is installed."""
    for rule in RULES:
        if is_available(rule.method) and rule.when(f):
            return Choice(rule.method, rule.name, rule.why)
    return Choice("exact/highs", "fallback", RULES[-1].why)  # exact/highs is the core
