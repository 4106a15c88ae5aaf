"""Summaries, ratios, Markdown, CSV and plots of one suite run.

Ratios are measured against a baseline solver on the same case in the same
run:

- time ratio = median wall seconds of the solver / median wall seconds of
  the baseline (< 1: faster).  When a solver did not prove optimality in
  every run, its time is its time limit, not its time to proof, so the
  ratio is shown as ``>=`` (the solver's) or ``<=`` (the baseline's).
- quality ratio = ``(obj + R) / (ref + R)``, the ratio of the *costs to
  collect*, with ``obj`` and ``ref`` the median objectives (minimised) of
  the solver's and the baseline's valid plans and ``R`` the case's total
  revenue.  ``obj + R`` = travel + penalties + the revenue of the tasks left
  out is >= 0 for every plan, so ``<= 1.00`` means at least as good as the
  baseline and ``0.9`` means 10 % cheaper, however large the revenue (a
  ratio of the raw, revenue-dominated negative objectives would hide real
  differences).  When the reference collects everything at no cost
  (``ref + R <= 0``) it falls back to ``1 + (obj - ref) / max(1, |ref|)``.
"""

from __future__ import annotations

import math
import os
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from bench._common import fmt, have_matplotlib, header, md_table, pyplot, version_of, write_csv, write_report
from bench.harness.runner import ERROR, NOT_RUN, UNAVAILABLE, UNSUPPORTED, Row
from bench.harness.specs import Suite

OURS = ("lns", "portfolio", "circuit/cpsat")


def quality_ratio(objective: float, reference: float, revenue: float = 0.0) -> float:
    """Cost-to-collect ratio ``(objective + revenue) / (reference + revenue)`` (module docstring).

    <= 1 is at least as good (minimising).
    """
    if not (math.isfinite(objective) and math.isfinite(reference)):
        return math.nan
    if reference + revenue > 1e-9:
        return (objective + revenue) / (reference + revenue)
    return 1.0 + (objective - reference) / max(1.0, abs(reference))


def fmt_ratio(value: float) -> str:
    """A ratio with 4 decimals (``-`` when undefined): 0.99996 must not print as 1."""
    return f"{value:.4f}" if math.isfinite(value) else "-"


def _median(values: Iterable[float]) -> float:
    vals = [v for v in values if math.isfinite(v)]
    return statistics.median(vals) if vals else math.nan


def _min(values: Iterable[float]) -> float:
    return min((v for v in values if math.isfinite(v)), default=math.nan)


def _max(values: Iterable[float]) -> float:
    return max((v for v in values if math.isfinite(v)), default=math.nan)


@dataclass(frozen=True)
class Summary:
    """One case x solver over its repeats.

    ``runs`` counts every row; ``valid`` those with a valid plan; ``proven``
    those proven optimal; ``invalid`` those whose plan failed validation.
    Seconds are over the rows that ran (not unavailable); objectives over the
    valid rows.  ``time_ratio`` and ``quality_ratio`` are against the
    baseline (``nan`` without one or for the baseline's own rows).
    """

    case: str
    base: str
    variant: str
    family: str
    size: str
    solver: str
    runs: int
    statuses: str
    valid: int
    proven: int
    invalid: int
    unavailable: int
    errors: int
    wall_median: float
    wall_min: float
    wall_max: float
    obj_median: float
    obj_min: float
    obj_max: float
    bound_best: float
    ttb_median: float
    time_ratio: float
    time_ratio_text: str
    quality_ratio: float
    revenue_total: float = 0.0

    @property
    def all_proven(self) -> bool:
        """Every run proved optimality."""
        return self.runs > 0 and self.proven == self.runs

    def to_dict(self) -> dict[str, Any]:
        """CSV-ready fields."""
        return asdict(self)


def _ratio_text(r: float, solver_proven: bool, base_proven: bool) -> str:
    if not math.isfinite(r):
        return "-"
    if solver_proven and base_proven:
        return f"{r:.3g}"
    if not solver_proven and not base_proven:
        return f"~{r:.3g} (both at limit)"
    return f">= {r:.3g}" if not solver_proven else f"<= {r:.3g}"


