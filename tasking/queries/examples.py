"""The query examples of the thesis's reference problems (5.1.3) as small constructors.

Each constructor returns a :class:`~tasking.queries.query.Query` whose
``default_mode`` is the mode the thesis gives; a mode policy for the type or
one of its tags overrides it.

================================  ===========================  ==========
example                           type                         mode
================================  ===========================  ==========
victim verification (Rescue)      ``rescue.victim.verify``     SD or AC
object recognition (Rescue)       ``rescue.object.recognize``  AV
autonomy mode of a state (DRC)    ``drc.state.autonomy``       AD, SD, AC
state-transition monitor (DRC)    ``drc.state.transition``     AA or AC
tactics change (soccer)           ``soccer.tactics.change``    AV or AC
role change (soccer)              ``soccer.role.change``       AV or AC
scarce material (production)      ``production.material``      SD or AC
================================  ===========================  ==========

:class:`DrcStateMachine` shows the DRC pattern: entering a state with
several autonomy modes asks the autonomy query; leaving it asks the
transition monitor, answered by :func:`grasp_check` (AA) or the supervisor.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from tasking.queries.errors import QueryError
from tasking.queries.manager import DecisionFunction, QueryHandle, QueryManager
from tasking.queries.modes import Mode
from tasking.queries.query import AnswerValue, Query

__all__ = [
    "AUTONOMY_MODES",
    "DRC_AUTONOMY",
    "DRC_TRANSITION",
    "OBJECT_RECOGNITION",
    "PRODUCTION_MATERIAL",
    "SOCCER_ROLE",
    "SOCCER_TACTICS",
    "TACTICS",
    "VICTIM_VERIFICATION",
    "DrcStateMachine",
    "drc_autonomy_mode",
    "drc_transition_monitor",
    "grasp_check",
    "object_recognition",
    "scarce_material",
    "soccer_role_change",
    "soccer_tactics_change",
    "victim_verification",
]

VICTIM_VERIFICATION = "rescue.victim.verify"
OBJECT_RECOGNITION = "rescue.object.recognize"
DRC_AUTONOMY = "drc.state.autonomy"
DRC_TRANSITION = "drc.state.transition"
SOCCER_TACTICS = "soccer.tactics.change"
SOCCER_ROLE = "soccer.role.change"
PRODUCTION_MATERIAL = "production.material"

AUTONOMY_MODES = ("autonomous", "supervised", "teleoperation")
"""DRC autonomy modes of a state, from fully autonomous to complete teleoperation."""

TACTICS: Mapping[str, tuple[str, str, str, str]] = {
    "defensive": ("striker", "goalkeeper", "libero", "supporter"),
    "medium": ("striker", "goalkeeper", "supporter", "supporter"),
    "offensive": ("striker", "goalkeeper", "assist striker", "supporter"),
    "very_offensive": ("striker", "assist striker", "supporter", "supporter"),
}
"""The soccer tactics of thesis Table 7.4: the roles 1-4 of each."""


def _mode(mode: Mode | str, allowed: Sequence[Mode], what: str) -> Mode:
    m = Mode.parse(mode)
    if m not in allowed:
        raise QueryError("mode", f"{what} is asked in {' or '.join(a.value for a in allowed)}, got {m.value}")
    return m


def _score(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise QueryError(name, f"must be a finite number, got {value!r}")
    if not 0.0 <= value <= 1.0:
        raise QueryError(name, f"must lie in [0, 1], got {value!r}")
    return float(value)


# ---------------------------------------------------------------------------- RoboCup Rescue
def victim_verification(
    victim: str,
    robot: str,
    *,
    location: Sequence[float] | None = None,
    image: bytes | None = None,
    confidence: float | None = None,
    mode: Mode | str = Mode.AC,
) -> Query:
    """A found victim must be confirmed by the supervisor before it is scored (SD or AC).

    Options ``confirm`` / ``reject``; with a detector ``confidence`` the
    suggestion is ``confirm`` from 0.5 up, else ``reject``.
    """
    m = _mode(mode, (Mode.SD, Mode.AC), "victim verification")
    c = None if confidence is None else _score(confidence, "confidence")
    payload: dict[str, Any] = {"victim": victim}
    if c is not None:
        payload["confidence"] = c
    return Query(
        type=VICTIM_VERIFICATION,
        description=f"{robot} found a potential victim {victim}: confirm it so it is scored, or reject it.",
        options=("confirm", "reject"),
        suggestion=None if c is None else ("confirm" if c >= 0.5 else "reject"),
        tags=("victim",),
        payload=payload,
        robot=robot,
        location=tuple(location) if location is not None else None,
        image=image,
        default_mode=m,
    )


def object_recognition(
    object_id: str,
    robot: str,
    *,
    score: float,
    label: str = "victim",
    suspected: str = "radiator",
    location: Sequence[float] | None = None,
    image: bytes | None = None,
) -> Query:
    """Is a detected object of interest real or a false positive? (AV).

    Options ``label`` (e.g. ``victim``) and ``false_positive``; the detector
    ``score`` >= 0.5 suggests the label.  A ``false_positive`` answer lets the
    querist delete the model and its victim verification task (e.g. a
    radiator that produced a thermal victim hypothesis).
    """
    s = _score(score, "score")
    if not isinstance(label, str) or not label.strip() or label == "false_positive":
        raise QueryError("label", f"must be a non-empty string other than 'false_positive', got {label!r}")
    return Query(
        type=OBJECT_RECOGNITION,
        description=(
            f"{robot} detected {object_id} as a {label} (score {s:.2f}); "
            f"it may be a false positive ({suspected}). Keep it or discard it?"
        ),
        options=(label, "false_positive"),
        suggestion=label if s >= 0.5 else "false_positive",
        tags=("victim", "perception"),
        payload={"object": object_id, "label": label, "score": s, "suspected": suspected},
        robot=robot,
        location=tuple(location) if location is not None else None,
        image=image,
        default_mode=Mode.AV,
    )


# ---------------------------------------------------------------------------- DARPA Robotics Challenge
def drc_autonomy_mode(
    state: str,
    *,
    robot: str = "atlas",
    modes: Sequence[str] = AUTONOMY_MODES,
    preset: str | None = None,
    mode: Mode | str = Mode.AD,
) -> Query:
    """Select the autonomy mode of a state when it is entered (AD if fixed before the mission, else SD/AC).

    ``preset`` is the mode fixed before the mission (the suggestion; the
    first of ``modes`` if omitted).
    """
    m = _mode(mode, (Mode.AD, Mode.SD, Mode.AC), "the autonomy-mode selection")
    return Query(
        type=DRC_AUTONOMY,
        description=f"{robot} enters state {state!r}: in which autonomy mode should it be executed?",
        options=tuple(modes),
        suggestion=preset if preset is not None else (modes[0] if modes else None),
        tags=("drc.state",),
        payload={"state": state},
        robot=robot,
        default_mode=m,
    )


def drc_transition_monitor(
    state: str,
    next_state: str,
    condition: str,
    *,
    robot: str = "atlas",
    evidence: Mapping[str, Any] | None = None,
    mode: Mode | str = Mode.AC,
) -> Query:
    """Are the conditions for leaving ``state`` for ``next_state`` fulfilled? (AA with a checker, else AC/SD).

    Options ``fulfilled`` / ``not_fulfilled``; ``evidence`` (e.g. the gripper
    force) goes into the payload for the checker and the supervisor.
    """
    m = _mode(mode, (Mode.AA, Mode.AC, Mode.SD, Mode.AV), "the state-transition monitor")
    return Query(
        type=DRC_TRANSITION,
        description=f"{robot}: is {condition!r} fulfilled, so that {state!r} may be left for {next_state!r}?",
        options=("fulfilled", "not_fulfilled"),
        tags=("drc.state",),
        payload={
            "state": state,
            "next_state": next_state,
            "condition": condition,
            "evidence": dict(evidence or {}),
        },
        robot=robot,
        default_mode=m,
    )


def grasp_check(min_force: float = 5.0) -> DecisionFunction:
    """AA function for the transition monitor: fulfilled if ``evidence.grip_force >= min_force``."""

    def check(query: Query) -> AnswerValue:
        ev = query.payload.get("evidence")
        force = ev.get("grip_force") if isinstance(ev, Mapping) else None
        ok = isinstance(force, int | float) and not isinstance(force, bool) and force >= min_force
        return "fulfilled" if ok else "not_fulfilled"

    return check


class DrcStateMachine:
    """A minimal DRC behaviour state machine that asks its queries through a manager.

    Parameters
    ----------
    manager : QueryManager
    states : mapping of str to sequence of str
        Each state and the autonomy modes it offers.
    initial : str
        The state to start in.
    robot : str
    """

    def __init__(
        self,
        manager: QueryManager,
        states: Mapping[str, Sequence[str]],
        initial: str,
        *,
        robot: str = "atlas",
    ) -> None:
        if initial not in states:
            raise QueryError("initial", f"{initial!r} is not one of the states")
        self.manager = manager
        self.states = {k: tuple(v) for k, v in states.items()}
        self.state = initial
        self.robot = robot
        self.autonomy: dict[str, AnswerValue] = {}

    def enter(self, state: str, *, preset: str | None = None) -> QueryHandle | None:
        """Enter ``state``; with more than one autonomy mode, ask which (``None`` if only one)."""
        if state not in self.states:
            raise QueryError("state", f"{state!r} is not one of the states")
        self.state = state
        modes = self.states[state]
        if len(modes) <= 1:
            if modes:
                self.autonomy[state] = modes[0]
            return None
        h = self.manager.ask(drc_autonomy_mode(state, robot=self.robot, modes=modes, preset=preset))
        if h.done():
            self.autonomy[state] = h.answer()
        return h

    def request_transition(
        self, next_state: str, condition: str, evidence: Mapping[str, Any] | None = None
    ) -> QueryHandle:
        """Ask the transition monitor; call :meth:`complete_transition` with its handle."""
        if next_state not in self.states:
            raise QueryError("next_state", f"{next_state!r} is not one of the states")
        q = drc_transition_monitor(self.state, next_state, condition, robot=self.robot, evidence=evidence)
        return self.manager.ask(q)

    def complete_transition(self, handle: QueryHandle) -> bool:
        """Enter the monitor's next state if its answer is ``fulfilled``; whether it moved."""
        if not handle.done() or handle.answer() != "fulfilled":
            return False
        nxt = handle.query.payload.get("next_state")
        assert isinstance(nxt, str)
        self.enter(nxt)
        return True


