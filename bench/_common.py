"""Shared helpers of the benchmark scripts: machine header, tables, CSV, plotting check."""

from __future__ import annotations

import csv
import datetime as _dt
import importlib.metadata
import importlib.util
import os
import platform
import shlex
import statistics
import subprocess
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def command_line(module: str) -> str:
    """The exact command that was run, as a shell line."""
    return " ".join(["python", "-m", module, *(shlex.quote(a) for a in sys.argv[1:])])


def nproc() -> str:
    try:
        out = subprocess.run(["nproc"], capture_output=True, text=True, check=True, timeout=10)
        return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return str(len(os.sched_getaffinity(0)))


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def version_of(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def header(title: str, module: str, extra: Sequence[str] = ()) -> list[str]:
    """Markdown lines for the top of a result file."""
    now = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")
    lines = [
        f"# {title}",
        "",
        f"- Command: `{command_line(module)}` (from the repository root)",
        f"- Date: {now}",
        f"- Machine: nproc = {nproc()}, CPU: {cpu_model()}, {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, highspy {version_of('highspy')}, "
        f"numpy {version_of('numpy')}, scipy {version_of('scipy')}",
        *(f"- {e}" for e in extra),
        "",
    ]
    return lines


def md_table(columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A Markdown table; numeric columns are right-aligned."""
    body = [[str(c) for c in r] for r in rows]
    align = []
    for k in range(len(columns)):
        numeric = body and all(_looks_numeric(r[k]) for r in body)
        align.append("---:" if numeric else "---")
    out = ["| " + " | ".join(columns) + " |", "|" + "|".join(align) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in body]
    return out


def _looks_numeric(text: str) -> bool:
    t = text.strip().lstrip(">=<~ ").replace(",", "")
    try:
        float(t)
    except ValueError:
        return t in ("", "-", "nan", "inf")
    return True


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    fields: list[str] = []
    for r in rows:
        for k in r:
            if k not in fields:
                fields.append(k)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def have_matplotlib() -> bool:
    return importlib.util.find_spec("matplotlib") is not None


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def median_time(fn: Callable[[], Any], repeats: int) -> tuple[float, list[float], Any]:
    """Run ``fn`` ``repeats`` times; return (median seconds, all seconds, last result)."""
    import time

    times = []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, result


def fmt(v: float, digits: int = 4) -> str:
    """Compact number for tables (``-`` for NaN / None)."""
    if v is None:
        return "-"
    try:
        fv = float(v)
    except (TypeError, ValueError):
        return str(v)
    if fv != fv:
        return "-"
    return f"{fv:.{digits}g}"


def write_report(lines: list[str], md_path: Path, csv_path: Path, png_path: Path, plotted: bool) -> None:
    """Append the CSV/plot references to ``lines``, write the Markdown file and say what was written."""
    lines += [
        "",
        f"CSV: `{csv_path.name}`"
        + (f"; plot: `{png_path.name}`" if plotted else "; no plot (matplotlib not installed)"),
        "",
    ]
    md_path.write_text("\n".join(lines), encoding="utf-8")
    print("wrote", md_path, csv_path, png_path if plotted else "(no png)")


def progress(items: Sequence[Any], desc: str) -> Iterable[Any]:
    """Iterate with a progress bar on stderr (tqdm when installed, else a plain counter)."""
    if importlib.util.find_spec("tqdm") is not None:
        from tqdm import tqdm

        yield from tqdm(items, desc=desc, file=sys.stderr, leave=False)
        return
    total = len(items)
    for k, item in enumerate(items, 1):
        print(f"\r{desc}: {k}/{total}", end="", file=sys.stderr, flush=True)
        yield item
    print(file=sys.stderr)
