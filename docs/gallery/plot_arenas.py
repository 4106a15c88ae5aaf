"""
Plans on the shipped arenas
===========================

The simulator drives each robot along shortest paths over the terrain grid of an arena
(:doc:`/formats/arenas`). Here each shipped scenario runs to the end and the driven paths are drawn
on its arena with :func:`tasking.arena.render_arena`: the two-rooms arena planned time-extended
(rolling horizon with the exact MILP), and the RoboCup 2009 arena of thesis Figure 7.12 (a wheeled
robot, a tracked robot and a UAV at starts A, B and C, stepfields in between, task 14 on the
second level) with instantaneous greedy allocation.
"""
# ruff: noqa: D205, D400  (sphinx-gallery's title block: a title line and its underline)

from pathlib import Path

from bench.experiments.gallery import QUICK, show
from tasking import Planner
from tasking.arena import render_arena
from tasking.sim import load_scenario, run_sim

ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "instances").is_dir())  # the repository


# %%
# Two rooms, planned time-extended
# --------------------------------
# The two UAVs of :doc:`/tutorials/solve` on the arena ``instances/arenas/two_rooms.txt``,
# re-planned with horizon p = 3 whenever a robot runs out of work.

sc = load_scenario(ROOT / "instances" / "scenarios" / "two_rooms.json")
res = run_sim(sc.world, allocator="greedy") if QUICK else run_sim(sc.world, planner=Planner(), horizon=3)
print({robot: len(done) for robot, done in res.executed.items()}, "tasks done; mission time",
      res.metrics.mission_time)
show(render_arena(sc.world.arena, tasks=sc.world.tasks, routes=res.traces), "two rooms: driven paths")

# %%
# RoboCup 2009, instantaneous greedy allocation
# ---------------------------------------------

sc = load_scenario(ROOT / "instances" / "scenarios" / "robocup2009.json")
res = run_sim(sc.world, allocator="greedy")
print({robot: done[:4] for robot, done in res.executed.items()}, "... mission time", res.metrics.mission_time)
show(render_arena(sc.world.arena, tasks=sc.world.tasks, routes=res.traces), "RoboCup 2009: driven paths")
