"""Robot soccer role allocation (thesis 2.1.1, 7.4.4): a small kinematic world of three kid-size players.

Field (humanoid kid-size league, thesis 2.1.1): 6 m x 4 m, origin at the
centre spot, ``x`` towards the opponent goal, own goal centre at
``(-3, 0)``, opponent goal centre at ``(3, 0)``.  The own penalty area is
the rectangle ``x <= -3 + area_depth``, ``|y| <= area_width / 2`` (0.6 m x
2.2 m by default, about the kid-size goal area of the 2011 rules; a
parameter).

Roles and tactics.  The tactics are those of Table 7.4
(:data:`tasking.queries.examples.TACTICS`), roles in priority order; a role
occurring twice gets the ids ``supporter`` and ``supporter_2``.  Each role's
target is a function of the ball ``b`` (:func:`role_targets`, parameters in
:class:`RoleGeometry`, every target clamped into the field):

============== ===============================================================
striker        ``striker_behind`` behind the ball on the line from the
               opponent goal through the ball (ready to kick towards it)
goalkeeper     ``keeper_dist`` from the own goal centre towards the ball; while
               clearing, the striker's point (it goes for the ball)
libero         ``libero_dist`` from the own goal centre towards the ball,
               shifted ``libero_shift`` sideways (to the left of that line)
supporter      ``supporter_back`` behind the ball (towards the own goal) and
               ``supporter_side`` sideways towards the field's long axis (the
               second supporter towards the touchline)
assist striker ``assist_ahead`` ahead of the ball and ``assist_side``
               sideways towards the long axis
============== ===============================================================

Role costs (7.4.4): the time to reach each role's target, distance / speed,
plus a constant start-up time ``reaction`` (0.1 s), which keeps every cost
> 0 as the cost pipeline requires (0 marks a supervisor assignment).
Orientation is not modelled (the players walk omnidirectionally).

Allocation.  :class:`~tasking.allocation.allocators.PriorityRoles` (priority order,
hysteresis ``alpha``, hold ``beta`` on the injected clock) after the
supervisor's commands went through :func:`tasking.allocation.modifiers.modify_costs`.  The
dedicated goalkeeper is the thesis's fixed allocation: ``Assign``
goalkeeper to the keeper and ``Forbid`` the goalkeeper role to the others.

Distributed allocation with message delay (:class:`RoleTeam`).  No central
computer: every player runs the same allocation on its own view and takes
the role its view gives itself.  At the end of tick ``k`` every player
broadcasts its claim, since when it holds it, and its position; the
teammates use that message at tick ``k + 1 + d`` (delay ``d`` ticks).  A
player's own data are current; the ball is observed by everyone at the same
time.  When a view holds two claims of one role, the newest claim keeps it
(ties: lower player index) and the others count as free.  Supervisor
commands travel the same way: a command issued at tick ``k`` is in the
issuer's log from tick ``k + 1`` and in the teammates' logs from
``k + 1 + d``.

Inconsistency.  At every tick the *reference* allocation is the one every
player would compute from the true, current data (positions, claims of the
previous tick, the issuer's log).  The team is inconsistent when two
players claim one role, or when the set of claimed roles differs from the
reference's (a role the reference fills is unclaimed, or one it leaves out
is claimed).  With ``d = 0`` every view equals the true data, so the claims
are the reference and the team is never inconsistent.

Bound for ``d > 0``, with two field players next to the fixed goalkeeper
and a hold longer than the delay (``beta >= (d + 1) dt``):

- a command reaches the teammates ``d`` ticks after the issuer; for those
  ``d`` ticks their logs differ from the reference's;
- from the tick both have it, each decides on a view whose teammate row is
  ``d`` ticks old; two players who both switch to one role see each other's
  claim ``d`` ticks later, both still hold it, so the newest claim (the
  same in both views) keeps it at cost 0 and the other player takes the
  best role left in both views;

so an inconsistency caused by a command ends at most ``2 d`` ticks after
the command was issued, and one caused by a role switch at most ``d``
ticks after the switch.  The bound does not cover two players comparing
costs that differ by less than what a player walks in ``d`` ticks
(``d dt`` seconds of cost): each may then see the other as the better
candidate and nobody takes the role until the margin opens.

Goalkeeper clearing (7.4.4).  :class:`ClearingAgent` is an automated
supervision agent with rules on events: the keeper publishes
``ball.position`` events with ``in_area`` (1 when the ball is in the own
penalty area); two :class:`~tasking.events.Change` operators raise
``keeper.clearing.start`` (ball enters) and ``keeper.clearing.done`` (ball
leaves, after the keeper's kick); on the first the agent issues
``Forbid(others, striker)`` into the keeper's command log, on the second it
cancels that command.  While clearing, the keeper's target is the ball and
it kicks the ball towards the opponent goal when within ``kick_radius``.

Ball kinematics: constant deceleration ``ball_decel``, reflection with half
the speed at the field lines.  Opponent kicks are scripted (:class:`Kick`:
at ``time`` the ball is sent to stop at ``to``) or drawn from a seed
(:func:`random_kicks`).  Everything is deterministic: no wall clock, no
global random state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tasking.allocation.allocators import PriorityRoles, RoleState
from tasking.allocation.modifiers import modify_costs
from tasking.commands import Assign, Command, Forbid
from tasking.commands.recency import CommandLog
from tasking.events import Change, Engine, Event, Rules
from tasking.instance import Instance, InstanceError, Robot, Task
from tasking.io import instance_from_dict, instance_to_dict
from tasking.jsonfile import read_json
from tasking.queries.examples import TACTICS

__all__ = [
    "CLEARING_DONE",
    "CLEARING_START",
    "BALL_EVENT",
    "ClearingAgent",
    "Field",
    "Kick",
    "RoleGeometry",
    "RoleTeam",
    "SoccerRun",
    "SoccerScenario",
    "TeamStep",
    "clearing_rules",
    "episodes",
    "goalkeeper_commands",
    "load_soccer",
    "random_kicks",
    "reference_scenario",
    "role_costs",
    "role_ids",
    "role_targets",
    "save_soccer",
    "scenario_from_dict",
    "scenario_to_dict",
    "simulate",
    "tactic_roles",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

BALL_EVENT = "ball.position"
CLEARING_START = "keeper.clearing.start"
CLEARING_DONE = "keeper.clearing.done"


def _positive(value: Any, name: str, *, zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name}: must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero):
        raise ValueError(f"{name}: must be a finite number {'>=' if zero else '>'} 0, got {v!r}")
    return v


def _point(value: Any, name: str) -> tuple[float, float]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise ValueError(f"{name}: must be a pair of coordinates, got {value!r}")
    out = []
    for k, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
            raise ValueError(f"{name}[{k}]: must be a finite number, got {v!r}")
        out.append(float(v))
    return out[0], out[1]


# --------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class Field:
    """The kid-size field: 6 m x 4 m, origin at the centre, own goal at ``x = -length / 2``.

    Parameters
    ----------
    length, width : float
        Field size (m), thesis 2.1.1: 6 x 4.
    area_depth, area_width : float
        Own penalty area in front of the own goal (m).
    """

    length: float = 6.0
    width: float = 4.0
    area_depth: float = 0.6
    area_width: float = 2.2

    def __post_init__(self) -> None:
        for name in ("length", "width", "area_depth", "area_width"):
            object.__setattr__(self, name, _positive(getattr(self, name), f"field.{name}"))
        if self.area_depth > self.length / 2:
            raise ValueError(f"field.area_depth: {self.area_depth:g} exceeds half the length")
        if self.area_width > self.width:
            raise ValueError(f"field.area_width: {self.area_width:g} exceeds the width")

    @property
    def own_goal(self) -> tuple[float, float]:
        """Centre of the own goal line."""
        return (-self.length / 2, 0.0)

    @property
    def opponent_goal(self) -> tuple[float, float]:
        """Centre of the opponent goal line."""
        return (self.length / 2, 0.0)

    def in_own_area(self, xy: ArrayLike) -> bool:
        """Whether ``xy`` is in the own penalty area (boundary included)."""
        x, y = (float(v) for v in np.asarray(xy, dtype=np.float64).reshape(2))
        return x <= -self.length / 2 + self.area_depth and abs(y) <= self.area_width / 2

    def clamp(self, xy: FloatArray) -> FloatArray:
        """Points (..., 2) clamped into the field."""
        lo = np.array([-self.length / 2, -self.width / 2])
        return np.clip(xy, lo, -lo)


@dataclass(frozen=True)
class RoleGeometry:
    """Role parameters: where each role stands relative to the ball (m); see the module docstring."""

    striker_behind: float = 0.2
    keeper_dist: float = 0.4
    libero_dist: float = 1.0
    libero_shift: float = 0.4
    supporter_back: float = 0.8
    supporter_side: float = 0.6
    assist_ahead: float = 1.0
    assist_side: float = 0.8

    def __post_init__(self) -> None:
        for f in ("striker_behind", "keeper_dist", "libero_dist", "supporter_back", "assist_ahead"):
            object.__setattr__(self, f, _positive(getattr(self, f), f"geometry.{f}", zero=True))
        for f in ("libero_shift", "supporter_side", "assist_side"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
                raise ValueError(f"geometry.{f}: must be a finite number, got {v!r}")
            object.__setattr__(self, f, float(v))


def tactic_roles(tactic: str) -> tuple[str, ...]:
    """The roles of a Table 7.4 tactic, in priority order.

    Raises
    ------
    ValueError
        Unknown tactic; the message lists the valid ones.
    """
    try:
        return tuple(TACTICS[tactic])
    except (KeyError, TypeError):
        raise ValueError(f"tactic: unknown {tactic!r}; valid: {', '.join(TACTICS)}") from None


def role_ids(roles: Sequence[str]) -> tuple[str, ...]:
    """Unique role ids: a role's second occurrence gets ``_2`` (``supporter``, ``supporter_2``)."""
    seen: dict[str, int] = {}
    out = []
    for r in roles:
        seen[r] = seen.get(r, 0) + 1
        out.append(r.replace(" ", "_") + ("" if seen[r] == 1 else f"_{seen[r]}"))
    return tuple(out)


