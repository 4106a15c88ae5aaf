"""Small frozen, picklable descriptions of what a benchmark run does.

A suite expands into :class:`Job` objects; each job names an instance (a
seeded random family or a file), optional supervisor commands, one solver,
a repeat index, a time limit and a seed.  Jobs carry no instance data: the
instance is generated or loaded inside the worker, so a job can be shipped
to another process or to a Dask worker as a few hundred bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tasking.commands import Assign, Command, Forbid, Group, load_commands
from tasking.families import FAMILIES, generate
from tasking.instance import Instance
from tasking.io import load_instance

ROOT = Path(__file__).resolve().parents[2]
"""Repository root: instance and command files are named relative to it."""

SOLVER_KINDS = ("planner", "lns", "peer", "custom")


class SpecError(ValueError):
    """A bad field in a benchmark spec; the message names the field."""

    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


def _resolve(path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else ROOT / p


@dataclass(frozen=True)
class InstanceSpec:
    """One instance: a seeded random family member or a JSON file.

    Parameters
    ----------
    family : str
        A :data:`tasking.families.FAMILIES` name; empty for a file.
    n, m, seed : int
        Robots, tasks and seed of the family member.
    file : str
        Instance JSON, relative to the repository root; empty for a family.
    horizon : int, optional
        Planning horizon p; default the family's or the file's.
    """

    family: str = ""
    n: int = 0
    m: int = 0
    seed: int = 0
    file: str = ""
    horizon: int | None = None

    def __post_init__(self) -> None:
        if bool(self.family) == bool(self.file):
            raise SpecError("family", "give exactly one of family and file")
        if self.family and self.family not in FAMILIES:
            raise SpecError("family", f"unknown family {self.family!r}; choose from {', '.join(FAMILIES)}")
        if self.family:
            for name, value, low in (("n", self.n, 1), ("m", self.m, 1), ("seed", self.seed, 0)):
                if isinstance(value, bool) or not isinstance(value, int) or value < low:
                    raise SpecError(name, f"must be an integer >= {low}, got {value!r}")
        if self.horizon is not None and (
            isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or self.horizon < 1
        ):
            raise SpecError("horizon", f"must be an integer >= 1, got {self.horizon!r}")

    @property
    def group(self) -> str:
        """The family name, or the file's stem for a scenario."""
        return self.family or Path(self.file).stem

    @property
    def size(self) -> str:
        """``"{n}x{m}"`` for a family member, ``"file"`` for a scenario."""
        return f"{self.n}x{self.m}" if self.family else "file"

    @property
    def label(self) -> str:
        """Short unique name, e.g. ``uniform-3x25-s0`` or ``two_rooms-p9``."""
        base = f"{self.family}-{self.n}x{self.m}-s{self.seed}" if self.family else Path(self.file).stem
        return base if self.horizon is None else f"{base}-p{self.horizon}"

    def build(self) -> Instance:
        """Generate or load the instance (with :attr:`horizon` applied)."""
        if self.family:
            return generate(self.family, self.n, self.m, self.seed, horizon=self.horizon)
        inst = load_instance(_resolve(self.file))
        if self.horizon is not None:
            inst = replace(inst, horizon=self.horizon)
        return inst


@dataclass(frozen=True)
class CommandSpec:
    """Supervisor commands in force for a case.

    Parameters
    ----------
    file : str
        A JSON command file (:func:`tasking.commands.load_commands`), relative
        to the repository root.
    count : int
        Number of hard commands drawn deterministically from ``seed`` by
        :func:`random_commands` (used when ``file`` is empty).
    seed : int
        Seed of the drawn commands.
    """

    file: str = ""
    count: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if bool(self.file) == (self.count > 0):
            raise SpecError("count", "give exactly one of file and count >= 1")
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 0:
            raise SpecError("count", f"must be an integer >= 0, got {self.count!r}")

    @property
    def label(self) -> str:
        """``file:<stem>`` or ``<count> random (seed s)``."""
        return f"file:{Path(self.file).stem}" if self.file else f"{self.count} random (seed {self.seed})"

    def build(self, instance: Instance) -> list[Command]:
        """The commands for ``instance``."""
        if self.file:
            return load_commands(_resolve(self.file))
        return random_commands(instance, self.count, self.seed)


