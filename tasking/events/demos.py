"""The demonstrations of thesis 4.1.4 and 7.3 as rules and streams.

Each ``*_rules()`` returns the :class:`~tasking.events.config.Rules` of one
example and each ``*_stream()`` a small deterministic event stream for it;
the tests check their exact outputs and ``instances/events/`` ships the
rules files and streams written from them.

- USAR stuck detection: the sequence E3 ("wants to move", with the
  desired velocity), ¬E2 ("moved"), interrupted by E4 ("wants to stop"),
  within a timespan derived from the velocity in E3.
- DRC ladder stability: at least 3 of the 4 contacts, literally as the
  thesis's or of four ands, or as ``And(min_count=3)``.
- Soccer kick stability: stable (kick, ¬fall) and unstable (kick, fall)
  kicks per kick type, counted over 3 minutes, and their ratio.
- Production: the collection {leg, leg, leg, leg, seat} that makes a
  machine ready.
- Soccer trend monitoring (7.3): goals from the referee box's score,
  own and opponent runs (three goals without the other team scoring), and
  superiority over the last n goals.
- A simulated USAR mission stream for bandwidth figures.
"""

from __future__ import annotations

import json
import math
import random
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tasking.events.config import Rules
from tasking.events.errors import EventError, check_number
from tasking.events.event import Criticality, Event, Image, MapExcerpt
from tasking.events.expr import Expression
from tasking.events.operators import Change, Filter, OperatorSpec, Or
from tasking.events.policies import ConflictMode, Policy, PolicySet, TagPolicy
from tasking.events.sequence import FollowedBy as Seq
from tasking.events.sequence import Negation
from tasking.events.tags import TagConfig
from tasking.events.watchdog import SignOfLife
from tasking.events.windows import And, Count, Gather

__all__ = [
    "LADDER_CONTACTS",
    "TREND_NS",
    "Goal",
    "goal_events",
    "kick_stability_rules",
    "kick_stream",
    "ladder_rules",
    "ladder_stream",
    "load_goals",
    "production_rules",
    "production_stream",
    "soccer_policies",
    "soccer_trend_rules",
    "usar_mission_rules",
    "usar_mission_stream",
    "usar_policy_sets",
    "usar_stuck_rules",
    "usar_stuck_stream",
]

W = Criticality.WARNING
E = Criticality.ERROR


# --------------------------------------------------------------------------- USAR stuck
def _stuck_operators(per_robot: bool) -> list[OperatorSpec]:
    return [
        Change(
            output="robot.moved",
            input="robot.pose",
            value="location",
            delta=0.5,
            per_robot=per_robot,
            text="moved {change} m",
        ),
        Seq(
            output="robot.stuck",
            first="motion.wantsToMove",
            second="!robot.moved",
            within=Expression("0.75 / max(velocity, 0.05)"),
            interrupt=("motion.wantsToStop",),
            max_pending=1,
            criticality=W,
            per_robot=per_robot,
            text="no progress for {within} s although the robot wants to move",
        ),
    ]


def usar_stuck_rules() -> Rules:
    """E2 ``robot.moved`` (pose changed > 0.5 m), E5 ``robot.stuck`` = (E3, ¬E2) interrupted by E4.

    The timespan is ``0.75 / max(velocity, 0.05)`` s: the time to cover
    1.5 times the 0.5 m threshold at the desired velocity of E3.
    """
    return Rules.of(_stuck_operators(per_robot=False))


def usar_stuck_stream(robot: str = "ugv1") -> list[Event]:
    """A robot driving at 0.25 m/s until t=4, blocked at x=1 afterwards, giving up at t=12.5.

    Poses every 0.5 s (t = 0..15), ``motion.wantsToMove`` (velocity 0.25)
    every second for t = 0..12, ``motion.wantsToStop`` at 12.5, 13.5, 14.5.
    """
    evs: list[Event] = []
    for k in range(31):
        t = k * 0.5
        x = 0.25 * t if t <= 4 else 1.0
        evs.append(Event("robot.pose", t, robot, location=(x, 0.0)))
        if t == int(t) and t <= 12:
            evs.append(Event("motion.wantsToMove", t, robot, params={"velocity": 0.25}))
        if t in (12.5, 13.5, 14.5):
            evs.append(Event("motion.wantsToStop", t, robot))
    return evs


# --------------------------------------------------------------------------- DRC ladder
LADDER_CONTACTS = (
    "ladder.contact.leftHand",
    "ladder.contact.rightHand",
    "ladder.contact.leftFoot",
    "ladder.contact.rightFoot",
)


