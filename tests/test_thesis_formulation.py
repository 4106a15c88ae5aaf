"""Tests of the thesis formulation (5.1)-(5.25): sizes, encode/decode, optimum."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from formulations.model import MilpModel, ProblemArrays
from formulations.thesis import ThesisFormulation

Routes = list[list[int]]


def random_arrays(
    n: int, m: int, p: int, *, seed: int = 0, revenue: float = 100.0, t_now: float = 0.0
) -> ProblemArrays:
    rng = np.random.default_rng(seed)
    return ProblemArrays(
        K=rng.uniform(1.0, 10.0, (n, m + 1, m)),
        E=rng.uniform(1.0, 10.0, (n, m + 1, m)),
        revenue=np.full(m, revenue),
        t_min=np.zeros(m),
        t_max=np.full(m, np.inf),
        hard_deadline=np.zeros(m, dtype=np.bool_),
        t_now=t_now,
        alpha_idle=1.0,
        alpha_late=10.0,
        horizon=p,
    )


def metric_arrays(n: int, m: int, p: int, *, seed: int = 0) -> ProblemArrays:
    """Euclidean costs (triangle inequality holds), positive diagonal, no time windows."""
    rng = np.random.default_rng(seed)
    robots = rng.uniform(0.0, 10.0, (n, 2))
    tasks = rng.uniform(0.0, 10.0, (m, 2))
    K = np.empty((n, m + 1, m))
    for i in range(n):
        origins = np.vstack([robots[i : i + 1], tasks])
        K[i] = np.linalg.norm(origins[:, None, :] - tasks[None, :, :], axis=2)
        K[i, np.arange(1, m + 1), np.arange(m)] = 1.0 + rng.uniform(0.0, 1.0, m)
    return ProblemArrays(
        K=K,
        E=K.copy(),
        revenue=np.full(m, 100.0),
        t_min=np.zeros(m),
        t_max=np.full(m, np.inf),
        hard_deadline=np.zeros(m, dtype=np.bool_),
        t_now=0.0,
        alpha_idle=1.0,
        alpha_late=10.0,
        horizon=p,
    )


def route_cost(data: ProblemArrays, routes: Routes) -> float:
    """Sum of K over the moves minus the revenue of the scheduled tasks."""
    total = 0.0
    for i, route in enumerate(routes):
        prev = 0
        for j in route:
            total += float(data.K[i, prev, j])
            prev = j + 1
    done = {j for route in routes for j in route}
    return total - float(sum(data.revenue[j] for j in done))


def brute_force(data: ProblemArrays) -> tuple[float, Routes]:
    """Best set of disjoint routes of at most p tasks each, by enumeration."""
    n, m, p = data.n, data.m, data.horizon
    options = [list(seq) for length in range(p + 1) for seq in itertools.permutations(range(m), length)]
    best: tuple[float, Routes] = (np.inf, [])
    for combo in itertools.product(options, repeat=n):
        used = [j for route in combo for j in route]
        if len(used) != len(set(used)):
            continue
        cost = route_cost(data, list(combo))
        if cost < best[0]:
            best = (cost, [list(r) for r in combo])
    return best


def solve_highs(model: MilpModel) -> tuple[np.ndarray, float]:
    from tasking.plan import Status
    from tasking.planning.backends import SolveOptions
    from tasking.planning.backends.highs import HighsBackend

    res = HighsBackend().solve(model, SolveOptions(mip_rel_gap=0.0, time_limit=60.0, presolve_stats=False))
    assert res.status is Status.OPTIMAL and res.x is not None
    return res.x, res.objective


@pytest.mark.parametrize("p", range(1, 10))
def test_sizes_match_table_7_1(p: int) -> None:
    model = ThesisFormulation().build(random_arrays(2, 18, p, seed=p))
    assert model.num_cols == 940 + 38 * (p - 1)
    assert model.num_rows == 2262 + 690 * (p - 1)
    assert model.nnz == 7318 + 2202 * (p - 1)


def test_blocks_and_names() -> None:
    model = ThesisFormulation().build(random_arrays(2, 3, 2))
    assert [b.name for b in model.col_blocks] == [
        "x",
        "y",
        "z",
        "tbar",
        "p1",
        "p2",
        "ttilde",
        "that",
        "d",
    ]
    names = [b.name for b in model.row_blocks]
    assert names == [
        "(5.1)",
        "(5.2)",
        "(5.3)",
        "(5.4)",
        "(5.5)",
        "(5.6)",
        "(5.7)",
        "(5.9)",
        "(5.11)",
        "(5.12)",
        "(5.13)",
        "(5.14)",
        "(5.15)",
        "(5.17)",
        "(5.19)",
        "(5.21)",
        "(5.22)",
        "(5.23)",
        "(5.24)",
    ]
    assert all(b.label == b.name for b in model.row_blocks)
    assert model.row_name(model.row_blocks[-1].start) == "(5.24)[j=0]"
    assert model.row_name(model.row_blocks[13].start + 5) == "(5.17)[i=0, j1=1, j2=2]"
    # (5.17) self pair: the tbar terms cancel, leaving p1 and z
    row = model.A.getrow(model.row_blocks[13].start).toarray().ravel()
    assert np.count_nonzero(row) == 2
    # (5.12) is p1 >= 0 (the deliberate deviation), (5.14) is p2 >= 0
    p1 = model.col_block("p1")
    b512 = model.row_blocks[9]
    assert set(model.A[b512.start : b512.stop].indices) == set(range(p1.start, p1.stop))
    assert np.all(model.col_lo[p1.start : p1.stop] == -np.inf)


def test_hard_deadlines_add_5_28_rows() -> None:
    data = random_arrays(2, 4, 2)
    hard = np.array([True, False, True, False])
    t_max = np.array([50.0, np.inf, 60.0, np.inf])
    data = ProblemArrays(**{**data.__dict__, "hard_deadline": hard, "t_max": t_max})
    plain = ThesisFormulation().build(random_arrays(2, 4, 2))
    model = ThesisFormulation().build(data)
    assert model.num_rows == plain.num_rows + 2
    last = model.row_blocks[-1]
    assert last.name == "(5.28)" and last.stop - last.start == 2
    assert np.array_equal(model.row_hi[last.start : last.stop], [50.0, 60.0])
    # t_max = inf rows of (5.13) are free rows that are kept
    b513 = next(b for b in plain.row_blocks if b.name == "(5.13)")
    assert np.all(plain.row_lo[b513.start : b513.stop] == -np.inf)


def test_impossible_moves() -> None:
    data = random_arrays(2, 5, 3, seed=3)
    K = data.K.copy()
    E = data.E.copy()
    K[0, 0, 1] = np.inf  # impossible first move (cost)
    E[1, 0, 2] = np.inf  # impossible first move (time): drops a (5.15) row
    E[0, 3, 4] = np.inf  # impossible j1=2 -> j2=4: drops (5.17) and (5.19) rows
    K[1, 2, 0] = np.inf  # cost only: rows stay
    data_inf = ProblemArrays(**{**data.__dict__, "K": K, "E": E})
    full = ThesisFormulation().build(data)
    model = ThesisFormulation().build(data_inf)
    assert model.num_cols == full.num_cols
    assert model.num_rows == full.num_rows - 3
    z = model.col_block("z")
    ub = model.col_hi[z.start : z.stop].reshape(z.shape)
    cost = model.c[z.start : z.stop].reshape(z.shape)
    bad = ~data_inf.possible
    assert bad.sum() == 4
    assert np.all(ub[bad] == 0.0) and np.all(cost[bad] == 0.0)
    assert np.all(ub[~bad] == 1.0)
    assert np.all(np.isfinite(model.A.data)) and np.all(np.isfinite(model.c))
    assert not np.any(np.isnan(model.row_lo)) and not np.any(np.isnan(model.row_hi))
    assert not np.any(model.row_lo == np.inf) and not np.any(model.row_hi == -np.inf)
    for name in ("(5.15)", "(5.17)", "(5.19)"):
        blk = next(b for b in model.row_blocks if b.name == name)
        assert blk.axes == ("kept",)
    b515 = next(b for b in model.row_blocks if b.name == "(5.15)")
    assert b515.stop - b515.start == 2 * 5 - 1
    b523 = next(b for b in model.row_blocks if b.name == "(5.23)")
    assert b523.shape == (5,)


def test_decode_encode_roundtrip() -> None:
    data = random_arrays(3, 6, 3, seed=5)
    model = ThesisFormulation().build(data)
    form = ThesisFormulation()
    for routes in ([[0, 3], [5], [1, 2, 4]], [[], [], []], [[2, 1, 0], [], [4]]):
        x = form.encode(data, model, routes)
        assert x.shape == (model.num_cols,)
        assert np.all(np.isfinite(x))
        assert form.decode(data, model, x) == routes


def test_decode_reports_duplicate_slots() -> None:
    data = random_arrays(2, 4, 3)
    model = ThesisFormulation().build(data)
    form = ThesisFormulation()
    x = form.encode(data, model, [[1, 2], [3]])
    y = model.col_block("y")
    yv = model.block_values(x, "y").copy()
    yv[0, 2, 3] = 1.0  # task 1 also in slot 3 of robot 0
    x[y.start : y.stop] = yv.reshape(-1)
    assert form.decode(data, model, x) == [[1, 2, 1], [3]]


def test_encode_rejects_bad_routes() -> None:
    data = random_arrays(2, 4, 2)
    model = ThesisFormulation().build(data)
    form = ThesisFormulation()
    with pytest.raises(ValueError):
        form.encode(data, model, [[0, 1, 2], []])
    with pytest.raises(ValueError):
        form.encode(data, model, [[0]])
    with pytest.raises(ValueError):
        form.encode(data, model, [[7], []])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_encode_is_feasible_without_time_windows(seed: int) -> None:
    data = metric_arrays(2, 5, 3, seed=seed)
    model = ThesisFormulation().build(data)
    form = ThesisFormulation()
    for routes in ([[0, 1, 2], [3, 4]], [[4], []], [[], []], [[2, 0], [1, 3]]):
        x = form.encode(data, model, routes)
        assert model.violations(x) == []
        objective = float(model.c @ x) + model.offset
        assert objective == pytest.approx(route_cost(data, routes))


def test_encode_with_time_windows_is_feasible() -> None:
    data = metric_arrays(2, 5, 3, seed=4)
    t_min = np.array([0.0, 30.0, 0.0, 5.0, 0.0])
    t_max = np.array([np.inf, np.inf, 3.0, np.inf, 20.0])
    data = ProblemArrays(**{**data.__dict__, "t_min": t_min, "t_max": t_max, "t_now": 1.0})
    model = ThesisFormulation().build(data)
    x = ThesisFormulation().encode(data, model, [[1, 2], [3]])
    assert model.violations(x) == []


@pytest.mark.parametrize("seed", [0, 1])
def test_optimum_matches_brute_force(seed: int) -> None:
    data = metric_arrays(2, 4, 2, seed=seed)
    form = ThesisFormulation()
    model = form.build(data)
    x, objective = solve_highs(model)
    routes = form.decode(data, model, x)
    flat = [j for r in routes for j in r]
    assert len(flat) == len(set(flat))
    best, _ = brute_force(data)
    assert route_cost(data, routes) == pytest.approx(best, abs=1e-6)
    assert objective == pytest.approx(best, abs=1e-6)


def test_build_is_fast() -> None:
    data = random_arrays(10, 100, 5)
    form = ThesisFormulation()
    start = time.perf_counter()
    model = form.build(data)
    elapsed = time.perf_counter() - start
    assert model.num_cols == 10 * 100 * 2 + 10 * 101 * 6 + 10 * 101 * 100 + 4 * 100 + 10 * 100
    assert elapsed < 2.0
