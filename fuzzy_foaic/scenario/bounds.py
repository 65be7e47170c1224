"""Scenario bounds: the size and time limits (file, ``extends``, nesting, strings, arrays, run length).

Outside a bound, loading raises :class:`~fuzzy_foaic.scenario.errors.ScenarioError`.
"""

from __future__ import annotations

# Every size and time a scenario can ask for is bounded, so that one run stays under
# about a minute and 2 GB on a 2-core machine (an arm runs about 20x faster than real
# time at T = 4 ms, a physics step costs about 5 us). Outside a bound: a ScenarioError.

MESSAGE_MAX = 500
"""Longest error message [characters]."""
FILE_SIZE_MAX = 1_000_000
"""Largest scenario file [bytes]."""
EXTENDS_DEPTH_MAX = 16
"""Longest ``extends`` chain (files above the one loaded)."""
NESTING_MAX = 8
"""Deepest nesting of tables and arrays in a scenario (``strategy.fractional.alpha`` is 3)."""
KEY_MAX = 64
"""Longest key [characters]."""
NAME_MAX = 64
"""Longest ``scenario.name`` [characters]; it becomes a file name (recordings, ``run``'s folder)."""
DESCRIPTION_MAX = 500
"""Longest ``scenario.description`` [characters], one line."""
STRING_MAX = 1000
"""Longest other string value [characters]."""
ARRAY_MAX = 10_000
"""Most items of an array (and of ``sweep.values``)."""
SWEEP_VALUES_MAX = ARRAY_MAX
"""Most values of a sweep."""
INTEGER_MAX = 2**63 - 1
"""Integers are 64-bit (TOML's own bound)."""
PHYSICS_DT_MIN_S = 1e-5
"""Smallest ``timing.physics_dt_s`` [s]."""
PHYSICS_STEPS_MAX = 5_000_000
"""Most physics steps in a run (``duration_s / physics_dt_s``): about 25 s of MuJoCo on an arm."""
CONTROL_PERIODS_MAX = 150_000
"""Most control periods in a run (``duration_s / period_s``): about 30 s on an arm, 600 s simulated at 4 ms."""
