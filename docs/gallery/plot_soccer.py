"""
Robot soccer: trend monitoring and the clearing action
======================================================

Two experiments of the soccer reference scenario (thesis 7.3 and 7.4.4).

**Trend (Figure 7.2).** The referee box's goal events go through complex-event operators
(:doc:`/guide/events`): goals as raises of the score, runs of own and opponent goals as sequences of
sequences, and superiority over the last n = 2..5 goals as counts and filters. Own goals are blue
circles, opponent goals red triangles, own runs blue crosses, opponent runs red stars; for each n
a bar is blue (own superiority), red (opponent) or yellow (balanced) from each goal to the next.
This is ``bench/soccer_trend.py``.

**Clearing action (Figure 7.17).** When the ball enters the own penalty area, the goalkeeper's
clearing agent forbids the striker role to the field players and cancels the forbid once the ball
is cleared; every player allocates its role with priorities and hysteresis after the commands went
through the cost pipeline. With message delay d each player decides on teammates' states d ticks
old, so short inconsistencies (two claims of one role, or none) arise and end within 2d + 1 ticks;
the role timeline shades them. This is ``bench/experiments/soccer_clearing.py`` (full run d = 0..4
over ten seeds in ``bench/results/soccer_clearing.md``); the documentation build draws d = 0 and 2
on the shipped kicks.
"""
# ruff: noqa: D205, D400  (sphinx-gallery's title block: a title line and its underline)

import tempfile
from pathlib import Path

from bench import soccer_trend
from bench.experiments import soccer_clearing
from bench.experiments.gallery import show
from tasking.scenarios.soccer import load_soccer, simulate

# %%
# The trend of the match
# ----------------------

with tempfile.TemporaryDirectory() as tmp:
    results = soccer_trend.RESULTS
    soccer_trend.RESULTS = Path(tmp)  # the script writes its report and PNG there
    try:
        soccer_trend.main([])
    finally:
        soccer_trend.RESULTS = results
    show(Path(tmp) / "soccer_trend.png")

# %%
# The clearing action with message delays
# ---------------------------------------

scenario = load_soccer(soccer_clearing.SCENARIO)
runs = [simulate(scenario, delay=d) for d in (0, 2)]
for run in runs:
    print(soccer_clearing.summarise(run, "shipped kicks"))
with tempfile.TemporaryDirectory() as tmp:
    soccer_clearing.plot(runs, Path(tmp) / "soccer_clearing.png")
    show(Path(tmp) / "soccer_clearing.png")
