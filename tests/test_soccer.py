"""The soccer scenario (thesis 7.4.4): role costs, hysteresis, hold, message delay, the clearing agent."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tasking.allocation.allocators import PriorityRoles
from tasking.allocation.modifiers import instant_pipeline, modify_costs
from tasking.commands import Forbid
from tasking.commands.recency import CommandLog
from tasking.instance import Robot
from tasking.io import load_instance
from tasking.queries.examples import TACTICS
from tasking.scenarios import soccer
from tasking.scenarios.soccer import (
    ClearingAgent,
    Field,
    Kick,
    RoleTeam,
    SoccerScenario,
    episodes,
    load_soccer,
    random_kicks,
    reference_scenario,
    role_costs,
    role_ids,
    role_targets,
    scenario_to_dict,
    simulate,
)

SHIPPED = Path(__file__).resolve().parent.parent / "instances" / "soccer.json"
DELAYS = (1, 2, 3)


@pytest.fixture(scope="module")
def scen() -> SoccerScenario:
    return reference_scenario()


@pytest.fixture(scope="module")
def runs(scen: SoccerScenario) -> dict[int, soccer.SoccerRun]:
    return {d: simulate(scen, delay=d) for d in (0, *DELAYS)}


# --- targets and costs by hand --------------------------------------------------------------


def test_targets_by_hand_ball_at_centre() -> None:
    T = role_targets(TACTICS["defensive"], (0.0, 0.0))
    # striker 0.2 behind the ball towards the own goal; keeper 0.4 out of the goal towards the ball;
    # libero 1.0 out, shifted 0.4 to the left of the goal->ball line; supporter 0.8 back, 0.6 sideways
    assert np.allclose(T, [[-0.2, 0.0], [-2.6, 0.0], [-2.0, 0.4], [-0.8, 0.6]])


def test_role_costs_by_hand() -> None:
    T = role_targets(TACTICS["defensive"], (0.0, 0.0))
    C = role_costs([(-1.2, 0.6), (-2.6, 0.0)], [0.5, 0.4], T, reaction=0.1)
    expected_p0 = [
        math.hypot(1.0, 0.6) / 0.5,
        math.hypot(1.4, 0.6) / 0.5,
        math.hypot(0.8, 0.2) / 0.5,
        0.4 / 0.5,
    ]
    expected_p1 = [2.4 / 0.4, 0.0, math.hypot(0.6, 0.4) / 0.4, math.hypot(1.8, 0.6) / 0.4]
    assert C[0].tolist() == pytest.approx([v + 0.1 for v in expected_p0])
    assert C[1].tolist() == pytest.approx([v + 0.1 for v in expected_p1])
    assert C[0, 3] == pytest.approx(0.9)


def test_offensive_targets_and_clamping() -> None:
    T = role_targets(TACTICS["very_offensive"], (2.5, 1.5))
    # assist striker 1.0 ahead (clamped to x = 3) and 0.8 towards the axis; supporters mirrored, y clamped
    assert np.allclose(T[1:], [[3.0, 0.7], [1.7, 0.9], [1.7, 2.0]])
    assert role_ids(TACTICS["medium"]) == ("striker", "goalkeeper", "supporter", "supporter_2")


def test_clearing_keeper_target_is_the_striker_point() -> None:
    T = role_targets(TACTICS["defensive"], (-2.7, -0.5), clearing=True)
    assert np.allclose(T[1], T[0])


def test_instance_row0_equals_role_costs(scen: SoccerScenario) -> None:
    inst = scen.instance()
    T = role_targets(scen.roles, scen.ball)
    assert np.allclose(
        inst.costs[:, 0, :], role_costs(scen.start_positions(), scen.speeds(), T, scen.reaction)
    )


def test_team_mask_equals_modify_costs(scen: SoccerScenario) -> None:
    inst = scen.instance()
    team = RoleTeam(inst, PriorityRoles())
    log = CommandLog(soccer.goalkeeper_commands(scen)).append(Forbid(robots=("p2", "p3"), tasks=("striker",)))
    rng = np.random.default_rng(3)
    for _ in range(20):
        C = rng.uniform(0.1, 20.0, size=(inst.n, inst.m))
        assert np.array_equal(team.modified(C, log), modify_costs(C, log.resolve(inst)).costs)


# --- the shipped file -----------------------------------------------------------------------


def test_shipped_file_is_the_reference_scenario(scen: SoccerScenario) -> None:
    data = json.loads(SHIPPED.read_text(encoding="utf-8"))
    assert data == json.loads(json.dumps(scenario_to_dict(scen)))
    assert load_soccer(SHIPPED) == scen
    inst = load_instance(SHIPPED)
    assert [t.id for t in inst.tasks] == ["striker", "goalkeeper", "libero", "supporter"]
    res = instant_pipeline(inst, soccer.goalkeeper_commands(scen))
    a = PriorityRoles().allocate(res.modified.costs)
    assert a.to_ids([r.id for r in inst.robots], [t.id for t in inst.tasks]) == {
        "p1": "goalkeeper",
        "p2": "striker",
        "p3": "libero",
    }


def test_bad_fields_are_named(scen: SoccerScenario) -> None:
    with pytest.raises(ValueError, match="keeper"):
        replace(scen, keeper="p9")
    with pytest.raises(ValueError, match="tactic"):
        replace(scen, tactic="catenaccio")
    with pytest.raises(ValueError, match="delay"):
        replace(scen, delay=-1)
    with pytest.raises(ValueError, match="kick_radius"):
        replace(scen, kick_radius=0.1)
    with pytest.raises(ValueError, match="alpha"):
        replace(scen, alpha=0.0)
    data = scenario_to_dict(scen)
    data["meta"]["soccer"]["speed_of_light"] = 1
    with pytest.raises(ValueError, match="meta.soccer.speed_of_light"):
        soccer.scenario_from_dict(data)


# --- hysteresis and hold on an oscillating input --------------------------------------------


def _oscillating(alpha: float, beta: float) -> soccer.SoccerRun:
    players = (
        Robot("p1", location=(-2.6, 0.0), speed=0.4),
        Robot("p2", location=(-0.5, 0.3), speed=0.4),
        Robot("p3", location=(-0.5, -0.3), speed=0.4),
    )
    sc = SoccerScenario(players=players, keeper="p1", duration=4.0, clearing=False)

    def path(t: float) -> tuple[float, float]:
        return (0.0, 0.05 * math.sin(2 * math.pi * t / 0.8))

    return simulate(sc, alpha=alpha, beta=beta, ball_path=path, move=False)


def test_hysteresis_prevents_flapping() -> None:
    plain = _oscillating(alpha=1.0, beta=0.0)
    hyst = _oscillating(alpha=0.8, beta=0.0)
    # without hysteresis the striker changes at every zero crossing of the ball (twice per 0.8 s period)
    assert plain.switches[1] >= 8 and plain.switches[1] == plain.switches[2]
    # the striker's cost ratio stays above 0.8 (|y| <= 0.05), so with alpha = 0.8 nobody switches
    assert hyst.switches == (0, 0, 0)
    assert sum(hyst.switches) < sum(plain.switches)


def test_hold_time_is_respected() -> None:
    beta = 0.5
    run = _oscillating(alpha=1.0, beta=beta)
    free = _oscillating(alpha=1.0, beta=0.0)
    assert 0 < sum(run.switches) < sum(free.switches)
    dt = run.scenario.dt
    for i in (1, 2):
        changes = np.flatnonzero(run.claims[1:, i] != run.claims[:-1, i]) + 1
        starts = [0, *changes.tolist()]
        for a, b in zip(starts[:-1], starts[1:], strict=True):
            assert (b - a) * dt >= beta - 1e-9  # each role kept at least beta before changing


# --- distributed allocation with message delay ----------------------------------------------


def _bound(d: int) -> int:
    """Derived bound (module docstring): a command reaches the teammates after d ticks, a conflicting
    claim made on the first tick they have it is seen d + 1 ticks later: 2 d + 1 ticks."""
    return 2 * d + 1


def test_no_inconsistency_without_delay(runs: dict[int, soccer.SoccerRun]) -> None:
    r = runs[0]
    assert not r.inconsistent.any()
    assert np.array_equal(r.claims, r.reference)


@pytest.mark.parametrize("d", DELAYS)
def test_delay_inconsistency_arises_and_resolves(runs: dict[int, soccer.SoccerRun], d: int) -> None:
    r = runs[d]
    eps = r.episodes
    assert eps, "a delay must produce a short inconsistency"
    assert max(n for _, n in eps) <= _bound(d)
    assert not r.inconsistent[-1]
    # the forbid's episode starts at the tick the keeper has the command and lasts at least d ticks
    k_forbid = int(np.flatnonzero(r.forbid_known[:, r.scenario.keeper_index])[0])
    assert any(s == k_forbid and n >= d for s, n in eps)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_delay_bound_on_random_kicks(scen: SoccerScenario, seed: int) -> None:
    sc = replace(scen, kicks=random_kicks(seed, 8.0), duration=8.0)
    assert not simulate(sc, delay=0).inconsistent.any()
    r = simulate(sc, delay=2)
    assert max((n for _, n in r.episodes), default=0) <= _bound(2)


# --- the clearing agent ----------------------------------------------------------------------


def test_agent_rules_on_events() -> None:
    base = CommandLog()
    agent = ClearingAgent("p1", ("p2", "p3"), base)
    for t, inside in [(0.0, False), (0.1, True), (0.2, True), (0.3, False), (0.4, False)]:
        agent.observe(t, (0.0, 0.0), inside)
        assert agent.clearing == (0.1 <= t < 0.3)
    assert [(c.time, c.action) for c in agent.changes] == [(0.1, "forbid"), (0.3, "cancel")]
    assert len(agent.log) == 0
    assert json.loads(json.dumps(soccer.clearing_rules().to_dict()))["operators"][0]["op"] == "change"


@pytest.mark.parametrize("d", [0, 2])
def test_clearing_forbids_the_striker_then_resumes(runs: dict[int, soccer.SoccerRun], d: int) -> None:
    r = runs[d]
    sc = r.scenario
    fld = Field()
    striker = sc.role_ids.index("striker")
    kp = sc.keeper_index
    assert [c.action for c in r.changes] == ["forbid", "cancel"]
    t_forbid, t_cancel = (c.time for c in r.changes)
    # the forbid is issued when the ball enters the own penalty area and cancelled when it leaves
    inside = np.array([fld.in_own_area(b) for b in r.ball])
    k_in = int(np.flatnonzero(inside)[0])
    assert r.times[k_in] == pytest.approx(t_forbid)
    k_out = k_in + int(np.flatnonzero(~inside[k_in:])[0])
    assert r.times[k_out] == pytest.approx(t_cancel)
    # while a field player has the forbid it never claims the striker; the keeper stays keeper
    for i in range(3):
        if i != kp:
            assert not (r.forbid_known[:, i] & (r.claims[:, i] == striker)).any()
    assert (r.claims[:, kp] == sc.role_ids.index("goalkeeper")).all()
    known = r.forbid_known[:, [i for i in range(3) if i != kp]].all(axis=1)
    assert known.any()
    # during the clearing nobody is striker once every field player knows; the keeper kicks the ball out
    assert not (r.claims[known] == striker).any()
    # after the cancel has reached everyone, a field player is striker again within the bound
    k_cancel = int(np.flatnonzero(r.times >= t_cancel - 1e-9)[0])
    later = r.claims[k_cancel + _bound(d) :]
    assert (later == striker).any(axis=1).all()


def test_without_agent_no_forbid(scen: SoccerScenario) -> None:
    r = simulate(replace(scen, clearing=False, duration=5.0))
    assert r.changes == () and not r.forbid_known.any()


# --- determinism -----------------------------------------------------------------------------


def test_deterministic(scen: SoccerScenario, runs: dict[int, soccer.SoccerRun]) -> None:
    again = simulate(scen, delay=2)
    ref = runs[2]
    for attr in ("times", "ball", "positions", "claims", "reference", "inconsistent", "forbid_known"):
        assert np.array_equal(getattr(again, attr), getattr(ref, attr)), attr
    assert again.changes == ref.changes
    assert random_kicks(5, 10.0) == random_kicks(5, 10.0)
    assert random_kicks(5, 10.0) != random_kicks(6, 10.0)
    assert all(isinstance(k, Kick) for k in random_kicks(5, 10.0))


def test_episodes_helper() -> None:
    assert episodes([False, True, True, False, True]) == [(1, 2), (4, 1)]
    assert episodes([]) == []
