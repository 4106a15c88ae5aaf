"""Command-line interface (the only module that prints).

Exit codes: 0 a plan was found; 2 the problem is infeasible (the JSON is
still printed, with an ``explanation``); 3 no plan within the limits or a
solver error; 1 bad input, with one line naming the problem.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from formulations import FORMULATION_NAMES
from tasking.backends import BACKENDS, BackendUnavailableError, SolveOptions
from tasking.cli_types import integer, number
from tasking.commands import Command, CommandError, load_commands
from tasking.instance import Instance, InstanceError
from tasking.io import load_instance
from tasking.peers import PEERS
from tasking.plan import Plan, Status
from tasking.planner import POLICIES, Planner
from tasking.planning import METHODS, MethodPlanner, MethodUnavailableError, method_name
from tasking.planning import solve as plan_solve

__all__ = ["main"]

EXIT_OK, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_NO_PLAN = 0, 1, 2, 3


class _InputError(Exception):
    """Bad user input; reported as one line, exit code 1."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse's default exit code 2 means "infeasible" here
        raise _InputError(message)


_positive_int = integer(1)
_positive_float = number(0.0, strict=True)
_seed = integer(0)

ANYTIME_METHODS = ("portfolio", "lns", "colgen", *PEERS)
"""Planners of ``tasking anytime``: this library's three and the peers (:data:`tasking.peers.PEERS`)."""


def _horizons(text: str) -> list[int]:
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                out.extend(range(a, b + 1))
            else:
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected horizons like 1-9 or 1,3,5, got {text!r}") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"horizons must be integers >= 1, got {text!r}")
    return out


def _method(text: str) -> str:
    if text != "auto" and text not in METHODS:
        choices = ", ".join(METHODS)
        raise argparse.ArgumentTypeError(f"unknown method {text!r}; choose auto or one of {choices}")
    return text


