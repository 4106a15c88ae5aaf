"""
Figure 7.8: autonomous vs. supervised on two rooms
==================================================

Thesis 7.4.2: the two-rooms mission (two UAVs, eighteen targets) executed with the rolling horizon
at planning horizons p = 1, 2, ..., once autonomously and once with a single supervisor input —
task 13 assigned first (thesis (5.26)) — comparing travel distance, mission time and calculation
time, for the exact formulation and the thesis's own (:doc:`/concepts/thesis`).

This is ``bench/experiments/fig7_8.py`` (``python -m bench.experiments.fig7_8``, full run p = 1..9 in
``bench/results/fig7_8.md``) with a short variant: the documentation build runs its ``--quick``
horizons (exact p ≤ 4, thesis p ≤ 2); with ``TASKING_DOCS_QUICK=1`` (the docs test) exact p ≤ 2 and
thesis p = 1.
"""
# ruff: noqa: D205, D400  (sphinx-gallery's title block: a title line and its underline)

import tempfile
from pathlib import Path

from bench.experiments import fig7_8
from bench.experiments.gallery import QUICK, show
from tasking import Planner, SolveOptions

# %%
# Run the missions
# ----------------

if QUICK:
    cases, limit = [("exact", 1), ("exact", 2), ("thesis", 1)], 5.0
else:
    cases, limit = [("exact", p) for p in range(1, 5)] + [("thesis", p) for p in range(1, 3)], 10.0
inst = fig7_8.two_rooms()
options = SolveOptions(time_limit=limit)
rows = [fig7_8.mission_pair(inst, Planner(form, "highs", options), p) for form, p in cases]
for r in rows:
    print(f"{r['formulation']:6} p={r['p']}  travel {r['auto_travel']:7.2f} -> {r['sup_travel']:7.2f}   "
          f"mission time {r['auto_mission_time']:7.2f} -> {r['sup_mission_time']:7.2f}")
print("\n".join(fig7_8.tendencies(rows)))

# %%
# Draw them as Figure 7.8
# -----------------------

with tempfile.TemporaryDirectory() as tmp:
    fig7_8.plot(rows, Path(tmp) / "fig7_8.png")
    show(Path(tmp) / "fig7_8.png")