def ladder_rules(literal: bool = True, within: float = 1.0) -> Rules:
    """``ladder.stable``: at least 3 of the 4 contact events within ``within``.

    ``literal``: the thesis's (E5 and E6 and E7) or (E5 and E6 and E8) or
    (E5 and E7 and E8) or (E6 and E7 and E8), four ands and an or that
    raises once per instant; otherwise one ``And(min_count=3)``.
    """
    if not literal:
        return Rules.of([And(output="ladder.stable", events=LADDER_CONTACTS, within=within, min_count=3)])
    ops: list[OperatorSpec] = []
    names = []
    for k, left_out in enumerate(reversed(LADDER_CONTACTS)):
        triple = tuple(c for c in LADDER_CONTACTS if c != left_out)
        name = f"ladder.three.{k + 1}"
        names.append(name)
        ops.append(And(output=name, events=triple, within=within))
    ops.append(Or(output="ladder.stable", events=tuple(names), once_per_instant=True))
    return Rules.of(ops)


def ladder_stream(robot: str = "atlas") -> list[Event]:
    """Ladder contacts reported every second while they are safe.

    All four until t=3, then the right hand is released (last at 2.25), the
    left foot slips after 5.5; t = 0..8.75. Phases: left hand at k, right
    hand at k+0.25, left foot at k+0.5, right foot at k+0.75.
    """
    last = {
        "ladder.contact.leftHand": 8.0,
        "ladder.contact.rightHand": 2.25,
        "ladder.contact.leftFoot": 5.5,
        "ladder.contact.rightFoot": 8.75,
    }
    evs = []
    for k in range(9):
        for phase, c in enumerate(LADDER_CONTACTS):
            t = k + 0.25 * phase
            if t <= last[c]:
                evs.append(Event(c, t, robot))
    return evs


# --------------------------------------------------------------------------- soccer kicks
def kick_stability_rules(
    kick_types: Sequence[str] = ("forward", "side"), *, within: float = 2.0, window: float = 180.0
) -> Rules:
    """Kick stability per kick type j.

    ``kick.j.stable`` (kick, ¬fall within 2 s), ``kick.j.unstable`` (kick,
    fall within 2 s), their counts over 3 minutes (``kick.j.stability``) and
    the ratio stable/unstable (``kick.j.ratio``, ``None`` while there is no
    unstable kick).

    The operators are per robot: one robot's fall says nothing about another's kick.
    """
    ops: list[OperatorSpec] = []
    for j in kick_types:
        kick = f"kick.{j}"
        ops += [
            Seq(output=f"{kick}.stable", first=kick, second="!robot.fall", within=within, per_robot=True),
            Seq(output=f"{kick}.unstable", first=kick, second="robot.fall", within=within, per_robot=True),
            Count(
                output=f"{kick}.stability",
                events=(f"{kick}.stable", f"{kick}.unstable"),
                labels=("stable", "unstable"),
                within=window,
                per_robot=True,
            ),
            Filter(
                output=f"{kick}.ratio",
                events=(f"{kick}.stability",),
                compute=(("ratio", Expression("stable / unstable if unstable > 0 else None")),),
                text="kick " + j + ": {stable} stable, {unstable} unstable in 3 min",
            ),
        ]
    return Rules.of(ops)


def kick_stream(robot: str = "dribbler1") -> list[Event]:
    """One robot's kicks and falls.

    Forward kicks at 10, 30, 50, 70, 200; side kicks at 20, 40, 90; falls at
    31, 41.5, 120; the end of the match at 210.
    """
    evs = [Event("kick.forward", t, robot) for t in (10.0, 30.0, 50.0, 70.0, 200.0)]
    evs += [Event("kick.side", t, robot) for t in (20.0, 40.0, 90.0)]
    evs += [Event("robot.fall", t, robot, criticality=W) for t in (31.0, 41.5, 120.0)]
    evs.append(Event("match.end", 210.0, "referee"))
    return sorted(evs, key=lambda e: e.time)


# --------------------------------------------------------------------------- production
def production_rules() -> Rules:
    """``machine.b.ready``: the collection {leg, leg, leg, leg, seat} at machine b."""
    return Rules.of(
        [
            Gather(
                output="machine.b.ready",
                require=(("material.leg", 4), ("material.seat", 1)),
                text="machine b can produce a chair",
            )
        ]
    )


