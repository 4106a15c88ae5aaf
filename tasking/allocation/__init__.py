"""Instantaneous allocation: the allocators and the supervisor's cost modifiers.

- :mod:`tasking.allocation.allocators`: the instantaneous allocators
  (Hungarian, greedy, auction) over a robots x tasks cost matrix;
- :mod:`tasking.allocation.modifiers`: the supervisor's commands as cost
  changes (Figure 5.4 hierarchy), with provenance and conflict checks.
"""
