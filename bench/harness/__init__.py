"""Benchmark harness behind ``python -m bench run SUITE``.

- :mod:`bench.harness.specs`: frozen, picklable specs (instances, commands,
  solvers, cases, jobs, suites).
- :mod:`bench.harness.suites`: the named suites.
- :mod:`bench.harness.solvers`: solver adapters (lazy imports, unavailable
  solvers reported).
- :mod:`bench.harness.runner`: one job -> one validated result row.
- :mod:`bench.harness.executor`: serial, process pool and Dask executors
  behind one protocol.
- :mod:`bench.harness.report`: summaries, ratios, Markdown, CSV, PNG.
- :mod:`bench.harness.sweep`: a whole suite with a progress bar.
"""