def summarize(rows: Sequence[Row], baseline: str | None) -> list[Summary]:
    """Per case x solver figures, in the order the cases and solvers first appear in ``rows``."""
    groups: dict[tuple[str, str], list[Row]] = {}
    for r in sorted(rows, key=lambda r: r.index):
        groups.setdefault((r.case, r.solver), []).append(r)
    partial: list[dict[str, Any]] = []
    for (case, solver), rs in groups.items():
        ran = [r for r in rs if r.status not in NOT_RUN]
        ok = [r for r in rs if r.has_plan]
        partial.append(
            {
                "case": case,
                "base": rs[0].base,
                "variant": rs[0].variant,
                "family": rs[0].family,
                "size": rs[0].size,
                "solver": solver,
                "runs": len(rs),
                "statuses": " ".join(f"{k}:{v}" for k, v in Counter(r.status for r in rs).items()),
                "valid": len(ok),
                "proven": sum(r.proven for r in rs),
                "invalid": sum(r.status not in NOT_RUN and bool(r.problems) for r in rs),
                "unavailable": sum(r.status in (UNAVAILABLE, UNSUPPORTED) for r in rs),
                "errors": sum(r.status == ERROR for r in rs),
                "wall_median": _median(r.wall_s for r in ran),
                "wall_min": _min(r.wall_s for r in ran),
                "wall_max": _max(r.wall_s for r in ran),
                "obj_median": _median(r.objective for r in ok),
                "obj_min": _min(r.objective for r in ok),
                "obj_max": _max(r.objective for r in ok),
                "bound_best": _max(r.bound for r in ran),
                "ttb_median": _median(r.time_to_best for r in ok),
                "revenue_total": rs[0].revenue_total,
            }
        )
    by_key = {(p["case"], p["solver"]): p for p in partial}
    out: list[Summary] = []
    for p in partial:
        ref = by_key.get((p["case"], baseline)) if baseline else None
        if ref is None or p["solver"] == baseline:
            tr, text, qr = math.nan, "-", math.nan
        else:
            tr = p["wall_median"] / ref["wall_median"] if ref["wall_median"] > 0 else math.nan
            proven = p["runs"] > 0 and p["proven"] == p["runs"]
            ref_proven = ref["runs"] > 0 and ref["proven"] == ref["runs"]
            text = _ratio_text(tr, proven, ref_proven)
            qr = quality_ratio(p["obj_median"], ref["obj_median"], p["revenue_total"])
        out.append(Summary(**p, time_ratio=tr, time_ratio_text=text, quality_ratio=qr))
    return out


def quality_table(
    summary: Sequence[Summary], ours: Sequence[str], refs: Sequence[str]
) -> list[dict[str, Any]]:
    """Median over cases of the quality ratio of each of ``ours`` against each ``refs``, by family, size."""
    by_key = {(s.case, s.solver): s for s in summary}
    cells: dict[tuple[str, str, str, str], list[float]] = {}
    for s in summary:
        if s.solver not in ours:
            continue
        for ref in refs:
            other = by_key.get((s.case, ref))
            if other is None:
                continue
            q = quality_ratio(s.obj_median, other.obj_median, s.revenue_total)
            cells.setdefault((s.family, s.size, s.solver, ref), []).append(q)
    out = []
    for (family, size, solver, ref), qs in cells.items():
        finite = [q for q in qs if math.isfinite(q)]
        out.append(
            {
                "family": family,
                "size": size,
                "solver": solver,
                "reference": ref,
                "cases": len(qs),
                "compared": len(finite),
                "median_ratio": statistics.median(finite) if finite else math.nan,
                "worst_ratio": max(finite) if finite else math.nan,
                "at_least_as_good": sum(q <= 1.0 + 1e-9 for q in finite),
            }
        )
    return out


def command_pairs(summary: Sequence[Summary]) -> list[dict[str, Any]]:
    """Each instance and solver with and without commands: seconds and their ratio (with / without)."""
    without = {(s.base, s.solver): s for s in summary if s.variant == "none"}
    out = []
    for s in summary:
        if s.variant == "none" or (s.base, s.solver) not in without:
            continue
        w = without[(s.base, s.solver)]
        ratio = s.wall_median / w.wall_median if w.wall_median > 0 else math.nan
        out.append(
            {
                "instance": s.base,
                "family": s.family,
                "size": s.size,
                "solver": s.solver,
                "commands": s.variant,
                "without_s": w.wall_median,
                "with_s": s.wall_median,
                "without_proven": w.all_proven,
                "with_proven": s.all_proven,
                "ratio": ratio,
                "ratio_text": _ratio_text(ratio, s.all_proven, w.all_proven),
                "without_obj": w.obj_median,
                "with_obj": s.obj_median,
            }
        )
    return out