def _add_solver_args(p: argparse.ArgumentParser, default_method: str) -> None:
    p.add_argument(
        "--method",
        type=_method,
        default=None,
        metavar="NAME",
        help=f"planning method: auto or a registered one ({', '.join(METHODS)}); default {default_method}",
    )
    p.add_argument(
        "--formulation",
        default=None,
        choices=FORMULATION_NAMES,
        help="alias: --formulation F --backend B is --method F/B (default exact; circuit on cpsat)",
    )
    p.add_argument("--backend", default=None, choices=sorted(BACKENDS), help="backend (see --formulation)")
    p.add_argument(
        "--time-limit",
        type=_positive_float,
        default=None,
        metavar="S",
        help="solver time limit per solve, seconds",
    )
    p.add_argument("--gap", type=float, default=1e-6, help="relative MIP gap (default 1e-6)")
    p.add_argument("--threads", type=_positive_int, default=1, help="solver threads (default 1)")
    p.add_argument("--seed", type=int, default=0, help="solver random seed (default 0)")
    p.add_argument(
        "--on-infeasible",
        default="reject",
        choices=POLICIES,
        help="when hard commands conflict: refuse the newest (reject), name the conflict "
        "(explain) or violate at a price (slack)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _parser() -> _Parser:
    parser = _Parser(prog="tasking", description="Supervised multi-robot task allocation")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("solve", help="plan one horizon and print the plan")
    s.add_argument("instance", type=Path)
    s.add_argument(
        "--commands",
        type=Path,
        default=None,
        metavar="FILE",
        help="JSON list of supervisor commands",
    )
    s.add_argument(
        "--horizon",
        type=_positive_int,
        default=None,
        metavar="P",
        help="planning horizon (default: the instance's)",
    )
    s.add_argument(
        "--incumbents",
        type=Path,
        default=None,
        metavar="DIR",
        help="write each incumbent as JSON + PNG into DIR (needs the plot extra)",
    )
    s.add_argument(
        "--stop-when",
        default=None,
        metavar="RULE",
        help="stop on the first incumbent a rule accepts: gap<X (e.g. gap<0.01, gap<1%%) or rooms-separated",
    )
    s.add_argument(
        "--supervise",
        action="store_true",
        help="show each incumbent and read stop/continue from standard input",
    )
    s.add_argument(
        "--t-veto",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="seconds before an unanswered incumbent query continues (default 10)",
    )
    s.add_argument(
        "--write-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="also write the MILP to PATH (.mps or .lp)",
    )
    _add_solver_args(s, "auto")

    st = sub.add_parser("stats", help="model size per horizon (Table 7.1/7.2 style)")
    st.add_argument("instance", type=Path)
    st.add_argument("--horizons", type=_horizons, default=[1], metavar="RANGE", help="e.g. 1-9 or 1,3,5")
    st.add_argument("--formulation", default="thesis", choices=FORMULATION_NAMES)
    st.add_argument("--backend", default="highs", choices=sorted(BACKENDS))
    st.add_argument("--json", action="store_true")

    an = sub.add_parser(
        "anytime", help="alias of solve --method portfolio|lns|colgen|ortools|pyvrp (10 s by default)"
    )
    an.add_argument("instance", type=Path)
    an.add_argument(
        "--method",
        default="portfolio",
        choices=ANYTIME_METHODS,
        help=(
            "portfolio (LNS + PyVRP cooperating, default), lns (one core), colgen (exact over "
            "routes, up to 62 tasks: optimal or the best plan with a bound at the limit) or a peer"
        ),
    )
    an.add_argument(
        "--time-limit",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="wall-clock seconds (default 10)",
    )
    an.add_argument(
        "--commands", type=Path, default=None, metavar="FILE", help="JSON list of supervisor commands"
    )
    an.add_argument("--horizon", type=_positive_int, default=None, metavar="P", help="planning horizon")
    an.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    an.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    mi = sub.add_parser("mission", help="run the rolling horizon to the end of the mission")
    mi.add_argument("instance", type=Path)
    mi.add_argument("--horizon", type=_positive_int, default=None, metavar="P")
    mi.add_argument(
        "--commit",
        type=_positive_int,
        default=None,
        metavar="K",
        help="execute only the first K tasks of each plan (receding horizon)",
    )
    mi.add_argument("--commands", type=Path, default=None, metavar="FILE")
    _add_solver_args(mi, "exact/highs")
    from tasking import assign_cli, sim_cli
    from tasking.events import cli as events_cli

    assign_cli.add_parser(sub)
    events_cli.add_parser(sub)
    sim_cli.add_parser(sub)
    from tasking.console import cli as console_cli

    console_cli.add_parser(sub)
    from tasking.net import cli as net_cli

    net_cli.add_parsers(sub)
    return parser


def _load(path: Path) -> Instance:
    try:
        return load_instance(path)
    except InstanceError as exc:
        text = str(exc)
        raise _InputError(text if exc.field == str(path) else f"{path}: {text}") from None


def _commands(path: Path | None) -> list[Command]:
    if path is None:
        return []
    try:
        return load_commands(path)
    except CommandError as exc:
        text = str(exc)
        raise _InputError(text if exc.field == str(path) else f"--commands {path}: {text}") from None


def _options(args: argparse.Namespace, *, stats: bool = True) -> SolveOptions:
    try:
        return SolveOptions(
            time_limit=args.time_limit,
            mip_rel_gap=args.gap,
            threads=args.threads,
            seed=args.seed,
            presolve_stats=stats,
        )
    except ValueError as exc:
        raise _InputError(str(exc)) from None


def _method_of(args: argparse.Namespace, default: str) -> str:
    """The method the options name: --method, or its alias --formulation/--backend, or ``default``."""
    legacy = args.formulation is not None or args.backend is not None
    if args.method is not None and legacy:
        raise _InputError("--method: give --method or --formulation/--backend, not both")
    return args.method or (method_name(args.formulation, args.backend) if legacy else default)


def _planner(args: argparse.Namespace) -> MethodPlanner:
    try:
        return MethodPlanner.from_options(
            options=_options(args, stats=False),
            on_infeasible=args.on_infeasible,
            method=_method_of(args, "exact/highs"),
        )
    except (BackendUnavailableError, MethodUnavailableError) as exc:
        raise _InputError(str(exc)) from None


def _fmt(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.6g}"


def _print_plan(plan: Plan, inst: Instance) -> None:
    print(f"instance {inst.name}: {inst.n} robots, {inst.m} tasks, horizon {plan.horizon}")
    print(
        f"status {plan.status.value} ({plan.message}); formulation {plan.formulation}, backend {plan.backend}"
    )
    if plan.method:
        print(f"method {plan.method}: {plan.reason}")
    print(f"objective {_fmt(plan.objective)}  bound {_fmt(plan.bound)}  gap {_fmt(plan.gap)}")
    for rid, route in plan.routes.items():
        times = ", ".join(f"{t}@{plan.completion_times[t]:.4g}" for t in route)
        print(f"  {rid}: {times or '(idle)'}")
    print(f"travel cost {_fmt(plan.travel_cost)}  revenue {_fmt(plan.revenue)}")
    if plan.model:
        m = plan.model
        print(
            f"model {m.rows} rows x {m.cols} cols, {m.nnz} nonzeros; presolved "
            f"{m.presolved_rows} x {m.presolved_cols}, {m.presolved_nnz}"
        )
    print(f"build {plan.build_seconds:.3f} s, solve {plan.solve_seconds:.3f} s")
    for line in plan.explanation:
        print(f"  infeasible: {line}")
    for line in plan.refused:
        print(f"  refused: {line}")
    for label, amount in plan.violated:
        print(f"  violated: {label} (by {amount:.6g})")
    for line in plan.lapsed:
        print(f"  lapsed: {line}")


def _plan_json(plan: Plan) -> dict[str, Any]:
    out = plan.to_dict()
    out["model"] = out["model"] or {"rows": 0, "cols": 0, "nnz": 0}
    return out


def _exit_code(status: Status) -> int:
    if status.has_plan:
        return EXIT_OK
    return EXIT_INFEASIBLE if status is Status.INFEASIBLE else EXIT_NO_PLAN


def _cmd_solve(args: argparse.Namespace) -> int:
    inst = _load(args.instance)
    commands = _commands(args.commands)
    method = _method_of(args, "auto")
    legacy = args.formulation is not None or args.backend is not None
    try:
        Planner().prepare(inst, commands)
    except CommandError as exc:
        raise _InputError(f"--commands {args.commands}: {exc}") from None
    if args.write_model is not None:  # the named MILP method's model, else exact's
        from tasking.backends.highs import write_model

        form, _, back = method.partition("/") if "/" in method else ("exact", "", "highs")
        try:
            write_model(Planner(form, back).build(inst, args.horizon, commands), args.write_model)
        except (OSError, ValueError, BackendUnavailableError) as exc:
            raise _InputError(f"--write-model: {exc}") from None
    from tasking.supervise import build_watch

    try:
        watch, cleanup = build_watch(
            inst,
            incumbents=args.incumbents,
            stop_when=args.stop_when,
            supervise=args.supervise,
            t_veto=args.t_veto,
            show=sys.stderr if args.json else sys.stdout,
            answers=sys.stdin if args.supervise else None,
        )
    except ValueError as exc:
        raise _InputError(str(exc)) from None
    try:
        plan = plan_solve(
            inst,
            args.horizon,
            commands,
            method=method,
            options=_options(args, stats=legacy),  # presolved sizes as before when a MILP is named
            on_infeasible=args.on_infeasible,
            callback=watch,
        )
    except MethodUnavailableError as exc:
        raise _InputError(f"--method {method}: {exc}") from None
    finally:
        cleanup()
    if args.json:
        print(json.dumps(_plan_json(plan)))
    else:
        _print_plan(plan, inst)
    return _exit_code(plan.status)


def _cmd_anytime(args: argparse.Namespace) -> int:
    inst = _load(args.instance)
    commands = _commands(args.commands)
    try:
        Planner().prepare(inst, commands)
    except CommandError as exc:
        raise _InputError(f"--commands {args.commands}: {exc}") from None
    untranslated: tuple[str, ...] = ()
    if args.method in ("lns", "portfolio", "colgen"):  # an alias of solve --method
        from tasking.local_search import UnsupportedCommandError

        try:
            plan = plan_solve(
                inst, args.horizon, commands, method=args.method, time_limit=args.time_limit, seed=args.seed
            )
        except UnsupportedCommandError as exc:
            other = (
                "or tasking solve --method circuit/cpsat"
                if args.method == "colgen"
                else "or --method ortools"
            )
            raise _InputError(f"--method {args.method}: {exc}, {other}") from None
        except ValueError as exc:  # constraint objects, or too many tasks for colgen
            raise _InputError(f"--method {args.method}: {exc}") from None
    else:
        from tasking.peers import peer_available, solve_peer

        if not peer_available(args.method):
            raise _InputError(f"--method {args.method}: not installed (pip install 'tasking[peers]')")
        res = solve_peer(
            args.method, inst, args.horizon, commands, time_limit=args.time_limit, seed=args.seed
        )
        plan, untranslated = res.plan, res.untranslated
    if args.json:
        out = _plan_json(plan)
        out["untranslated"] = list(untranslated)
        print(json.dumps(out))
    else:
        _print_plan(plan, inst)
        for line in untranslated:
            print(f"  untranslated: {line}")
    return _exit_code(plan.status)


def _cmd_stats(args: argparse.Namespace) -> int:
    inst = _load(args.instance)
    try:
        planner = Planner(args.formulation, args.backend)
    except BackendUnavailableError as exc:
        raise _InputError(str(exc)) from None
    from tasking.backends import get_backend

    backend = get_backend(args.backend)
    presolve = getattr(backend, "presolved_size", None)
    rows = []
    for p in args.horizons:
        model = planner.build(inst, p)
        pr = presolve(model, SolveOptions()) if presolve else (None, None, None)
        rows.append(
            {
                "horizon": p,
                "rows": model.num_rows,
                "cols": model.num_cols,
                "nnz": model.nnz,
                "presolved_rows": pr[0],
                "presolved_cols": pr[1],
                "presolved_nnz": pr[2],
            }
        )
    if args.json:
        print(json.dumps(rows))
    else:
        print(f"{args.formulation} formulation, instance {inst.name} ({inst.n} robots, {inst.m} tasks)")
        head = (
            "horizon",
            "rows",
            "cols",
            "nnz",
            "presolved_rows",
            "presolved_cols",
            "presolved_nnz",
        )
        print("  ".join(f"{h:>14}" for h in head))
        for r in rows:
            print("  ".join(f"{r[h] if r[h] is not None else '-':>14}" for h in head))
    return EXIT_OK


def _cmd_mission(args: argparse.Namespace) -> int:
    from tasking.mission import run_mission

    inst = _load(args.instance)
    commands = _commands(args.commands)
    planner = _planner(args)
    try:
        planner.prepare(inst, commands)
        res = run_mission(inst, planner, horizon=args.horizon, commit=args.commit, commands=commands)
    except CommandError as exc:
        raise _InputError(f"--commands {args.commands}: {exc}") from None
    if args.json:
        print(json.dumps(res.to_dict()))
    else:
        print(f"mission {inst.name}: horizon {res.horizon}, {len(res.steps)} steps, status {res.status}")
        print(
            f"mission time {res.mission_time:.6g}  travel cost {res.travel_cost:.6g}  "
            f"calculation {res.calc_seconds:.3f} s"
        )
        for s in res.steps:
            ex = "; ".join(f"{r}: {' '.join(ts) or '-'}" for r, ts in s.executed.items())
            print(
                f"  step {s.index} t={s.t_start:.4g}..{s.t_end:.4g} "
                f"({s.plan.build_seconds + s.plan.solve_seconds:.3f} s): {ex}"
            )
        if res.remaining:
            print(f"  not done: {' '.join(res.remaining)}")
    if res.status in ("complete", "stalled"):
        return EXIT_OK
    return EXIT_INFEASIBLE if res.status == Status.INFEASIBLE.value else EXIT_NO_PLAN


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    try:
        args = _parser().parse_args(argv)
        if args.command == "events":
            from tasking.events import cli as events_cli

            return events_cli.run(args)
        if args.command == "assign":
            from tasking import assign_cli

            return assign_cli.run(args)
        if args.command == "sim":
            from tasking import sim_cli

            return sim_cli.run(args)
        if args.command == "console":
            from tasking.console import cli as console_cli

            return console_cli.run(args)
        if args.command in ("robot", "supervise"):
            from tasking.net import cli as net_cli

            return net_cli.run_robot(args) if args.command == "robot" else net_cli.run_supervise(args)
        handler = {"solve": _cmd_solve, "anytime": _cmd_anytime, "stats": _cmd_stats, "mission": _cmd_mission}
        return handler[args.command](args)
    except _InputError as exc:
        print(f"tasking: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except (InstanceError, ValueError) as exc:
        print(f"tasking: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # stdout closed early (e.g. piped into head)
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
