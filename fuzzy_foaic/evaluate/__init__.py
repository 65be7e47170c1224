"""Scorecards: a controller run through a versioned protocol (tuning, then a study on held-out
scenarios), compared with the six built-ins (``fuzzy-foaic evaluate``, ``fuzzy-foaic leaderboard``).

The submodules import Optuna, scipy and the simulators; this package itself imports nothing heavy.
"""