def _yes(b: bool) -> str:
    return "yes" if b else "NO"


def targets(suite: Suite, summary: Sequence[Summary]) -> list[str]:
    """The issue's target lines for this suite, PASS / FAIL / NOT MEASURED."""
    name = suite.name
    lines: list[str] = []
    if name == "two_rooms":
        proven = [s for s in summary if s.all_proven]
        if not proven:
            return ["**FAIL: no solver proved the two-rooms optimum at p = 9 within the time limit.**"]
        best = min(proven, key=lambda s: s.wall_median)
        ok = best.wall_median < 1.0
        ratio = (
            f"; ratio against {suite.baseline} in the same run: {best.time_ratio_text}"
            if suite.baseline
            else ""
        )
        lines.append(
            f"**{'PASS' if ok else 'FAIL'}: proven optimum of two rooms at p = 9 in under 1 s with the best "
            f"solver -- {best.solver}, median wall {best.wall_median:.3f} s (min {best.wall_min:.3f}, max "
            f"{best.wall_max:.3f}) over {best.runs} runs, objective {fmt(best.obj_median, 8)}{ratio}.**"
        )
    elif name == "random_small":
        big = all(s.size == "3x25" for s in summary)
        total = len({s.case for s in summary})
        for solver in dict.fromkeys(s.solver for s in summary):
            sel = [s for s in summary if s.solver == solver]
            n_proven = sum(s.all_proven for s in sel)
            slowest = _max(s.wall_max for s in sel if s.all_proven)
            verdict = ("PASS" if n_proven == total else "FAIL") if big else "NOT MEASURED (quick: not 3 x 25)"
            lines.append(
                f"**{verdict}: {solver} proves {n_proven} / {total} instances optimal within "
                f"{suite.time_limit:g} s (slowest proof {fmt(slowest)} s).**"
            )
        solvers = list(dict.fromkeys(s.solver for s in summary))
        if len(solvers) > 1:  # the library's best exact method per family, same run
            family_of = {s.case: s.family for s in summary}
            provers: dict[str, list[Summary]] = {c: [] for c in family_of}
            for s in summary:
                if s.all_proven:
                    provers[s.case].append(s)
            n_any = sum(bool(v) for v in provers.values())
            per_family = []
            for fam in dict.fromkeys(family_of.values()):
                cases = [c for c, f in family_of.items() if f == fam]
                proven = [c for c in cases if provers[c]]
                fastest = {min(provers[c], key=lambda x: x.wall_median).solver for c in proven}
                per_family.append(
                    f"{fam} {len(proven)}/{len(cases)} ({', '.join(sorted(fastest)) or 'none'})"
                )
            verdict = ("PASS" if n_any == total else "FAIL") if big else "NOT MEASURED (quick: not 3 x 25)"
            lines.append(
                f"**{verdict}: at least one of {', '.join(solvers)} proves {n_any} / {total} instances "
                f"optimal within {suite.time_limit:g} s; per family, with the fastest prover: "
                f"{'; '.join(per_family)}.**"
            )
    elif name == "large":
        table = quality_table(summary, ("lns", "portfolio"), suite.references)
        if not table or all(not math.isfinite(t["median_ratio"]) for t in table):
            lines.append("**NOT MEASURED: no valid `lns` plan compared with a peer's (unavailable?).**")
        for t in table:
            ok = math.isfinite(t["median_ratio"]) and t["median_ratio"] <= 1.0 + 1e-9
            verdict = "PASS" if ok else ("FAIL" if math.isfinite(t["median_ratio"]) else "NOT MEASURED")
            if suite.quick:
                verdict += " (quick sizes)"
            lines.append(
                f"**{verdict}: {t['family']} {t['size']}: median quality ratio "
                f"{t['solver']} / {t['reference']} = "
                f"{fmt_ratio(t['median_ratio'])} over {t['compared']} seeds (at least as good on "
                f"{t['at_least_as_good']}).**"
            )
    elif name == "commands":
        pairs = command_pairs(summary)
        for solver in dict.fromkeys(p["solver"] for p in pairs):
            mine = [p for p in pairs if p["solver"] == solver]
            both = [p["ratio"] for p in mine if p["with_proven"] and p["without_proven"]]
            med = _median(both)
            faster = sum(r < 1.0 for r in both)
            lines.append(
                f"**{solver}: median time ratio with / without commands {fmt(med, 3)} over {len(both)} "
                f"instances proven both ways (of {len(mine)}); faster with commands on {faster}.**"
            )
    return lines