def _unit(v: FloatArray, default: tuple[float, float]) -> FloatArray:
    n = float(np.hypot(v[0], v[1]))
    return v / n if n > 1e-12 else np.array(default, dtype=np.float64)


def role_targets(
    roles: Sequence[str],
    ball: ArrayLike,
    *,
    field: Field | None = None,
    geometry: RoleGeometry | None = None,
    clearing: bool = False,
) -> FloatArray:
    """Target position of each role for the ball at ``ball``.

    Parameters
    ----------
    roles : sequence of str
        Role names (a tactic of Table 7.4), in priority order.
    ball : array_like, shape (2,)
        Ball position.
    field, geometry : optional
        Field and role parameters (defaults: :class:`Field`, :class:`RoleGeometry`).
    clearing : bool
        The goalkeeper clears: its target is the striker's point.

    Returns
    -------
    ndarray, shape (m, 2)
        One target per role, clamped into the field.

    Raises
    ------
    ValueError
        A role name outside Table 7.4's roles.
    """
    fld = field or Field()
    g = geometry or RoleGeometry()
    b = np.asarray(ball, dtype=np.float64).reshape(2)
    own = np.array(fld.own_goal)
    opp = np.array(fld.opponent_goal)
    behind = b - g.striker_behind * _unit(opp - b, (1.0, 0.0))
    to_ball = _unit(b - own, (1.0, 0.0))
    left = np.array([-to_ball[1], to_ball[0]])
    centre_side = -1.0 if b[1] > 0 else 1.0  # towards the long axis (y = 0)
    out = np.empty((len(roles), 2), dtype=np.float64)
    count: dict[str, int] = {}
    for k, r in enumerate(roles):
        count[r] = count.get(r, 0) + 1
        mirror = 1.0 if count[r] % 2 == 1 else -1.0
        if r == "striker":
            out[k] = behind
        elif r == "goalkeeper":
            out[k] = behind if clearing else own + g.keeper_dist * to_ball
        elif r == "libero":
            out[k] = own + g.libero_dist * to_ball + g.libero_shift * mirror * left
        elif r == "supporter":
            out[k] = b + np.array([-g.supporter_back, mirror * centre_side * g.supporter_side])
        elif r == "assist striker":
            out[k] = b + np.array([g.assist_ahead, mirror * centre_side * g.assist_side])
        else:
            valid = sorted({x for t in TACTICS.values() for x in t})
            raise ValueError(f"roles[{k}]: unknown role {r!r}; valid: {', '.join(valid)}")
    return fld.clamp(out)