def random_commands(instance: Instance, count: int, seed: int) -> list[Command]:
    """``count`` compatible hard commands drawn deterministically from ``seed``.

    The kinds cycle through ``Assign(task, robot)``, ``Forbid(robot, two
    tasks)`` and ``Group(two tasks)``; every command is about tasks no other
    command names, an assignment goes to a robot that can reach the task, and
    a group needs a horizon of at least 2, so the set is feasible whenever a
    robot can do both grouped tasks.

    Parameters
    ----------
    instance : Instance
        The instance the commands are about.
    count : int
        How many commands (>= 1).
    seed : int
        Seed (>= 0).

    Returns
    -------
    list of Command
        Hard commands, in stamp order.
    """
    if count < 1:
        raise SpecError("count", f"must be >= 1, got {count}")
    rng = np.random.default_rng([int(seed), 7, instance.n, instance.m])
    order = [instance.tasks[int(j)].id for j in rng.permutation(instance.m)]
    robots = [r.id for r in instance.robots]
    costs = np.asarray(instance.costs)
    out: list[Command] = []
    pos = 0
    for k in range(count):
        kind = k % 3
        need = 1 if kind == 0 else 2
        if pos + need > len(order):
            break
        chosen = order[pos : pos + need]
        pos += need
        if kind == 0:
            j = instance.task_index(chosen[0])
            able = [r for i, r in enumerate(robots) if math.isfinite(float(costs[i, 0, j]))]
            out.append(
                Assign(task=chosen[0], robot=str(able[int(rng.integers(len(able)))]) if able else None)
            )
        elif kind == 1:
            out.append(Forbid(robots=(robots[int(rng.integers(len(robots)))],), tasks=tuple(chosen)))
        elif instance.horizon >= 2:
            out.append(Group(tasks=tuple(chosen)))
    return out


@dataclass(frozen=True)
class CaseSpec:
    """One instance of a suite, with its commands.

    Parameters
    ----------
    instance : InstanceSpec
        The instance.
    commands : CommandSpec, optional
        Supervisor commands in force (none by default).
    name : str
        Case name; default ``instance.label`` (+ ``+cmd`` with commands).
    """

    instance: InstanceSpec
    commands: CommandSpec | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            object.__setattr__(self, "name", self.instance.label + ("+cmd" if self.commands else ""))

    @property
    def base(self) -> str:
        """The instance's label, shared by the with- and without-commands variants."""
        return self.instance.label

    @property
    def variant(self) -> str:
        """``"none"`` or the commands' label."""
        return self.commands.label if self.commands else "none"


@dataclass(frozen=True)
class SolverSpec:
    """One solver of a suite.

    Parameters
    ----------
    kind : {"planner", "lns", "peer", "custom"}
        ``planner``: :class:`tasking.planning.milp.Planner` with ``formulation`` and
        ``backend``; ``lns``: :func:`tasking.planning.lns.lns_plan`;
        ``peer``: :func:`tasking.planning.peers.solve_peer` with ``name``; ``custom``:
        the function ``name`` = ``"module:function"`` with the signature
        ``f(instance, horizon, commands, *, time_limit, seed)``.
    formulation, backend : str
        For ``planner``.
    name : str
        Peer name (``"ortools"``, ``"pyvrp"``) or the custom function's path.
    label : str
        Display name; default ``formulation/backend``, ``lns`` or ``name``.
    """

    kind: str
    formulation: str = ""
    backend: str = ""
    name: str = ""
    label: str = ""

    def __post_init__(self) -> None:
        if self.kind not in SOLVER_KINDS:
            raise SpecError(
                "kind", f"unknown solver kind {self.kind!r}; choose from {', '.join(SOLVER_KINDS)}"
            )
        if self.kind == "planner" and not (self.formulation and self.backend):
            raise SpecError("formulation", "a planner needs a formulation and a backend")
        if self.kind in ("peer", "custom") and not self.name:
            raise SpecError("name", f"a {self.kind} solver needs a name")
        if self.kind == "custom" and ":" not in self.name:
            raise SpecError("name", f"must be 'module:function', got {self.name!r}")
        if not self.label:
            default = {
                "planner": f"{self.formulation}/{self.backend}",
                "lns": "lns",
                "peer": self.name,
                "custom": self.name.rsplit(":", 1)[-1],
            }[self.kind]
            object.__setattr__(self, "label", default)


