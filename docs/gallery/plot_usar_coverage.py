"""
USAR: victims found and path coverage with a supervision agent
==============================================================

Thesis 7.4.1 in spirit: one robot explores a USAR arena of rooms with greedy allocation, once
autonomously and once with a supervision agent that corrects victim positions and sends the robot
to rooms it has not seen (:class:`tasking.sim.CorrectVictimPositions`,
:class:`tasking.sim.ExploreUnseenRooms`). The bars are victims found, victims supplied and path
coverage over seeds (with Welch's t-test p-value); below, the driven paths of seed 0.

This is ``bench/experiments/usar_greedy.py`` (full run over ten seeds in
``bench/results/usar_greedy.md``). The documentation build uses its ``--quick`` three seeds;
``TASKING_DOCS_QUICK=1`` (the docs test) two.
"""
# ruff: noqa: D205, D400  (sphinx-gallery's title block: a title line and its underline)

import tempfile
from pathlib import Path

from bench.experiments import usar_greedy
from bench.experiments.gallery import QUICK, show

# %%
# Run the missions
# ----------------

rows, keep = usar_greedy.run(2 if QUICK else 3)
summary = usar_greedy.summary(rows)
for s in summary:
    print(f"{s['metric']:17} autonomous {s['autonomous_mean']:.2f}  supervised {s['supervised_mean']:.2f}  "
          f"p = {s['p_value']:.3g}")

# %%
# Coverage and victims, and the paths of seed 0
# ---------------------------------------------

with tempfile.TemporaryDirectory() as tmp:
    stem = Path(tmp) / "usar"
    usar_greedy.plot(summary, keep, stem)
    show(stem.with_suffix(".png"))
    show(Path(tmp) / "usar_paths_autonomous.png")
    show(Path(tmp) / "usar_paths_supervised.png")