def role_costs(
    positions: ArrayLike, speeds: ArrayLike, targets: ArrayLike, reaction: float = 0.1
) -> FloatArray:
    """Time for each player to reach each role's target: distance / speed + ``reaction``.

    Parameters
    ----------
    positions : array_like, shape (n, 2)
        Player positions.
    speeds : array_like, shape (n,)
        Walking speeds (> 0).
    targets : array_like, shape (m, 2)
        Role targets (:func:`role_targets`).
    reaction : float
        Start-up time added to every cost (> 0 keeps the costs valid for
        :func:`tasking.allocation.modifiers.modify_costs`).

    Returns
    -------
    ndarray, shape (n, m)
    """
    P = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    T = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(speeds, dtype=np.float64).reshape(-1)
    if v.shape[0] != P.shape[0]:
        raise ValueError(f"speeds: {v.shape[0]} speeds for {P.shape[0]} players")
    if (v <= 0).any():
        raise ValueError(f"speeds[{int(np.argmax(v <= 0))}]: must be > 0")
    d = np.hypot(P[:, None, 0] - T[None, :, 0], P[:, None, 1] - T[None, :, 1])
    return np.asarray(d / v[:, None] + float(reaction), dtype=np.float64)


# --------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Kick:
    """An opponent kick: at ``time`` the ball is sent so that it would stop at ``to``."""

    time: float
    to: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _positive(self.time, "kick.time", zero=True))
        object.__setattr__(self, "to", _point(self.to, "kick.to"))


def random_kicks(seed: int, duration: float, count: int = 3, field: Field | None = None) -> tuple[Kick, ...]:
    """``count`` opponent kicks drawn from ``seed``: the first into the own penalty area, the rest anywhere.

    Kick times are spread over ``duration`` (one per ``duration / count``
    slot, drawn inside it), so the keeper's clearing always has a chance.
    """
    fld = field or Field()
    rng = np.random.default_rng(seed)
    slot = duration / max(count, 1)
    out = []
    for k in range(count):
        t = round(k * slot + rng.uniform(0.05, 0.35) * slot, 2)
        if k == 0:
            x = -fld.length / 2 + rng.uniform(0.1, 0.9) * fld.area_depth
            y = rng.uniform(-0.8, 0.8) * fld.area_width / 2
        else:
            x = rng.uniform(-0.9, 0.6) * fld.length / 2
            y = rng.uniform(-0.9, 0.9) * fld.width / 2
        out.append(Kick(t, (round(float(x), 3), round(float(y), 3))))
    return tuple(out)