# ---------------------------------------------------------------------------- robot soccer
def soccer_tactics_change(
    current: str, proposed: str, *, rating: float, robot: str = "team", mode: Mode | str = Mode.AV
) -> Query:
    """The team's rating of the current tactic is poor: change to ``proposed``? (AV or AC).

    The options are the tactics of Table 7.4; the suggestion is ``proposed``.
    """
    m = _mode(mode, (Mode.AV, Mode.AC), "the tactics change")
    for name, t in (("current", current), ("proposed", proposed)):
        if t not in TACTICS:
            raise QueryError(name, f"must be one of {', '.join(TACTICS)}, got {t!r}")
    roles: dict[str, Any] = {k: list(v) for k, v in TACTICS.items()}
    return Query(
        type=SOCCER_TACTICS,
        description=f"Tactic {current!r} is rated {rating:.2f}; switch to {proposed!r}?",
        options=tuple(TACTICS),
        suggestion=proposed,
        tags=("soccer.tactics",),
        payload={"current": current, "rating": float(rating), "roles": roles},
        robot=robot,
        default_mode=m,
    )


def soccer_role_change(
    robot: str, current_role: str, proposed_role: str, *, reason: str, mode: Mode | str = Mode.AV
) -> Query:
    """A robot proposes to change its role, e.g. an idle goalkeeper becoming a field player (AV or AC)."""
    m = _mode(mode, (Mode.AV, Mode.AC), "the role change")
    if current_role == proposed_role:
        raise QueryError("proposed_role", f"must differ from the current role {current_role!r}")
    return Query(
        type=SOCCER_ROLE,
        description=f"{robot} ({current_role}) proposes to play as {proposed_role}: {reason}",
        options=(current_role, proposed_role),
        suggestion=proposed_role,
        tags=("soccer.tactics",),
        payload={"current_role": current_role, "reason": reason},
        robot=robot,
        default_mode=m,
    )


# ---------------------------------------------------------------------------- production hall
def scarce_material(
    material: str,
    products: Sequence[str],
    *,
    available: float,
    demand: Mapping[str, float],
    suggestion: str | None = None,
    robot: str = "logistics",
    mode: Mode | str = Mode.SD,
) -> Query:
    """Material ``material`` does not suffice for all ``products``: which one gets it? (SD or AC).

    A human rates the products' importance from implicit knowledge, so the
    decision stays with the supervisor; AC highlights ``suggestion``.
    """
    m = _mode(mode, (Mode.SD, Mode.AC), "the scarce-material decision")
    missing = [p for p in products if p not in demand]
    if missing:
        raise QueryError(f"demand.{missing[0]}", "is required for every product")
    return Query(
        type=PRODUCTION_MATERIAL,
        description=(
            f"Only {available:g} of {material} left, but {' and '.join(products)} need "
            f"{' + '.join(f'{demand[p]:g}' for p in products)}: which product should be preferred?"
        ),
        options=tuple(products),
        suggestion=suggestion,
        tags=("production",),
        payload={
            "material": material,
            "available": float(available),
            "demand": {p: float(demand[p]) for p in products},
        },
        robot=robot,
        default_mode=m,
    )