def production_stream() -> list[Event]:
    """Legs at 1, 2, 4, 5, 6, 7, 8, 10, 11; seats at 3, 9, 12 (placed by two robots)."""
    legs = (1.0, 2.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 11.0)
    seats = (3.0, 9.0, 12.0)
    evs = [Event("material.leg", t, "agv1" if t % 2 else "agv2") for t in legs]
    evs += [Event("material.seat", t, "agv2") for t in seats]
    return sorted(evs, key=lambda e: e.time)


# --------------------------------------------------------------------------- soccer trend (7.3)
TREND_NS = (2, 3, 4, 5)


@dataclass(frozen=True)
class Goal:
    """A goal of the match: time in seconds from kick-off and the scoring team."""

    time: float
    team: str

    def __post_init__(self) -> None:
        check_number(self.time, "goal.time")
        if self.team not in ("own", "opponent"):
            raise EventError("goal.team", f"must be 'own' or 'opponent', got {self.team!r}")


def load_goals(path: str | Path) -> tuple[tuple[Goal, ...], dict[str, Any]]:
    """The goals of a goal-sequence file and the file's other fields (periods, notes)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise EventError(str(p), f"cannot be read as JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("goals"), list):
        raise EventError(f"{p}: goals", "must be a list of {time, team}")
    goals = []
    for i, g in enumerate(data["goals"]):
        if not isinstance(g, dict) or set(g) != {"time", "team"}:
            raise EventError(f"{p}: goals[{i}]", "must be an object {time, team}")
        try:
            goals.append(Goal(g["time"], g["team"]))
        except EventError as exc:
            raise EventError(f"{p}: goals[{i}].{exc.field.split('.')[-1]}", exc.problem) from None
        if i and goals[-1].time < goals[-2].time:
            raise EventError(f"{p}: goals[{i}].time", "goals must be in time order")
    meta = {k: v for k, v in data.items() if k != "goals"}
    return tuple(goals), meta


def goal_events(goals: Iterable[Goal], robot: str = "referee") -> list[Event]:
    """The referee box's ``referee.score`` events: 0:0 at kick-off (t=0), then after each goal."""
    own = opp = 0
    evs = [Event("referee.score", 0.0, robot, params={"own": 0, "opponent": 0})]
    for g in goals:
        if g.team == "own":
            own += 1
        else:
            opp += 1
        evs.append(Event("referee.score", g.time, robot, params={"own": own, "opponent": opp}))
    return evs


def soccer_trend_rules(ns: Sequence[int] = TREND_NS) -> Rules:
    """Soccer trend monitoring (7.3).

    Goals E1/E2 are raises of the score, runs are sequences of sequences
    (``partial.run.own`` = (E1, E1), ``run.own`` = (``partial.run.own``, E1),
    both interrupted by E2), superiority over the last n goals is a count
    (``goals.lastN``) and three filters (``superiority.own|opponent|balanced.lastN``).
    """
    ops: list[OperatorSpec] = [
        Change(output="goal.own", input="referee.score", value="own", delta=0, direction="increase"),
        Change(
            output="goal.opponent", input="referee.score", value="opponent", delta=0, direction="increase"
        ),
    ]
    for team, other, crit in (("own", "opponent", Criticality.INFORMATION), ("opponent", "own", W)):
        ops += [
            Seq(
                output=f"partial.run.{team}",
                first=f"goal.{team}",
                second=f"goal.{team}",
                interrupt=(f"goal.{other}",),
            ),
            Seq(
                output=f"run.{team}",
                first=f"partial.run.{team}",
                second=f"goal.{team}",
                interrupt=(f"goal.{other}",),
                criticality=crit,
                text=f"{team} run: three goals without the other team scoring",
            ),
        ]
    for n in ns:
        trend = f"goals.last{n}"
        full = f"count == {n}"
        ops.append(
            Count(
                output=trend,
                events=("goal.own", "goal.opponent"),
                labels=("own", "opponent"),
                last=n,
            )
        )
        for name, cond in (
            ("own", "own > opponent"),
            ("opponent", "own < opponent"),
            ("balanced", "own == opponent"),
        ):
            ops.append(
                Filter(
                    output=f"superiority.{name}.last{n}",
                    events=(trend,),
                    condition=Expression(f"{full} and {cond}"),
                )
            )
    tags = TagConfig(
        manual=(("trend", ("run.own", "run.opponent", "superiority.*")), ("last3", ("superiority.*.last3",)))
    )
    return Rules.of(ops, tags)


