"""Reference scenarios of thesis 2.1.1 built as data: robot soccer and production hall logistics.

- :mod:`tasking.scenarios.soccer`: the kid-size soccer world of 7.4.4, with
  priority role allocation (hysteresis, hold), distributed allocation with
  message delay and the goalkeeper clearing agent (``instances/soccer.json``).
- :mod:`tasking.scenarios.production_hall`: the chairs C1-C4 of Figure 2.6 as
  transport tasks with material arrivals (``t_min``) and due deliveries
  (``t_max``) (``instances/production_hall.json``).

Importing this package imports neither module.
"""
