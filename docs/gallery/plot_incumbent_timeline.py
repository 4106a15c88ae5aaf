"""
The incumbent timeline
======================

Thesis 7.4.3: while the MILP is solved, every new incumbent can be shown to the supervisor as an
AV query ("stop and execute this one?", :doc:`/guide/queries`). The thesis reports that on the two
rooms "after less than 30 seconds, the structure of separating the two drones to the two rooms is
found" — long before the solver proves optimality. This draws each incumbent's objective over
the solve time, for the thesis formulation and the exact one, and marks the first incumbent an
automated supervision agent with the rule *stop once no robot's route switches rooms*
(:func:`tasking.queries.stop_when_rooms_separated`) would accept.

This is ``bench/incumbent_timeline.py`` (``python -m bench.incumbent_timeline``; full run p = 9,
120 s, in ``bench/results/incumbent_timeline.md``). The documentation build uses its ``--quick``
setting (p = 5, 20 s per solve); ``TASKING_DOCS_QUICK=1`` (the docs test) p = 3 and 1.5 s.
"""
# ruff: noqa: D205, D400  (sphinx-gallery's title block: a title line and its underline)

import matplotlib.pyplot as plt

from bench import incumbent_timeline
from bench.experiments.gallery import QUICK
from tasking import load_instance

horizon, limit = (3, 1.5) if QUICK else (5, 20.0)
inst = load_instance(incumbent_timeline.ROOT / "instances" / "two_rooms.json")

# %%
# Solve, recording every incumbent
# --------------------------------

fig, ax = plt.subplots(figsize=(8, 4))
for form, colour in (("thesis", "C3"), ("exact", "C0")):
    rows, plan, _ = incumbent_timeline.timeline(inst, form, horizon, limit)
    print(f"{form}: {len(rows)} incumbents, status {plan.status.value}, objective {plan.objective:.2f}, "
          f"solve {plan.solve_seconds:.2f} s")
    if not rows:
        continue
    ax.step([r["elapsed_s"] for r in rows], [r["objective"] for r in rows], where="post", color=colour,
            marker="o", label=f"{form} formulation")
    first = next((r for r in rows if r["separated"]), None)
    if first is not None:
        ax.plot(first["elapsed_s"], first["objective"], "*", ms=16, color=colour, markeredgecolor="k")
ax.set_xlabel("solve time (s)")
ax.set_ylabel("incumbent objective")
ax.set_title(f"Two rooms, p = {horizon}: incumbents (star: rooms first separated)")
ax.grid(alpha=0.3)
ax.legend()
fig.tight_layout()