@dataclass(frozen=True)
class SoccerScenario:
    """One soccer run: field, team, tactic, allocation parameters, ball script.

    Parameters
    ----------
    players : tuple of Robot
        The three players with start ``location`` and ``speed`` (m/s).
    keeper : str
        Id of the dedicated goalkeeper (fixed allocation, clearing agent).
    tactic : str
        A tactic of Table 7.4 (default ``defensive``).
    alpha, beta : float
        Hysteresis factor and minimum hold time (s) of :class:`PriorityRoles`.
    dt : float
        Tick length (s).
    duration : float
        Simulated time (s).
    delay : int
        Message delay in ticks (``d``).
    ball : tuple of float
        Ball start position (at rest).
    kicks : tuple of Kick
        Scripted opponent kicks.
    clearing : bool
        Run the goalkeeper clearing agent.
    reaction : float
        Start-up time added to every role cost (s).
    ball_decel, kick_speed, kick_radius : float
        Rolling deceleration (m/s^2), speed of the keeper's clearing kick
        (m/s), distance at which the keeper can kick (m).
    """

    players: tuple[Robot, ...]
    keeper: str
    tactic: str = "defensive"
    alpha: float = 0.8
    beta: float = 0.5
    dt: float = 0.05
    duration: float = 12.0
    delay: int = 0
    ball: tuple[float, float] = (0.0, 0.0)
    kicks: tuple[Kick, ...] = ()
    clearing: bool = True
    reaction: float = 0.1
    ball_decel: float = 0.5
    kick_speed: float = 2.5
    kick_radius: float = 0.3
    field: Field = dataclasses.field(default_factory=Field)
    geometry: RoleGeometry = dataclasses.field(default_factory=RoleGeometry)
    name: str = "soccer"

    def __post_init__(self) -> None:
        players = tuple(self.players)
        if not players:
            raise ValueError("players: at least one player is needed")
        for k, p in enumerate(players):
            if not isinstance(p, Robot):
                raise ValueError(f"players[{k}]: must be a Robot, got {type(p).__name__}")
            if p.location is None or len(p.location) != 2:
                raise ValueError(f"players[{k}].location: a 2-D start position is needed")
        ids = [p.id for p in players]
        if len(set(ids)) != len(ids):
            raise ValueError("players: two players share an id")
        object.__setattr__(self, "players", players)
        if self.keeper not in ids:
            raise ValueError(f"keeper: {self.keeper!r} is not a player ({', '.join(ids)})")
        roles = tactic_roles(self.tactic)
        if self.clearing and ("goalkeeper" not in roles or "striker" not in roles):
            raise ValueError(f"clearing: tactic {self.tactic!r} needs a goalkeeper and a striker role")
        PriorityRoles(self.alpha, self.beta)  # validates alpha and beta
        object.__setattr__(self, "alpha", float(self.alpha))
        object.__setattr__(self, "beta", float(self.beta))
        for name in ("dt", "duration", "reaction", "ball_decel", "kick_speed", "kick_radius"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        d = self.delay
        if isinstance(d, bool) or not isinstance(d, int) or d < 0:
            raise ValueError(f"delay: must be an integer number of ticks >= 0, got {d!r}")
        if self.kick_radius <= self.geometry.striker_behind:
            raise ValueError(
                f"kick_radius: {self.kick_radius:g} must exceed geometry.striker_behind "
                f"({self.geometry.striker_behind:g}), or the keeper never reaches the ball"
            )
        object.__setattr__(self, "ball", _point(self.ball, "ball"))
        kicks = tuple(self.kicks)
        for k, kk in enumerate(kicks):
            if not isinstance(kk, Kick):
                raise ValueError(f"kicks[{k}]: must be a Kick, got {type(kk).__name__}")
        object.__setattr__(self, "kicks", tuple(sorted(kicks, key=lambda kk: kk.time)))
        if not isinstance(self.clearing, bool):
            raise ValueError(f"clearing: must be true or false, got {self.clearing!r}")

    @property
    def roles(self) -> tuple[str, ...]:
        """Role names of the tactic, priority order."""
        return tactic_roles(self.tactic)

    @property
    def role_ids(self) -> tuple[str, ...]:
        """Unique role ids (the task ids of :meth:`instance`)."""
        return role_ids(self.roles)

    @property
    def player_ids(self) -> tuple[str, ...]:
        """Player ids, in order."""
        return tuple(p.id for p in self.players)

    @property
    def keeper_index(self) -> int:
        """Index of the goalkeeper."""
        return self.player_ids.index(self.keeper)

    @property
    def ticks(self) -> int:
        """Number of simulated ticks."""
        return int(round(self.duration / self.dt))

    def start_positions(self) -> FloatArray:
        """Player start positions, shape (n, 2)."""
        return np.array([p.location for p in self.players], dtype=np.float64)

    def speeds(self) -> FloatArray:
        """Player speeds, shape (n,)."""
        return np.array([p.speed for p in self.players], dtype=np.float64)

    def instance(self) -> Instance:
        """The start situation as an instance: players x roles, role targets for the start ball.

        Row 0 of each cost matrix is :func:`role_costs` at the start (the
        ``reaction`` time is each role's ``service_time``), so ``tasking
        assign FILE --allocator priority`` allocates the start roles.
        """
        targets = role_targets(self.roles, self.ball, field=self.field, geometry=self.geometry)
        tasks = tuple(
            Task(rid, type=r.replace(" ", "_"), location=(float(x), float(y)), service_time=self.reaction)
            for rid, r, (x, y) in zip(self.role_ids, self.roles, targets.tolist(), strict=True)
        )
        return Instance(robots=self.players, tasks=tasks, horizon=1, name=self.name)


def reference_scenario() -> SoccerScenario:
    """The shipped clearing situation (``instances/soccer.json``), in the spirit of Figures 7.16-7.17.

    Defensive tactic; keeper ``p1`` on its line, field players ``p2`` and
    ``p3`` in the own half, all walking at 0.4 m/s; ball at rest at
    (0.6, 0.5).  At t = 1 s an opponent sends the ball into the corner of
    the own penalty area, (-2.6, -0.85); the keeper clears it; at t = 7 s
    an opponent plays it back to (-1.0, -0.5).  10 s at 20 ticks/s, alpha
    0.8, beta 0.5 s, no delay (the experiment varies it).
    """
    players = (
        Robot("p1", "humanoid", location=(-2.8, 0.0), speed=0.4),
        Robot("p2", "humanoid", location=(-0.6, 0.9), speed=0.4),
        Robot("p3", "humanoid", location=(-1.2, -0.9), speed=0.4),
    )
    return SoccerScenario(
        players=players,
        keeper="p1",
        ball=(0.6, 0.5),
        kicks=(Kick(1.0, (-2.6, -0.85)), Kick(7.0, (-1.0, -0.5))),
        duration=10.0,
        name="soccer_clearing",
    )


def goalkeeper_commands(scenario: SoccerScenario) -> tuple[Command, ...]:
    """The fixed goalkeeper allocation (7.4.4): assign the role to the keeper, forbid it to the others."""
    others = tuple(p for p in scenario.player_ids if p != scenario.keeper)
    ids = scenario.role_ids
    if "goalkeeper" not in ids:
        return ()
    out: list[Command] = [Assign(task="goalkeeper", robot=scenario.keeper)]
    if others:
        out.append(Forbid(robots=others, tasks=("goalkeeper",)))
    return tuple(out)


_SCALARS = ("tactic", "alpha", "beta", "dt", "duration", "delay", "clearing", "reaction")
_BALL = ("ball_decel", "kick_speed", "kick_radius")


def scenario_to_dict(scenario: SoccerScenario) -> dict[str, Any]:
    """The scenario as an instance JSON object whose ``meta.soccer`` holds the soccer parameters."""
    d = instance_to_dict(scenario.instance())
    fld, geo = scenario.field, scenario.geometry
    d["meta"] = {
        "description": (
            "Kid-size robot soccer (thesis 2.1.1, 7.4.4): 3 players x the roles of a Table 7.4 tactic; "
            "costs = time to reach each role's target for the start ball. meta.soccer drives "
            "tasking.scenarios.soccer.simulate (priority roles with hysteresis and hold, message delay, "
            "goalkeeper clearing agent)."
        ),
        "soccer": {
            "keeper": scenario.keeper,
            **{k: getattr(scenario, k) for k in _SCALARS},
            "ball": list(scenario.ball),
            "kicks": [{"time": k.time, "to": list(k.to)} for k in scenario.kicks],
            **{k: getattr(scenario, k) for k in _BALL},
            "field": {k: getattr(fld, k) for k in ("length", "width", "area_depth", "area_width")},
            "geometry": dict(vars(geo)),
        },
    }
    return d


def scenario_from_dict(data: Any, where: str = "soccer") -> SoccerScenario:
    """Build a scenario from an instance JSON object with ``meta.soccer``.

    Raises
    ------
    ValueError
        A missing or malformed field (the message names it).
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: must be a JSON object")
    inst = instance_from_dict(data)
    meta = data.get("meta")
    soc = meta.get("soccer") if isinstance(meta, Mapping) else None
    if not isinstance(soc, Mapping):
        raise ValueError(f"{where}.meta.soccer: is required")
    known = {"keeper", *_SCALARS, *_BALL, "ball", "kicks", "field", "geometry"}
    extra = sorted(set(soc) - known)
    if extra:
        raise ValueError(f"{where}.meta.soccer.{extra[0]}: unknown field")
    if "keeper" not in soc:
        raise ValueError(f"{where}.meta.soccer.keeper: is required")
    kw: dict[str, Any] = {k: soc[k] for k in (*_SCALARS, *_BALL) if k in soc}
    try:
        if "ball" in soc:
            kw["ball"] = _point(soc["ball"], "ball")
        kicks = []
        for k, kk in enumerate(soc.get("kicks", [])):
            if not isinstance(kk, Mapping) or set(kk) != {"time", "to"}:
                raise ValueError(f"kicks[{k}]: must be an object with time and to")
            kicks.append(Kick(kk["time"], _point(kk["to"], f"kicks[{k}].to")))
        kw["kicks"] = tuple(kicks)
        if "field" in soc:
            kw["field"] = Field(**dict(soc["field"]))
        if "geometry" in soc:
            kw["geometry"] = RoleGeometry(**dict(soc["geometry"]))
        scen = SoccerScenario(players=inst.robots, keeper=soc["keeper"], name=inst.name, **kw)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}.meta.soccer.{exc}") from None
    if tuple(t.id for t in inst.tasks) != scen.role_ids:
        raise ValueError(f"{where}.tasks: ids must be the roles of tactic {scen.tactic!r}: {scen.role_ids}")
    return scen


def load_soccer(path: str | Path) -> SoccerScenario:
    """Read a soccer scenario file (an instance file with ``meta.soccer``)."""
    return scenario_from_dict(read_json(path, InstanceError), str(path))


def save_soccer(scenario: SoccerScenario, path: str | Path) -> None:
    """Write ``scenario`` to ``path`` (deterministic JSON)."""
    import json

    Path(path).write_text(json.dumps(scenario_to_dict(scenario), indent=1) + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- clearing agent
def clearing_rules() -> Rules:
    """The clearing agent's operators: ball enters / leaves the own penalty area.

    Threshold changes of the ``in_area`` parameter (0 or 1) of
    ``ball.position`` events: ``keeper.clearing.start`` on the rise,
    ``keeper.clearing.done`` on the fall.
    """
    common: dict[str, Any] = {"input": BALL_EVENT, "value": "in_area", "threshold": 0.5, "reference": 0.0}
    return Rules.of(
        [
            Change(
                output=CLEARING_START, direction="increase", text="ball in the own penalty area", **common
            ),
            Change(output=CLEARING_DONE, direction="decrease", text="ball cleared", **common),
        ]
    )


@dataclass(frozen=True)
class LogChange:
    """One action of the clearing agent: a forbid issued or cancelled, at ``time``."""

    time: float
    action: str
    label: str


class ClearingAgent:
    """The goalkeeper's automated supervision agent (7.4.4), rules on events.

    Parameters
    ----------
    keeper : str
        The goalkeeper (the robot of the events).
    others : sequence of str
        The players the striker role is forbidden to while clearing.
    log : CommandLog
        The keeper's command log to extend (e.g. the fixed goalkeeper allocation).
    striker : str
        Id of the striker role.
    """

    def __init__(self, keeper: str, others: Sequence[str], log: CommandLog, striker: str = "striker") -> None:
        self.keeper = keeper
        self.others = tuple(others)
        self.striker = striker
        self.log = log
        self.changes: list[LogChange] = []
        self._active: str | None = None
        self._engine = Engine(clearing_rules().operators, sink=self._on_event)

    @property
    def clearing(self) -> bool:
        """Whether the forbid is in force (a clearing is under way)."""
        return self._active is not None

    def observe(self, time: float, ball: ArrayLike, in_area: bool) -> None:
        """Publish the ball position seen by the keeper at ``time``."""
        xy = tuple(float(v) for v in np.asarray(ball, dtype=np.float64).reshape(2))
        self._engine.push(
            Event(BALL_EVENT, time, self.keeper, location=xy, params={"in_area": float(in_area)})
        )

    def _on_event(self, ev: Event) -> None:
        if ev.type == CLEARING_START and self._active is None:
            self.log = self.log.append(Forbid(robots=self.others, tasks=(self.striker,)))
            self._active = self.log.commands[-1].label
            self.changes.append(LogChange(ev.time, "forbid", self._active))
        elif ev.type == CLEARING_DONE and self._active is not None:
            self.log = self.log.without({self._active})
            self.changes.append(LogChange(ev.time, "cancel", self._active))
            self._active = None


# --------------------------------------------------------------------------- distributed team
def _dedupe(roles: IntArray, since: FloatArray) -> IntArray:
    """Roles with each duplicated claim kept only by its newest claimant (ties: lower index)."""
    out = roles.copy()
    for j in np.unique(roles[roles >= 0]).tolist():
        holders = np.flatnonzero(roles == j)
        if holders.size > 1:
            newest = holders[np.lexsort((holders, -since[holders]))[0]]
            out[holders[holders != newest]] = -1
    return out


@dataclass(frozen=True)
class TeamStep:
    """One tick of the team: each player's claim and the reference allocation."""

    claims: tuple[int, ...]
    reference: tuple[int, ...]

    @property
    def conflict(self) -> bool:
        """Two players claim the same role."""
        held = [c for c in self.claims if c >= 0]
        return len(set(held)) != len(held)

    @property
    def inconsistent(self) -> bool:
        """A duplicate claim, or claimed roles that differ from the reference's."""
        ref = {c for c in self.reference if c >= 0}
        return self.conflict or {c for c in self.claims if c >= 0} != ref


class RoleTeam:
    """Distributed priority-role allocation with message delay (see the module docstring).

    Parameters
    ----------
    instance : Instance
        Players x roles (for resolving the command logs).
    allocator : PriorityRoles
        The allocation every player runs.
    delay : int
        Message delay in ticks.
    """

    def __init__(self, instance: Instance, allocator: PriorityRoles, delay: int = 0) -> None:
        if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
            raise ValueError(f"delay: must be an integer >= 0, got {delay!r}")
        self.instance = instance
        self.allocator = allocator
        self.delay = delay
        n = instance.n
        self.roles = np.full(n, -1, dtype=np.int64)
        self.since = np.full(n, -np.inf)
        self._history: list[tuple[IntArray, FloatArray, FloatArray]] = []  # messages sent at ticks 0, 1, ...
        self._initial: FloatArray | None = None
        self._masks: dict[CommandLog, FloatArray] = {}
        self.k = 0

    def modified(self, costs: FloatArray, log: CommandLog) -> FloatArray:
        """The costs after the commands of ``log`` (:func:`tasking.allocation.modifiers.modify_costs`).

        For finite costs > 0 the Figure 5.4 hierarchy is a fixed mask per
        log: ``inf`` where a command forbids or binds, 0 for a held
        assignment, the soft factor elsewhere.  The mask is
        ``modify_costs`` of a matrix of ones, computed once per log, so
        the result equals ``modify_costs(costs, log.resolve(...)).costs``.
        """
        mask = self._masks.get(log)
        if mask is None:
            ones = np.ones((self.instance.n, self.instance.m))
            mask = self._masks[log] = modify_costs(ones, log.resolve(self.instance)).costs
        return np.where(np.isinf(mask), np.inf, costs * mask)

    def _message(self, k: int) -> tuple[IntArray, FloatArray, FloatArray]:
        """The messages used at tick ``k``: those sent at the end of tick ``k - 1 - delay``."""
        src = k - 1 - self.delay
        if src < 0:
            n = self.instance.n
            assert self._initial is not None
            return np.full(n, -1, dtype=np.int64), np.full(n, -np.inf), self._initial
        return self._history[src]

    def step(
        self,
        now: float,
        positions: ArrayLike,
        costs_of: Callable[[FloatArray], FloatArray],
        logs: Sequence[CommandLog],
        reference_log: CommandLog,
    ) -> TeamStep:
        """Decide the roles of tick ``k`` (then ``k`` advances).

        Parameters
        ----------
        now : float
            Time of the tick (the injected clock).
        positions : array_like, shape (n, 2)
            True current player positions.
        costs_of : callable
            ``costs_of(positions)`` -> (n, m) role costs with the current ball.
        logs : sequence of CommandLog
            Each player's command log at this tick.
        reference_log : CommandLog
            The log of the reference allocation (the issuer's, newest).
        """
        P = np.asarray(positions, dtype=np.float64)
        n = self.instance.n
        if self._initial is None:
            self._initial = P.copy()
        if len(logs) != n:
            raise ValueError(f"logs: {len(logs)} logs for {n} players")
        prev_roles, prev_since = self.roles, self.since
        msg_roles, msg_since, msg_pos = self._message(self.k)
        true_costs = costs_of(P)
        ref_roles = _dedupe(prev_roles, prev_since)
        ref_state = RoleState(ref_roles, np.where(ref_roles >= 0, prev_since, -np.inf))
        ref_mod = self.modified(true_costs, reference_log)
        reference = self.allocator.step(ref_mod, ref_state, now).assignment.tasks
        claims = np.full(n, -1, dtype=np.int64)
        for i in range(n):
            view_pos = msg_pos.copy()
            view_pos[i] = P[i]
            roles = msg_roles.copy()
            since = msg_since.copy()
            roles[i], since[i] = prev_roles[i], prev_since[i]
            roles = _dedupe(roles, since)
            state = RoleState(roles, np.where(roles >= 0, since, -np.inf))
            C = true_costs if self.delay == 0 else costs_of(view_pos)
            mod = self.modified(C, logs[i])
            claims[i] = self.allocator.step(mod, state, now).assignment.tasks[i]
        self.since = np.where(
            (claims == prev_roles) & (claims >= 0), prev_since, np.where(claims >= 0, float(now), -np.inf)
        )
        self.roles = claims
        self.k += 1
        return TeamStep(tuple(int(c) for c in claims), tuple(int(c) for c in reference))

    def send(self, positions: ArrayLike) -> None:
        """Broadcast the end-of-tick messages: claims, since, positions after the move."""
        self._history.append((self.roles.copy(), self.since.copy(), np.array(positions, dtype=np.float64)))


# --------------------------------------------------------------------------- simulation
@dataclass(frozen=True)
class SoccerRun:
    """The record of one simulation.

    Attributes
    ----------
    scenario : SoccerScenario
        What was run (with the delay, alpha and beta used).
    times : ndarray, shape (T,)
        Tick times.
    ball : ndarray, shape (T, 2)
        Ball position at each tick (before the move).
    positions : ndarray, shape (T, n, 2)
        Player positions at each tick.
    claims, reference : ndarray of int, shape (T, n)
        Each player's claimed role (index into ``role_ids``, -1 none) and
        the reference allocation.
    inconsistent, conflict : ndarray of bool, shape (T,)
        Per tick (see :class:`TeamStep`).
    forbid_known : ndarray of bool, shape (T, n)
        Whether the clearing forbid is in each player's log at the tick.
    changes : tuple of LogChange
        The agent's forbid and cancel instants.
    """

    scenario: SoccerScenario
    times: FloatArray = dataclasses.field(repr=False)
    ball: FloatArray = dataclasses.field(repr=False)
    positions: FloatArray = dataclasses.field(repr=False)
    claims: IntArray = dataclasses.field(repr=False)
    reference: IntArray = dataclasses.field(repr=False)
    inconsistent: NDArray[np.bool_] = dataclasses.field(repr=False)
    conflict: NDArray[np.bool_] = dataclasses.field(repr=False)
    forbid_known: NDArray[np.bool_] = dataclasses.field(repr=False)
    changes: tuple[LogChange, ...] = ()

    @property
    def switches(self) -> tuple[int, ...]:
        """Role changes per player (the first role taken is not a switch)."""
        c = self.claims
        sw = (c[1:] != c[:-1]) & (c[:-1] >= 0)
        return tuple(int(v) for v in sw.sum(axis=0))

    @property
    def episodes(self) -> list[tuple[int, int]]:
        """Inconsistency episodes as (first tick, number of ticks)."""
        return episodes(self.inconsistent)

    def role_name(self, j: int) -> str:
        """Role id of index ``j`` (``-`` for none)."""
        return self.scenario.role_ids[j] if j >= 0 else "-"


def episodes(flags: ArrayLike) -> list[tuple[int, int]]:
    """Runs of true values as (first index, length)."""
    f = np.asarray(flags, dtype=bool)
    out = []
    k = 0
    while k < f.size:
        if f[k]:
            s = k
            while k < f.size and f[k]:
                k += 1
            out.append((s, k - s))
        else:
            k += 1
    return out


def _kick_velocity(ball: FloatArray, to: FloatArray, decel: float) -> FloatArray:
    d = to - ball
    dist = float(np.hypot(d[0], d[1]))
    if dist < 1e-12:
        return np.zeros(2)
    return np.asarray(math.sqrt(2 * decel * dist) * d / dist, dtype=np.float64)


def _roll(
    ball: FloatArray, vel: FloatArray, dt: float, decel: float, fld: Field
) -> tuple[FloatArray, FloatArray]:
    speed = float(np.hypot(vel[0], vel[1]))
    if speed <= 0:
        return ball, vel
    t_stop = min(dt, speed / decel)
    u = vel / speed
    nb = ball + u * (speed * t_stop - 0.5 * decel * t_stop**2)
    nv = u * max(speed - decel * dt, 0.0)
    half = np.array([fld.length / 2, fld.width / 2])
    for a in range(2):
        if abs(nb[a]) > half[a]:
            nb[a] = math.copysign(2 * half[a] - abs(nb[a]), nb[a])
            nv[a] = -0.5 * nv[a]
            nv[1 - a] *= 0.5
    return nb, nv


def simulate(
    scenario: SoccerScenario,
    *,
    delay: int | None = None,
    alpha: float | None = None,
    beta: float | None = None,
    ball_path: Callable[[float], tuple[float, float]] | None = None,
    move: bool = True,
) -> SoccerRun:
    """Run the soccer world for ``scenario.duration`` (deterministic).

    Parameters
    ----------
    scenario : SoccerScenario
        The situation; ``delay``, ``alpha`` and ``beta`` override its fields.
    ball_path : callable, optional
        A scripted ball trajectory ``t -> (x, y)`` replacing the kinematics
        (kicks and clearing kicks are then ignored).
    move : bool
        Players walk to their targets (``False``: they stand still, for
        testing the allocation on a given input).

    Returns
    -------
    SoccerRun
    """
    scen = replace(
        scenario,
        delay=scenario.delay if delay is None else delay,
        alpha=scenario.alpha if alpha is None else alpha,
        beta=scenario.beta if beta is None else beta,
    )
    fld, geo, dt = scen.field, scen.geometry, scen.dt
    roles, ids = scen.roles, scen.role_ids
    n, T = len(scen.players), scen.ticks
    inst = scen.instance()
    team = RoleTeam(inst, PriorityRoles(scen.alpha, scen.beta), scen.delay)
    base = CommandLog(goalkeeper_commands(scen))
    kp = scen.keeper_index
    others = [p for p in scen.player_ids if p != scen.keeper]
    agent = ClearingAgent(scen.keeper, others, base, striker="striker") if scen.clearing else None
    log_hist: list[CommandLog] = []  # log after the end of tick k
    speeds = scen.speeds()
    P = scen.start_positions()
    ball = np.array(scen.ball, dtype=np.float64)
    vel = np.zeros(2)
    kicks = list(scen.kicks)
    out_t = np.empty(T)
    out_ball = np.empty((T, 2))
    out_pos = np.empty((T, n, 2))
    out_claims = np.empty((T, n), dtype=np.int64)
    out_ref = np.empty((T, n), dtype=np.int64)
    out_inc = np.empty(T, dtype=bool)
    out_conf = np.empty(T, dtype=bool)
    out_known = np.zeros((T, n), dtype=bool)
    for k in range(T):
        now = round(k * dt, 9)
        if ball_path is not None:
            ball = np.array(_point(ball_path(now), "ball_path"), dtype=np.float64)
        clearing = agent is not None and agent.clearing

        targets = role_targets(roles, ball, field=fld, geometry=geo, clearing=clearing)

        def costs_of(pos: FloatArray, tg: FloatArray = targets) -> FloatArray:
            return role_costs(pos, speeds, tg, scen.reaction)

        own = log_hist[k - 1] if k >= 1 else base
        late = log_hist[k - 1 - scen.delay] if k - 1 - scen.delay >= 0 else base
        logs = [own if i == kp else late for i in range(n)]
        ts = team.step(now, P, costs_of, logs, own)
        out_t[k], out_ball[k], out_pos[k] = now, ball, P
        out_claims[k], out_ref[k] = ts.claims, ts.reference
        out_inc[k], out_conf[k] = ts.inconsistent, ts.conflict
        if agent is not None:
            out_known[k] = [len(lg) > len(base) for lg in logs]
        # players walk towards their claimed role's target
        if move:
            for i, j in enumerate(ts.claims):
                if j < 0:
                    continue
                d = targets[j] - P[i]
                dist = float(np.hypot(d[0], d[1]))
                step = speeds[i] * dt
                P[i] = targets[j] if dist <= step else P[i] + d * (step / dist)
        team.send(P)
        # ball: the keeper's clearing kick, the opponents' scripted kicks, rolling
        if ball_path is None:
            if (
                clearing
                and ts.claims[kp] == ids.index("goalkeeper")
                and float(np.hypot(*(P[kp] - ball))) <= scen.kick_radius
            ):
                vel = scen.kick_speed * _unit(np.array(fld.opponent_goal) - ball, (1.0, 0.0))
            while kicks and kicks[0].time <= now + 1e-9:
                vel = _kick_velocity(ball, np.array(kicks.pop(0).to), scen.ball_decel)
            ball, vel = _roll(ball, vel, dt, scen.ball_decel, fld)
        if agent is not None:
            agent.observe(now + dt, ball, fld.in_own_area(ball))
            log_hist.append(agent.log)
        else:
            log_hist.append(base)
    return SoccerRun(
        scenario=scen,
        times=out_t,
        ball=out_ball,
        positions=out_pos,
        claims=out_claims,
        reference=out_ref,
        inconsistent=out_inc,
        conflict=out_conf,
        forbid_known=out_known,
        changes=tuple(agent.changes) if agent is not None else (),
    )
