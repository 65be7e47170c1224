"""Equal-budget tuning: every strategy tuned with the same number of Optuna trials on a training
set of scenarios, then judged against its defaults on held-out scenarios (``fuzzy-foaic tune``).

The submodules import Optuna and the simulators; this package itself imports nothing heavy (the
CLI's ``--params`` option lives in :mod:`.fragment`).
"""
