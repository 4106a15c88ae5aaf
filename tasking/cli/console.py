"""``tasking console``: the supervisor console on a simulated mission, or a replay.

::

    tasking console SCENARIO.json [--host 127.0.0.1] [--port 8000] [--speed X]
                    [--allocator NAME | --horizon P [--backend NAME] [--formulation F] [--time-limit S]]
                    [--sync | --async] [--seed S] [--until T] [--no-supervisor]
                    [--policies FILE] [--rules FILE] [--token T] [--log PATH.sqlite] [--t-veto S]
    tasking console --replay PATH.sqlite [--host ...] [--port ...] [--token T]

Starts the server and the mission (mission time = ``--speed`` x wall
time), prints the URL and runs until Ctrl-C, which stops the mission and
closes the log.  Any host other than the loopback needs a token: one is
generated and printed when ``--token`` is not given.
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tasking.cli.argtypes import integer, number
from tasking.sim.world import SimError

__all__ = ["add_parser", "run", "token_for"]

_LOOPBACK = ("127.0.0.1", "localhost", "::1")
_pos = number(0.0, strict=True)
_nonneg = number(0.0, strict=False)
_pos_int = integer(1)
_port = integer(0)
_seed = integer(0)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``console`` subcommand."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "console", help="supervise a simulated mission in a web page (or replay one)"
    )
    p.add_argument("scenario", type=Path, nargs="?", default=None, help="scenario JSON file")
    p.add_argument("--replay", type=Path, default=None, metavar="LOG.sqlite", help="open a finished mission")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=_port, default=8000, help="port (default 8000; 0: any free port)")
    p.add_argument("--speed", type=_pos, default=1.0, help="mission seconds per wall second")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--allocator", default=None, help="instantaneous allocator: greedy, hungarian, auction")
    how.add_argument(
        "--horizon", type=_pos_int, default=None, help="rolling horizon p of the time-extended planner"
    )
    p.add_argument("--backend", default=None, help="planner backend (with --horizon; cpsat: CP-SAT)")
    p.add_argument("--formulation", default=None, help="planner formulation (with --horizon)")
    p.add_argument("--time-limit", type=_nonneg, default=None, metavar="S", help="solver limit per re-plan")
    sync = p.add_mutually_exclusive_group()
    sync.add_argument("--sync", dest="sync", action="store_true", default=None, help="re-plan when all idle")
    sync.add_argument("--async", dest="sync", action="store_false", help="re-plan whenever a robot is idle")
    p.add_argument("--seed", type=_seed, default=None, help="simulator seed (default: the scenario's)")
    p.add_argument("--until", type=_pos, default=None, metavar="T", help="stop at mission time T")
    p.add_argument("--no-supervisor", action="store_true", help="drop the scenario's scripted supervisor")
    p.add_argument("--policies", type=Path, default=None, metavar="FILE", help="POLICIES file")
    p.add_argument("--rules", type=Path, default=None, metavar="FILE", help="RULES file (operators, tags)")
    p.add_argument("--token", default=None, help="access token (generated when binding off the loopback)")
    p.add_argument("--log", type=Path, default=None, metavar="PATH.sqlite", help="mission log file (new)")
    p.add_argument("--t-veto", type=_nonneg, default=10.0, metavar="S", help="AV veto time (mission s)")
    from tasking.cli.net import add_transport_args

    add_transport_args(p, default="inprocess")  # --transport zenoh --listen tcp/HOST:PORT: remote robots
    return p


def _mission(args: argparse.Namespace) -> Any:
    """The LiveMission the arguments describe (errors name the option)."""
    from tasking.events import load_policies, load_rules
    from tasking.planning import MethodPlanner
    from tasking.planning.backends import SolveOptions
    from tasking.sim import load_scenario
    from tasking.sim.live import LiveMission

    sc = load_scenario(args.scenario)
    spec = sc.planner
    if args.allocator is not None and (args.backend or args.formulation or args.time_limit is not None):
        raise SimError("--allocator", "cannot be combined with --backend, --formulation or --time-limit")
    use_milp = args.horizon is not None or (args.allocator is None and spec.horizon is not None)
    if not use_milp and (args.backend or args.formulation):
        raise SimError("--backend", "needs --horizon (the scenario uses an instantaneous allocator)")
    if not use_milp and args.sync:
        raise SimError("--sync", "applies to the time-extended planner (--horizon) only")
    if args.log is not None and args.log.exists():
        raise SimError(f"--log {args.log}", "exists already; give a new file (a log holds one mission)")
    policies = load_policies(args.policies) if args.policies is not None else None
    rules = load_rules(args.rules) if args.rules is not None else None
    common: dict[str, Any] = dict(
        faults=sc.faults,
        config=sc.config,
        seed=sc.seed if args.seed is None else args.seed,
        commands=() if args.no_supervisor else sc.commands,
        supervisors=[] if args.no_supervisor else sc.supervisors(),
        until=sc.until if args.until is None else args.until,
        name=sc.name,
        rules=rules,
        policies=policies,
        log_path=args.log,
        t_veto=args.t_veto,
    )
    if use_milp:
        limit = args.time_limit if args.time_limit is not None else spec.time_limit
        planner = MethodPlanner.from_options(
            args.formulation or spec.formulation, args.backend or spec.backend, SolveOptions(time_limit=limit)
        )
        sync = spec.sync if args.sync is None else args.sync
        return LiveMission(
            sc.world, planner=planner, horizon=args.horizon or spec.horizon, sync=sync, **common
        )
    return LiveMission(sc.world, allocator=args.allocator or spec.allocator, **common)


def token_for(host: str, token: str | None, generate: Callable[[], str]) -> str | None:
    """The token the server requires: the given one, a generated one off the loopback, else none.

    Raises
    ------
    SimError
        ``--token`` if it is shorter than 8 characters.
    """
    if token is not None and len(token) < 8:
        raise SimError("--token", "must have at least 8 characters")
    if token is None and host not in _LOOPBACK:
        return generate()
    return token


def _check_args(args: argparse.Namespace) -> None:
    if args.replay is None and args.scenario is None:
        raise SimError("scenario", "give a scenario file, or --replay LOG.sqlite")
    if args.replay is not None:
        if args.scenario is not None:
            raise SimError("--replay", "takes no scenario (the log holds the mission)")
        given = [
            opt
            for opt, value in (
                ("--allocator", args.allocator),
                ("--horizon", args.horizon),
                ("--policies", args.policies),
                ("--rules", args.rules),
                ("--log", args.log),
                ("--until", args.until),
                ("--seed", args.seed),
            )
            if value is not None
        ]
        if given:
            raise SimError(given[0], "does not apply to a replay")
        if args.transport != "inprocess" or args.listen is not None:
            raise SimError("--transport", "does not apply to a replay")


def run(args: argparse.Namespace) -> int:
    """Execute ``tasking console``; returns the exit code."""
    _check_args(args)
    from tasking.console.app import ConsoleUnavailableError

    try:
        import uvicorn

        from tasking.console.app import create_app, generate_token
    except ImportError:
        raise ConsoleUnavailableError(
            "the console needs FastAPI and uvicorn: pip install 'tasking[console]'"
        ) from None
    from tasking.console.driver import Driver

    token = token_for(args.host, args.token, generate_token)
    try:
        sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((args.host, args.port))
    except OSError as exc:
        raise SimError(
            f"--host {args.host} --port {args.port}", f"cannot listen ({exc.strerror or exc})"
        ) from None
    driver = None
    mission: Any = None
    net_close: Callable[[], None] | None = None
    try:
        if args.replay is not None:
            from tasking.sim.live import MissionReplay

            mission = MissionReplay(args.replay)
        elif args.transport != "inprocess" or args.listen is not None:
            from tasking.cli.net import console_mission

            mission, net_close = console_mission(args)
        else:
            mission = _mission(args)
        if args.replay is None:
            driver = Driver(mission, speed=args.speed)
        app = create_app(mission, driver=driver, token=token)
        config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=3, lifespan="on")
        server = uvicorn.Server(config)
        failures: list[BaseException] = []

        def failed(exc: BaseException) -> None:
            # the page keeps showing the situation (status "error", a mission.error event)
            failures.append(exc)
            print(f"tasking: error: the mission stopped: {exc}", file=sys.stderr, flush=True)

        port = sock.getsockname()[1]
        shown = f"[{args.host}]" if ":" in args.host else args.host
        url = f"http://{shown}:{port}/" + (f"?token={token}" if token else "")
        what = (
            f"replay of {mission.name}" if args.replay is not None else f"{mission.name} ({mission.method})"
        )
        print(f"tasking console: {what} at {url}", flush=True)
        if token and args.token is None:
            print(f"token: {token}", flush=True)
        if driver is not None:
            driver.on_error = failed
            driver.start()
        with contextlib.suppress(KeyboardInterrupt):  # uvicorn re-raises the Ctrl-C it handled gracefully
            server.run(sockets=[sock])
        if failures:
            return 1
        print(
            "tasking console: stopped" + (f" at mission time {mission.time:.1f} s" if driver else ""),
            flush=True,
        )
        return 0
    finally:
        if driver is not None:
            driver.stop(timeout=0)  # ask only: a running solve is interrupted by close()
        if mission is not None:
            mission.close()
        if net_close is not None:
            net_close()
        if driver is not None:
            driver.stop()
        sock.close()