def soccer_policies() -> PolicySet:
    """Silent; goals, runs and the superiority over the last 3 goals are sent.

    ``S- superiority`` conflicts with ``S+ trend`` (suppressed, last wins),
    then ``S+ last3`` sends those over the last 3 goals.
    """
    sp, sm = Policy.SEND, Policy.SUPPRESS
    return PolicySet(
        mission="soccer-trend",
        default=sm,
        mode=ConflictMode.LAST_WINS,
        policies=(
            TagPolicy("goal", sp),
            TagPolicy("trend", sp),
            TagPolicy("superiority", sm),
            TagPolicy("last3", sp),
        ),
    )


# --------------------------------------------------------------------------- USAR mission
def usar_mission_rules() -> Rules:
    """Rules of the simulated USAR mission.

    Moved and stuck per robot, battery low and critical, the sign-of-life
    watchdog, victim hot spots, and the topics of 4.2.2.
    """
    ops = _stuck_operators(per_robot=True)
    ops += [
        Change(
            output="battery.low",
            input="battery.level",
            value="level",
            threshold=20.0,
            direction="decrease",
            criticality=W,
            per_robot=True,
            text="battery below 20 %",
        ),
        Change(
            output="battery.critical",
            input="battery.level",
            value="level",
            threshold=10.0,
            direction="decrease",
            criticality=E,
            per_robot=True,
            text="battery below 10 %",
        ),
        SignOfLife(period=1.0, factor=3.0, restored="signOfLife.restored"),
        Count(
            output="victim.hotspot",
            events=("victim.seeEvidence",),
            within=30.0,
            at_least=3,
            criticality=W,
            text="{count} pieces of victim evidence within 30 s",
        ),
        Negation(output="team.silent", event="victim.seeEvidence", within=60.0, repeat=True),
    ]
    tags = TagConfig(
        manual=(
            ("robot.status", ("signOfLife", "signOfLife.*", "battery.*", "sensor.*")),
            ("task execution", ("victim.found", "victim.exploreHypothesis")),
            ("perception", ("victim.seeEvidence", "victim.hotspot")),
            ("navigation", ("robot.pose", "robot.moved", "robot.stuck", "map.*", "motion.*")),
            ("progress", ("robot.moved",)),
        )
    )
    return Rules.of(ops, tags)


def usar_policy_sets() -> dict[str, PolicySet]:
    """Policy sets compared in the bandwidth benchmark (``all`` sends every event)."""
    sp, sm = Policy.SEND, Policy.SUPPRESS
    return {
        "all": PolicySet(mission="all"),
        "supervision": PolicySet(
            mission="usar-supervision",
            default=sm,
            mode=ConflictMode.ASK,
            policies=(
                TagPolicy("criticality.warning", sp),
                TagPolicy("criticality.error", sp),
                TagPolicy("victim", sp),
                TagPolicy("progress", sp),
                TagPolicy("perception", sm),
            ),
            answers=(("victim.seeEvidence", sm), ("victim.hotspot", sp)),
        ),
        "critical": PolicySet(
            mission="usar-critical",
            default=sm,
            policies=(TagPolicy("criticality.warning", sp), TagPolicy("criticality.error", sp)),
        ),
        "no-navigation": PolicySet(
            mission="usar-no-navigation",
            default=sp,
            policies=(
                TagPolicy("navigation", sm),
                TagPolicy("robot.status", sm),
                TagPolicy("criticality.warning", sp),
                TagPolicy("criticality.error", sp),
            ),
        ),
    }


def _grid(rng: random.Random, size: int) -> tuple[tuple[int, ...], ...]:
    return tuple(tuple(rng.choice((0, 0, 0, 100, -1)) for _ in range(size)) for _ in range(size))