def _summary_table(summary: Sequence[Summary], baseline: str | None) -> list[str]:
    cols = [
        "case",
        "solver",
        "statuses",
        "valid",
        "proven",
        "median s",
        "min s",
        "max s",
        "median obj",
        "min obj",
        "max obj",
        "best bound",
        "t best s",
        f"time / {baseline}" if baseline else "time ratio",
        f"quality vs {baseline}" if baseline else "quality ratio",
    ]
    body = []
    for s in summary:
        note = ""
        if s.unavailable:
            note = " (unavailable/unsupported)"
        elif s.errors:
            note = f" ({s.errors} errors)"
        elif s.invalid:
            note = f" ({s.invalid} INVALID)"
        body.append(
            [
                s.case,
                s.solver + note,
                s.statuses,
                s.valid,
                s.proven,
                fmt(s.wall_median),
                fmt(s.wall_min),
                fmt(s.wall_max),
                fmt(s.obj_median, 8),
                fmt(s.obj_min, 8),
                fmt(s.obj_max, 8),
                fmt(s.bound_best, 8),
                fmt(s.ttb_median),
                s.time_ratio_text,
                fmt_ratio(s.quality_ratio),
            ]
        )
    return md_table(cols, body)


def _failures(rows: Sequence[Row]) -> list[str]:
    bad = [r for r in rows if r.status in NOT_RUN or r.problems]
    if not bad:
        return [
            "None: every row ran and every plan passed `tasking.plan.validate` and the command check.",
            "",
        ]
    body = []
    for r in bad:
        what = "INVALID PLAN" if r.problems and r.status not in NOT_RUN else r.status
        body.append([r.case, r.solver, r.repeat, what, (r.problems or r.message).replace("|", "/")])
    return [*md_table(["case", "solver", "repeat", "what", "detail"], body), ""]


def _rows_table(rows: Sequence[Row]) -> list[str]:
    cols = ["case", "solver", "rep", "status", "objective", "bound", "gap", "t best s", "wall s", "valid"]
    body = [
        [
            r.case,
            r.solver,
            r.repeat,
            r.status,
            fmt(r.objective, 8),
            fmt(r.bound, 8),
            fmt(r.gap, 3),
            fmt(r.time_to_best),
            fmt(r.wall_s),
            _yes(r.valid) if r.status not in NOT_RUN else "-",
        ]
        for r in rows
    ]
    return md_table(cols, body)


