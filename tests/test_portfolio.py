import pytest

from tasking.commands import Forbid
from tasking.commands.application import prepare
from tasking.families import generate
from tasking.plan import validate
from tasking.planning.lns import lns_plan
from tasking.planning.portfolio import portfolio_plan


def counting_clock(step=0.01):
    t = [0.0]

    def tick() -> float:
        t[0] += step
        return t[0]

    return tick


def test_without_peers_it_is_the_lns_plan():
    inst = generate("uniform", 3, 15, 1)
    alone = lns_plan(inst, time_limit=1.0, seed=2, clock=counting_clock())
    port = portfolio_plan(inst, time_limit=1.0, seed=2, peers=(), clock=counting_clock())
    assert port.routes == alone.routes and port.objective == pytest.approx(alone.objective)
    assert port.backend == "portfolio" and port.formulation == "portfolio:lns"


def test_best_member_wins_and_the_plan_validates():
    pytest.importorskip("pyvrp")
    inst = generate("heterogeneous", 3, 20, 0)
    port = portfolio_plan(inst, time_limit=0.5, seed=0, peers=("pyvrp",), clock=counting_clock(0.002))
    assert validate(inst, port) == []
    assert "best of lns, pyvrp" in port.message
    alone = lns_plan(inst, time_limit=0.5, seed=0, clock=counting_clock(0.002))
    assert port.objective <= alone.objective + 1e-9


def test_hard_commands_hold_for_the_winner():
    pytest.importorskip("pyvrp")
    inst = generate("uniform", 3, 15, 3)
    cmds = [Forbid(robots=("r1",), tasks=tuple(t.id for t in inst.tasks[:8]))]
    port = portfolio_plan(inst, commands=cmds, time_limit=0.5, seed=1, clock=counting_clock(0.002))
    prep = prepare(inst, cmds)
    assert validate(prep.instance, port) == []
    assert prep.directives.violations(prep.instance, port.routes) == []
    assert not set(port.routes["r1"]) & {t.id for t in inst.tasks[:8]}


def test_bad_arguments_name_the_parameter():
    inst = generate("uniform", 2, 5, 0)
    with pytest.raises(ValueError, match="time_limit"):
        portfolio_plan(inst, time_limit=0)
    with pytest.raises(ValueError, match="peers"):
        portfolio_plan(inst, time_limit=1, peers=("gurobi",))
    with pytest.raises(ValueError, match="epochs"):
        portfolio_plan(inst, time_limit=1, epochs=0)


def test_epochs_carry_the_best_plan_and_never_return_worse_than_the_start():
    pytest.importorskip("pyvrp")
    inst = generate("time_windows", 3, 18, 2)
    first = lns_plan(inst, time_limit=0.2, seed=5, clock=counting_clock(0.002))
    port = portfolio_plan(
        inst,
        time_limit=0.6,
        seed=0,
        peers=("pyvrp", "pyvrp"),
        epochs=3,
        start=first.routes,
        clock=counting_clock(0.002),
    )
    assert validate(inst, port) == []
    assert port.objective <= first.objective + 1e-9
    assert "best of lns, pyvrp over 3 epoch(s)" in port.message


def test_no_peer_means_one_epoch():
    inst = generate("uniform", 2, 8, 0)
    port = portfolio_plan(inst, time_limit=0.3, peers=(), epochs=5, clock=counting_clock())
    assert "over 1 epoch(s)" in port.message


def test_children_start_without_fork():
    # fork copies locks held by other threads (solver threads) into the child; the fork
    # server or spawn starts children from a single-threaded process
    from tasking.planning.portfolio import _context

    assert _context().get_start_method() in ("forkserver", "spawn")


def test_a_child_not_ready_before_the_epoch_ends_skips_that_epoch_only():
    import multiprocessing as mp
    import threading
    import time

    from tasking.planning.portfolio import _peer_child

    pytest.importorskip("pyvrp")
    inst = generate("uniform", 2, 5, 1)
    parent, child = mp.Pipe(duplex=True)
    worker = threading.Thread(target=_peer_child, args=(child, "pyvrp", inst, 2, []))
    worker.start()
    parent.send(("run", time.monotonic() - 1.0, 0, None))  # the epoch is already over
    status, routes, _ = parent.recv()
    assert (status, routes) == ("late", None)
    parent.send(("run", time.monotonic() + 0.5, 0, None))  # the next epoch: a plan
    status, routes, _ = parent.recv()
    assert status == "ok" and set(routes) == {r.id for r in inst.robots}
    parent.send(("stop",))
    worker.join(timeout=10)
    assert not worker.is_alive()
