"""The columns of a study table (light: read by the tuner's objective parser at CLI start-up)."""

from ..bench.metrics import MACHINE, METRIC_NAMES

WALL_CLOCK = MACHINE
"""Metrics left out of the table: they measure the machine, not the controller (and would make
two runs of the same study differ)."""
OWN_COLUMNS = ("stable", "contact_lost", "failed", "stop_reason")
RESULT_METRICS = tuple(m for m in METRIC_NAMES if m not in WALL_CLOCK and m not in OWN_COLUMNS)
"""Numeric metrics kept per row (as float64; ``stable`` is a column of its own)."""
RESULT_COLUMNS = (*RESULT_METRICS, *OWN_COLUMNS)
