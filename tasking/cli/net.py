"""``tasking robot`` and ``tasking supervise``: robots and the supervisor as separate processes.

::

    tasking robot SCENARIO.json --robot ID --connect tcp/HOST:PORT [--speed X]
                  [--outbox PATH.sqlite] [--key K] [--rules FILE] [--policies FILE] [--for S]
    tasking supervise SCENARIO.json --transport zenoh --listen tcp/127.0.0.1:PORT [--key K]
                  [--speed X] [--allocator NAME | --horizon P ...] [--until T] [--wait S] [--json]

``tasking robot`` runs one robot of the scenario in the simulator at the
supervisor's mission time (its clock messages; ``--speed`` is only the
pace before the first one) and stops with Ctrl-C (or after ``--for`` wall
seconds).  ``tasking supervise`` is the headless supervisor: it waits up to
``--wait`` wall seconds for every robot's hello, runs the mission (mission
time = ``--speed`` x wall time) to its end and prints the result
(``--json``: the keys of ``tasking sim --json`` plus ``network``).
``tasking console SCENARIO.json --transport zenoh --listen ...`` is the same
supervisor in the web console.  ``--transport inprocess`` (the default of
``supervise``) runs every robot agent in this process over the in-process
bus: one command, no network.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time as _time
from pathlib import Path
from typing import Any

from tasking.cli.argtypes import integer, number
from tasking.net.protocol import NetError
from tasking.sim.world import SimError

__all__ = ["add_parsers", "add_transport_args", "run_robot", "run_supervise"]

_pos = number(0.0, strict=True)
_nonneg = number(0.0, strict=False)
_pos_int = integer(1)


def add_transport_args(p: argparse.ArgumentParser, *, default: str) -> None:
    """``--transport``, ``--listen``, ``--key`` (shared by ``supervise`` and ``console``)."""
    p.add_argument(
        "--transport",
        choices=("inprocess", "zenoh"),
        default=default,
        help=f"how the robots are reached (default {default})",
    )
    p.add_argument("--listen", default=None, metavar="tcp/HOST:PORT", help="Zenoh endpoint to listen on")
    p.add_argument("--key", default=None, help="mission key: every message is signed (HMAC-SHA256)")
    p.add_argument(
        "--wait", type=_nonneg, default=30.0, metavar="S", help="wall seconds to wait for the robots"
    )


def add_parsers(subparsers: Any) -> None:
    """Register ``robot`` and ``supervise``."""
    r: argparse.ArgumentParser = subparsers.add_parser(
        "robot", help="run one robot agent that talks to a supervisor"
    )
    r.add_argument("scenario", type=Path, help="scenario JSON file")
    r.add_argument("--robot", required=True, help="the robot's id in the scenario")
    r.add_argument(
        "--connect", required=True, metavar="tcp/HOST:PORT", help="the supervisor's Zenoh endpoint"
    )
    r.add_argument(
        "--speed", type=_pos, default=1.0, help="mission seconds per wall second (until the clock arrives)"
    )
    r.add_argument("--outbox", type=Path, default=None, metavar="PATH.sqlite", help="persistent outbox")
    r.add_argument("--key", default=None, help="mission key")
    r.add_argument("--rules", type=Path, default=None, metavar="FILE", help="RULES file run on the robot")
    r.add_argument(
        "--policies", type=Path, default=None, metavar="FILE", help="policies until the supervisor's arrive"
    )
    r.add_argument(
        "--for", dest="duration", type=_pos, default=None, metavar="S", help="stop after S wall seconds"
    )
    s: argparse.ArgumentParser = subparsers.add_parser(
        "supervise", help="headless supervisor of robot agents"
    )
    s.add_argument("scenario", type=Path, help="scenario JSON file")
    add_transport_args(s, default="inprocess")
    s.add_argument("--speed", type=_pos, default=1.0, help="mission seconds per wall second")
    how = s.add_mutually_exclusive_group()
    how.add_argument("--allocator", default=None, help="instantaneous allocator: greedy, hungarian, auction")
    how.add_argument(
        "--horizon", type=_pos_int, default=None, help="rolling horizon p of the time-extended planner"
    )
    s.add_argument("--until", type=_pos, default=None, metavar="T", help="stop at mission time T")
    s.add_argument("--rules", type=Path, default=None, metavar="FILE", help="RULES file (run on the robots)")
    s.add_argument(
        "--policies", type=Path, default=None, metavar="FILE", help="POLICIES file (pushed to the robots)"
    )
    s.add_argument("--log", type=Path, default=None, metavar="PATH.sqlite", help="mission log file (new)")
    s.add_argument("--json", action="store_true", help="print the result as JSON")


def _transport(args: argparse.Namespace) -> Any:
    from tasking.net.transport import zenoh_transport

    if args.transport != "zenoh":
        raise NetError("--transport", "a robot process needs --transport zenoh")
    return zenoh_transport(listen=args.listen)


def build_supervisor(args: argparse.Namespace, transport: Any, sc: Any) -> tuple[Any, Any]:
    """The LiveMission on remote robots and its link (``tasking console`` uses it too)."""
    from tasking.events import load_policies, load_rules
    from tasking.net.fleet import SupervisorLink, connect_mission
    from tasking.planning.milp import Planner
    from tasking.sim.live import LiveMission

    link = SupervisorLink(transport, sc.world, mission=sc.name, key=args.key, config=sc.config)
    rules = load_rules(args.rules) if getattr(args, "rules", None) is not None else None
    policies = load_policies(args.policies) if getattr(args, "policies", None) is not None else None
    common: dict[str, Any] = dict(
        config=sc.config,
        seed=sc.seed if getattr(args, "seed", None) is None else args.seed,
        until=sc.until if args.until is None else args.until,
        t_veto=getattr(args, "t_veto", 10.0),
        name=sc.name,
        rules=rules,
        policies=policies,
        log_path=getattr(args, "log", None),
        lost_after=link.lost_after,
        fleet=link.fleet,
        commands=() if getattr(args, "no_supervisor", False) else sc.commands,
    )
    spec = sc.planner
    if args.horizon is not None or (args.allocator is None and spec.horizon is not None):
        from tasking.planning.backends import SolveOptions

        planner = Planner(
            formulation=spec.formulation,
            backend=spec.backend,
            options=SolveOptions(time_limit=spec.time_limit),
        )
        mission = LiveMission(
            sc.world,
            planner=planner,
            horizon=args.horizon or spec.horizon,
            sync=spec.sync,
            **common,
        )
    else:
        mission = LiveMission(sc.world, allocator=args.allocator or spec.allocator, **common)
    connect_mission(mission, link)
    return mission, link


def run_supervise(args: argparse.Namespace) -> int:
    """Execute ``tasking supervise``."""
    from tasking.console.driver import Driver
    from tasking.net.fleet import local_robots
    from tasking.net.transport import InProcessBus, InProcessTransport
    from tasking.sim import load_scenario

    sc = load_scenario(args.scenario)
    if args.log is not None and args.log.exists():
        raise SimError(f"--log {args.log}", "exists already; give a new file")
    robots = None
    if args.transport == "inprocess":
        if args.listen is not None:
            raise NetError("--listen", "applies to --transport zenoh")
        bus = InProcessBus()
        transport: Any = InProcessTransport(bus)
    else:
        if args.listen is None:
            raise NetError("--listen", "is required with --transport zenoh (e.g. tcp/127.0.0.1:7447)")
        transport = _transport(args)
    mission = link = driver = None
    try:
        mission, link = build_supervisor(args, transport, sc)
        link.start()
        if args.transport == "inprocess":
            robots = local_robots(sc, bus, key=args.key, rules=mission.rules)
        if not link.wait_for_robots(args.wait):
            missing = [r for r, ln in link.robots.items() if ln.session is None]
            raise NetError("--wait", f"no hello from robot(s) {', '.join(missing)} within {args.wait:g} s")
        driver = Driver(mission, speed=args.speed)
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        driver.start()
        try:
            while not driver.done() and not stop.is_set() and driver.error is None:
                stop.wait(0.05)
        except KeyboardInterrupt:
            pass
        if driver.error is not None:
            raise SimError("mission", f"stopped: {driver.error}")
        driver.stop()
        res = mission.result()
        out = res.to_dict()
        out["finished"] = mission.status
        out["network"] = link.stats()
        out["policies_robots"] = mission.policies_json()["robots"]
        if args.json:
            print(json.dumps(out, allow_nan=False))
        else:
            print(f"{sc.name}: {out['finished']} at {mission.time:.1f} s, {out['tasks_done']} tasks done")
            for r, info in out["network"]["robots"].items():
                print(
                    f"  {r}: {info['received']} events, {info['duplicates']} duplicates dropped, "
                    f"policies v{info['policies_version']}"
                )
            print(f"  rejected messages: {out['network']['rejected']}")
        return 0
    finally:
        if driver is not None:
            driver.stop()
        if robots is not None:
            robots.stop()
        if link is not None:
            link.close()
        if mission is not None:
            mission.close()
        transport.close()


def run_robot(args: argparse.Namespace) -> int:
    """Execute ``tasking robot``."""
    from tasking.events import load_policies, load_rules
    from tasking.net.outbox import Outbox
    from tasking.net.robot import RobotAgent, SimRobotSource
    from tasking.net.transport import zenoh_transport
    from tasking.sim import load_scenario

    sc = load_scenario(args.scenario)
    source = SimRobotSource(sc.world, args.robot, faults=sc.faults, config=sc.config, seed=sc.seed)
    rules = load_rules(args.rules) if args.rules is not None else None
    policies = load_policies(args.policies) if args.policies is not None else None
    outbox = Outbox(args.outbox, robot=args.robot, mission=sc.name)
    transport = zenoh_transport(connect=args.connect)
    agent = RobotAgent(
        transport,
        source,
        mission=sc.name,
        robot=args.robot,
        rules=rules,
        policies=policies,
        outbox=outbox,
        key=args.key,
        sign_of_life_period=sc.config.sign_of_life_period,
    )
    agent.default_speed = float(args.speed)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    if args.duration is not None:
        timer = threading.Timer(args.duration, stop.set)
        timer.daemon = True
        timer.start()
    print(f"tasking robot: {args.robot} of {sc.name} connecting to {args.connect}", flush=True)
    t0 = _time.monotonic()
    try:
        agent.run(stop)
    except KeyboardInterrupt:
        pass
    finally:
        agent.close()
        transport.close()
    dt = _time.monotonic() - t0
    print(
        f"tasking robot: {args.robot} stopped after {dt:.1f} s: {agent.sent_events} events sent "
        f"({agent.sent_bytes} bytes), {agent.suppressed} suppressed, {len(agent.rejected)} messages rejected",
        flush=True,
    )
    return 0


def console_mission(args: argparse.Namespace) -> tuple[Any, Any]:
    """``tasking console --transport zenoh``: the mission on remote robots, and the link's closer.

    Waits up to ``--wait`` wall seconds for every robot's hello (printing
    whom it waits for) before the mission starts.
    """
    from tasking.sim import load_scenario

    if args.transport != "zenoh":
        raise NetError("--listen", "applies to --transport zenoh")
    if args.listen is None:
        raise NetError("--listen", "is required with --transport zenoh (e.g. tcp/127.0.0.1:7447)")
    if args.horizon is None and (args.backend or args.formulation):
        raise NetError("--backend", "needs --horizon")
    sc = load_scenario(args.scenario)
    transport = _transport(args)
    try:
        mission, link = build_supervisor(args, transport, sc)
    except BaseException:
        transport.close()
        raise
    link.start()
    robots = ", ".join(link.robots)
    print(f"tasking console: waiting for robots {robots} on {args.listen}", flush=True)
    if not link.wait_for_robots(args.wait):
        missing = [r for r, ln in link.robots.items() if ln.session is None]
        link.close()
        mission.close()
        transport.close()
        raise NetError("--wait", f"no hello from robot(s) {', '.join(missing)} within {args.wait:g} s")

    def close() -> None:
        link.close()
        transport.close()

    return mission, close