def _plot_times(summary: Sequence[Summary], path: Path, title: str) -> None:
    plt = pyplot()
    cases = list(dict.fromkeys(s.case for s in summary))
    solvers = list(dict.fromkeys(s.solver for s in summary))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(cases) * len(solvers) / 2 + 3), 4.5))
    width = 0.8 / max(1, len(solvers))
    by_key = {(s.case, s.solver): s for s in summary}
    for k, solver in enumerate(solvers):
        xs, ys, hatch = [], [], []
        for i, case in enumerate(cases):
            s = by_key.get((case, solver))
            if s is None or not math.isfinite(s.wall_median):
                continue
            xs.append(i + (k - (len(solvers) - 1) / 2) * width)
            ys.append(max(s.wall_median, 1e-3))
            hatch.append(not s.all_proven)
        bars = ax.bar(xs, ys, width, label=solver)
        for bar, h in zip(bars, hatch, strict=True):
            if h:
                bar.set_hatch("//")
    ax.set_yscale("log")
    ax.set_xticks(range(len(cases)))
    ax.set_xticklabels(cases, rotation=45, ha="right", fontsize=7)
    ax.set_ylabel("median wall seconds (hatched: not proven optimal)")
    ax.set_title(title)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_quality(table: Sequence[dict[str, Any]], path: Path, title: str) -> None:
    plt = pyplot()
    groups = list(dict.fromkeys(f"{t['family']}\n{t['size']}" for t in table))
    series = list(
        dict.fromkeys(f"{t['solver']} / {t['reference']}" for t in table if math.isfinite(t["median_ratio"]))
    )
    finite = [t["median_ratio"] for t in table if math.isfinite(t["median_ratio"])]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(groups) + 2), 4.5))
    width = 0.8 / max(1, len(series))
    for k, name in enumerate(series):
        xs, ys = [], []
        for t in table:
            if f"{t['solver']} / {t['reference']}" == name and math.isfinite(t["median_ratio"]):
                xs.append(groups.index(f"{t['family']}\n{t['size']}") + (k - (len(series) - 1) / 2) * width)
                ys.append(t["median_ratio"])
        ax.bar(xs, ys, width, label=name)
    ax.axhline(1.0, color="black", lw=0.8, ls="--")
    if finite:  # ratios sit near 1: zoom on them
        span = max(0.02, max(abs(q - 1.0) for q in finite) * 1.2)
        ax.set_ylim(1.0 - span, 1.0 + span)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels(groups, fontsize=8)
    ax.set_ylabel("median quality ratio (<= 1: at least as good as the peer)")
    ax.set_title(title)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_commands(pairs: Sequence[dict[str, Any]], path: Path, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5))
    lo, hi = math.inf, 0.0
    for solver in dict.fromkeys(p["solver"] for p in pairs):
        sel = [p for p in pairs if p["solver"] == solver and p["without_s"] > 0 and p["with_s"] > 0]
        xs = [p["without_s"] for p in sel]
        ys = [p["with_s"] for p in sel]
        if xs:
            lo, hi = min(lo, *xs, *ys), max(hi, *xs, *ys)
        both = [p["with_proven"] and p["without_proven"] for p in sel]
        dots = ax.scatter(
            [x for x, b in zip(xs, both, strict=True) if b],
            [y for y, b in zip(ys, both, strict=True) if b],
            label=solver,
            s=18,
        )
        ax.scatter(
            [x for x, b in zip(xs, both, strict=True) if not b],
            [y for y, b in zip(ys, both, strict=True) if not b],
            s=18,
            facecolors="none",
            edgecolors=dots.get_facecolor(),
        )
    if hi > 0:
        ax.plot([lo, hi], [lo, hi], color="black", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("seconds without commands")
    ax.set_ylabel("seconds with commands (below the line: faster; hollow: a time limit)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(
    suite: Suite,
    rows: Sequence[Row],
    out_dir: Path,
    *,
    executor: str,
    load_before: tuple[float, float, float],
    sweep_seconds: float,
) -> dict[str, Path]:
    """Write ``SUITE[_quick].md``, ``.csv``, ``_summary.csv`` and the PNG(s); return the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = suite.name + ("_quick" if suite.quick else "")
    rows = sorted(rows, key=lambda r: r.index)
    summary = summarize(rows, suite.baseline)
    paths = {
        "md": out_dir / f"{stem}.md",
        "csv": out_dir / f"{stem}.csv",
        "summary_csv": out_dir / f"{stem}_summary.csv",
        "png": out_dir / f"{stem}.png",
    }
    write_csv(paths["csv"], [r.to_dict() for r in rows])
    write_csv(paths["summary_csv"], [s.to_dict() for s in summary])
    load_after = os.getloadavg()
    extra = [
        f"Suite `{suite.name}`{' (--quick)' if suite.quick else ''}: {suite.description}",
        f"{len(suite.cases)} cases x {len(suite.solvers)} solvers "
        f"({', '.join(s.label for s in suite.solvers)}) "
        f"x {suite.repeats} repeats = {len(rows)} runs; time limit {suite.time_limit:g} s per solve; solver "
        "threads = 1, seed = repeat index",
        f"Baseline: {suite.baseline or 'none'}; executor: {executor}; sweep wall {sweep_seconds:.1f} s",
        "Load average (1/5/15 min) before: {:.2f} {:.2f} {:.2f}, after: {:.2f} {:.2f} {:.2f}".format(
            *load_before, *load_after
        ),
        f"ortools {version_of('ortools')}, pyvrp {version_of('pyvrp')}, PySCIPOpt {version_of('PySCIPOpt')}",
    ]
    lines = header(f"Benchmark suite: {suite.name}", "bench", extra)
    tl = targets(suite, summary)
    if tl or suite.notes:
        lines += ["## Targets", "", *suite.notes, ""]
        for t in tl:
            lines += [t, ""]
    lines += [
        "## Summary (case x solver)",
        "",
        "Seconds are wall seconds around the solver call (model build + solve, for route solvers "
        "their whole call); `t best s` is the time to the final incumbent where the solver reports "
        "it; objectives are over valid plans (lower is better). Time and quality ratios are against "
        f"the baseline on the same case in this run (`{suite.baseline or 'none'}`): time ratio = "
        "median seconds / the baseline's (`>=`: the solver did not prove optimality in every run, "
        "`<=`: the baseline did not); quality ratio = (obj + R) / (ref + R) of the median objectives, "
        "R the total revenue (costs to collect, >= 0): <= 1.00 means at least as good as the baseline.",
        "",
    ]
    lines += _summary_table(summary, suite.baseline)
    lines.append("")
    plotted = have_matplotlib()
    if suite.name == "random_small":
        lines += ["## Proven optimal per solver", ""]
        body = []
        for solver in dict.fromkeys(s.solver for s in summary):
            sel = [s for s in summary if s.solver == solver]
            proven = [s for s in sel if s.all_proven]
            body.append(
                [
                    solver,
                    f"{len(proven)} / {len(sel)}",
                    fmt(_median(s.wall_median for s in proven)),
                    fmt(_max(s.wall_max for s in proven)),
                    fmt(_median(s.wall_median for s in sel)),
                ]
            )
        lines += md_table(["solver", "proven", "median s (proven)", "max s (proven)", "median s (all)"], body)
        lines.append("")
    if suite.name == "large":
        ours = [s for s in OURS if s in {x.solver for x in summary}]
        table = quality_table(summary, ours, suite.references)
        write_csv(out_dir / f"{stem}_quality.csv", table)
        lines += [
            "## Quality ratio ours / peer, per family and size (median over seeds)",
            "",
            *md_table(
                ["family", "size", "ours", "peer", "compared", "median ratio", "worst", "<= 1.00 on"],
                [
                    [
                        t["family"],
                        t["size"],
                        t["solver"],
                        t["reference"],
                        f"{t['compared']} / {t['cases']}",
                        fmt_ratio(t["median_ratio"]),
                        fmt_ratio(t["worst_ratio"]),
                        t["at_least_as_good"],
                    ]
                    for t in table
                ],
            ),
            "",
        ]
        if plotted and table:
            _plot_quality(table, paths["png"], f"{suite.name}: quality ours / peer (median over seeds)")
        elif not table:
            plotted = False
    elif suite.name == "commands":
        pairs = command_pairs(summary)
        write_csv(out_dir / f"{stem}_pairs.csv", pairs)
        lines += [
            "## With and without commands (seconds to proven optimum, ratio with / without)",
            "",
            *md_table(
                ["instance", "solver", "commands", "without s", "with s", "ratio", "obj without", "obj with"],
                [
                    [
                        p["instance"],
                        p["solver"],
                        p["commands"],
                        fmt(p["without_s"]) + ("" if p["without_proven"] else " (limit)"),
                        fmt(p["with_s"]) + ("" if p["with_proven"] else " (limit)"),
                        p["ratio_text"],
                        fmt(p["without_obj"], 8),
                        fmt(p["with_obj"], 8),
                    ]
                    for p in pairs
                ],
            ),
            "",
        ]
        if plotted and pairs:
            _plot_commands(pairs, paths["png"], f"{suite.name}: time to proven optimum")
        elif not pairs:
            plotted = False
    elif plotted:
        _plot_times(summary, paths["png"], f"{suite.name}: median wall seconds per case and solver")
    lines += ["## Failures (unavailable, errors, invalid plans)", "", *_failures(rows)]
    if len(rows) <= 400:
        lines += ["## All runs", "", *_rows_table(rows)]
    write_report(lines, paths["md"], paths["csv"], paths["png"], plotted)
    if not plotted:
        paths.pop("png")
    return paths
