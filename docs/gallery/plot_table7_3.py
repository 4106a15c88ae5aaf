"""
Table 7.3: supervised vs. autonomous in the simulator
=====================================================

Thesis 7.4.2, Table 7.3: the RoboCup 2009 mission in the simulator, four configurations (no
deadlines, task 14 due, tasks 3 and 14 due, ...) × autonomous / supervised (the UAV gets task 7
first), with synchronous and asynchronous execution; the bars are supervised / autonomous ratios
of mission time, travel cost and calculation time, next to the thesis's own figures.

This is ``bench/experiments/table7_3.py`` (full run in ``bench/results/table7_3.md``). The
documentation build runs its ``--quick`` configurations (two of the four) with a 10 s limit per
solve; ``TASKING_DOCS_QUICK=1`` (the docs test) runs the first configuration only.
"""
# ruff: noqa: D205, D400  (sphinx-gallery's title block: a title line and its underline)

import tempfile
from pathlib import Path

from bench.experiments import table7_3
from bench.experiments.gallery import QUICK, show

# %%
# Run the missions
# ----------------

configurations = table7_3.ROWS
if QUICK:  # the quick variant takes configurations 1 and 3 of ROWS; the docs test only the first
    table7_3.ROWS = configurations[:1]
try:
    rows = table7_3.run(quick=True, time_limit=5.0 if QUICK else 10.0)
finally:
    table7_3.ROWS = configurations
for r in rows:
    print(f"{r['execution']:5} {r['constraints']:24} {r['mode']:10} p={r['p']}  mission time "
          f"{r['mission_time']:7.2f} (thesis {r['thesis_mission_time']})  UAV first: {r['uav_first']}")

# %%
# Ratios, as Table 7.3
# --------------------

ratios = table7_3.ratios(rows)
with tempfile.TemporaryDirectory() as tmp:
    table7_3.plot(ratios, Path(tmp) / "table7_3.png")
    show(Path(tmp) / "table7_3.png")
