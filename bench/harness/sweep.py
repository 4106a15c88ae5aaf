"""Run a whole suite through an executor, with a progress bar, and write the report."""

from __future__ import annotations

import importlib
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from bench.harness import report
from bench.harness.executor import Executor, RunFn
from bench.harness.runner import Row, run_job
from bench.harness.specs import Job, Suite


@dataclass(frozen=True)
class SweepResult:
    """Rows in expansion order, the files written, and the sweep's wall seconds."""

    rows: tuple[Row, ...]
    paths: dict[str, Path]
    seconds: float


class _Counter:
    """A plain ``k/N`` counter on a stream (when tqdm is not installed)."""

    def __init__(self, total: int, desc: str, stream: TextIO) -> None:
        self.total, self.desc, self.stream, self.done = total, desc, stream, 0

    def update(self, n: int = 1, note: str = "") -> None:
        self.done += n
        self.stream.write(f"\r{self.desc}: {self.done}/{self.total} {note[:60]:60s}")
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")
        self.stream.flush()


def _progress(total: int, desc: str, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        tqdm: Any = importlib.import_module("tqdm").tqdm
    except ImportError:
        return _Counter(total, desc, sys.stderr)
    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, dynamic_ncols=True)


def collect(
    jobs: Sequence[Job],
    executor: Executor,
    fn: RunFn = run_job,
    *,
    progress: bool = True,
    desc: str = "bench",
    on_row: Callable[[Row], None] | None = None,
) -> list[Row]:
    """Run ``jobs`` on ``executor``; return the rows in expansion order."""
    bar = _progress(len(jobs), desc, progress)
    rows: list[Row] = []
    it: Iterator[tuple[Job, Row]] = executor.run(jobs, fn)
    try:
        for _job, row in it:
            rows.append(row)
            if on_row is not None:
                on_row(row)
            if bar is not None:
                note = f"{row.case} {row.solver} {row.status}"
                if isinstance(bar, _Counter):
                    bar.update(1, note)
                else:
                    bar.set_postfix_str(note, refresh=False)
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return sorted(rows, key=lambda r: r.index)


def run_suite(
    suite: Suite,
    executor: Executor,
    out_dir: Path,
    *,
    fn: RunFn = run_job,
    progress: bool = True,
) -> SweepResult:
    """Expand ``suite``, run every job, write the report files into ``out_dir``."""
    jobs = suite.jobs()
    load = os.getloadavg()
    t0 = time.perf_counter()
    rows = collect(jobs, executor, fn, progress=progress, desc=suite.name)
    seconds = time.perf_counter() - t0
    paths = report.write(
        suite, rows, out_dir, executor=executor.description, load_before=load, sweep_seconds=seconds
    )
    return SweepResult(tuple(rows), paths, seconds)