def planner(formulation: str, backend: str) -> SolverSpec:
    """A library formulation on a backend, e.g. ``planner("exact", "highs")``."""
    return SolverSpec("planner", formulation=formulation, backend=backend)


def lns() -> SolverSpec:
    """This library's anytime heuristic."""
    return SolverSpec("lns")


def portfolio() -> SolverSpec:
    """This library's portfolio: LNS and PyVRP cooperating.

    See :func:`tasking.planning.portfolio.portfolio_plan`.
    """
    return SolverSpec("custom", name="tasking.planning.portfolio:portfolio_plan", label="portfolio")


def colgen() -> SolverSpec:
    """This library's route-based exact method (:func:`tasking.planning.colgen.colgen_plan`)."""
    return SolverSpec("custom", name="tasking.planning.colgen:colgen_plan", label="colgen")


def peer(name: str) -> SolverSpec:
    """A peer solver (``"ortools"`` or ``"pyvrp"``)."""
    return SolverSpec("peer", name=name)


@dataclass(frozen=True)
class Job:
    """One solve: a case, a solver, a repeat; what a worker receives.

    Parameters
    ----------
    suite : str
        Suite name (reported).
    index : int
        Position in the suite's expansion (results are reported in this order).
    case : CaseSpec
        The instance and commands.
    solver : SolverSpec
        The solver.
    repeat : int
        Repeat index, from 0.
    time_limit : float
        Seconds allowed to the solver.
    seed : int
        Solver seed (the repeat index by default).
    """

    suite: str
    index: int
    case: CaseSpec
    solver: SolverSpec
    repeat: int
    time_limit: float
    seed: int


@dataclass(frozen=True)
class Suite:
    """Cases x solvers x repeats, with the settings of one benchmark.

    Parameters
    ----------
    name : str
        Suite name (the result files are named after it).
    description : str
        One paragraph for the report.
    cases, solvers : tuple
        What to run.
    repeats : int
        Runs of every case x solver.
    time_limit : float
        Seconds per solve.
    baseline : str, optional
        Label of the solver the ratios are measured against.
    references : tuple of str
        Further solvers every other solver is compared with (the ``large``
        suite compares against both peers).
    quick : bool
        Whether this is the ``--quick`` variant.
    """

    name: str
    description: str
    cases: tuple[CaseSpec, ...]
    solvers: tuple[SolverSpec, ...]
    repeats: int = 1
    time_limit: float = 60.0
    baseline: str | None = None
    references: tuple[str, ...] = ()
    quick: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not self.cases:
            raise SpecError("cases", "a suite needs at least one case")
        if not self.solvers:
            raise SpecError("solvers", "a suite needs at least one solver")
        labels = [s.label for s in self.solvers]
        if len(set(labels)) != len(labels):
            raise SpecError("solvers", f"duplicate solver labels in {labels}")
        names = [c.name for c in self.cases]
        if len(set(names)) != len(names):
            raise SpecError("cases", "duplicate case names")
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise SpecError("repeats", f"must be an integer >= 1, got {self.repeats!r}")
        if not (self.time_limit > 0 and math.isfinite(self.time_limit)):
            raise SpecError("time_limit", f"must be a finite number of seconds > 0, got {self.time_limit!r}")
        for ref in (self.baseline, *self.references):
            if ref is not None and ref not in labels:
                raise SpecError("baseline", f"{ref!r} is not a solver of the suite ({', '.join(labels)})")

    def jobs(self) -> list[Job]:
        """Every solve, repeats outermost (so slow drift in load hits every solver alike)."""
        out: list[Job] = []
        for r in range(self.repeats):
            for case in self.cases:
                for s in self.solvers:
                    out.append(Job(self.name, len(out), case, s, r, self.time_limit, r))
        return out