def usar_mission_stream(
    seed: int = 0,
    duration: float = 120.0,
    robots: Sequence[str] = ("ugv1", "ugv2", "uav1"),
) -> list[Event]:
    """A simulated USAR mission: what the robots would send without any policy.

    Per robot: sign of life every second, pose every 0.5 s, the wish to
    move (with velocity) or to stop every second, battery level every 1 %,
    a map excerpt (12 x 12 cells and the path) every 10 s; victim evidence
    with a small inline image now and then, a few found victims, a stuck
    phase of ``ugv2`` (t = 40..70), a communication gap of ``uav1``
    (t = 80..90) whose battery runs low, and a sensor failure of ``ugv1``.
    Deterministic for a seed; times are rounded to milliseconds.
    """
    rng = random.Random(seed)
    evs: list[Event] = []
    img = bytes(rng.randrange(256) for _ in range(600))
    for r_i, robot in enumerate(robots):
        x, y = 2.0 * r_i, 0.0
        heading = rng.uniform(0, 2 * math.pi)
        battery = (100.0, 70.0, 42.0)[r_i % 3]
        drain = (0.05, 0.1, 0.15)[r_i % 3]
        reported = math.floor(battery)
        path: list[tuple[float, float]] = [(x, y)]
        stuck = (40.0, 70.0) if robot == "ugv2" else None
        gap = (80.0, 90.0) if robot == "uav1" else None
        speed = 0.6 if robot.startswith("uav") else 0.3
        for k in range(int(duration * 2)):
            t = round(k * 0.5 + 0.01 * r_i, 3)
            if gap is not None and gap[0] <= t < gap[1]:
                continue
            blocked = stuck is not None and stuck[0] <= t < stuck[1]
            idle = 100.0 <= t < 105.0
            if not blocked and not idle:
                heading += rng.uniform(-0.3, 0.3)
                x += 0.5 * speed * math.cos(heading)
                y += 0.5 * speed * math.sin(heading)
            evs.append(Event("robot.pose", t, robot, location=(round(x, 3), round(y, 3))))
            if k % 2 == 0:
                evs.append(Event("signOfLife", t, robot))
                if idle:
                    evs.append(Event("motion.wantsToStop", t, robot))
                else:
                    evs.append(Event("motion.wantsToMove", t, robot, params={"velocity": speed}))
            battery -= drain
            if math.floor(battery) < reported:
                reported = math.floor(battery)
                evs.append(Event("battery.level", t, robot, params={"level": reported}))
            if k % 20 == 0:
                path.append((round(x, 3), round(y, 3)))
                excerpt = MapExcerpt(
                    origin=(round(x - 3, 3), round(y - 3, 3)),
                    resolution=0.5,
                    cells=_grid(rng, 12),
                    path=tuple(path[-10:]),
                )
                evs.append(Event("map.excerpt", t, robot, location=(round(x, 3), round(y, 3)), map=excerpt))
            if rng.random() < 0.01:
                conf = round(rng.uniform(0.3, 0.9), 2)
                evs.append(
                    Event(
                        "victim.seeEvidence",
                        t,
                        robot,
                        location=(round(x, 3), round(y, 3)),
                        image=Image(data=img[: 200 + rng.randrange(400)]),
                        text="thermal evidence, certainty {certainty}",
                        params={"certainty": conf},
                    )
                )
                if conf > 0.8:
                    evs.append(
                        Event(
                            "victim.found",
                            t,
                            robot,
                            location=(round(x, 3), round(y, 3)),
                            image=Image(uri=f"images/{robot}-{k}.png"),
                        )
                    )
            if robot == "ugv1" and k == 150:
                evs.append(
                    Event(
                        "sensor.failure",
                        t,
                        robot,
                        criticality=E,
                        text="{sensor} stopped",
                        params={"sensor": "thermal camera"},
                    )
                )
    evs.sort(key=lambda e: e.time)
    return evs


def write_instances(directory: str | Path) -> list[Path]:
    """Write the shipped example files of ``instances/events/`` (except the goal sequence).

    ``usar_rules.json``, ``usar_policies.json``, ``usar_stream.jsonl``,
    ``soccer_rules.json``, ``soccer_policies.json`` and
    ``soccer_referee.jsonl`` (from ``soccer_goals.json``, which must exist).
    """
    from tasking.events.config import save_rules
    from tasking.events.policies import save_policies
    from tasking.events.replay import write_stream

    d = Path(directory)
    out = []
    save_rules(
        d / "usar_rules.json",
        usar_mission_rules(),
        description="USAR mission (thesis 4.1.4, 4.2): moved, stuck, battery, sign of life, "
        "victim hot spots; topics of 4.2.2",
    )
    save_policies(d / "usar_policies.json", usar_policy_sets()["supervision"])
    write_stream(d / "usar_stream.jsonl", usar_mission_stream())
    save_rules(
        d / "soccer_rules.json",
        soccer_trend_rules(),
        description="Soccer trend monitoring (thesis 7.3): goals, runs, superiority over the "
        "last n = 2..5 goals",
    )
    save_policies(d / "soccer_policies.json", soccer_policies())
    goals, _ = load_goals(d / "soccer_goals.json")
    write_stream(d / "soccer_referee.jsonl", goal_events(goals))
    for name in (
        "usar_rules.json",
        "usar_policies.json",
        "usar_stream.jsonl",
        "soccer_rules.json",
        "soccer_policies.json",
        "soccer_referee.jsonl",
    ):
        out.append(d / name)
    return out


if __name__ == "__main__":  # pragma: no cover
    import sys

    for path in write_instances(sys.argv[1] if len(sys.argv) > 1 else "instances/events"):
        print(path)
