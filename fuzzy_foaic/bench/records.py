"""The run's records: what a run is asked (:class:`RunSpec`), what it gives (:class:`RunResult`),
its traces' names and the first words of its stop reasons.

The single run (:mod:`~fuzzy_foaic.bench.loop`), the batched engine (:mod:`~fuzzy_foaic.bench.batch`),
the studies and the tuning all read and write these; the metrics of a record are
:mod:`~fuzzy_foaic.bench.metrics`'.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..scenario import Scenario

TRACE_NAMES = ("t", "f_e", "f_obs", "f_d", "k_e", "x", "x_c", "u")
"""Sampled signals of a run, one value per control period: time [s], true and observed
normal force [N], desired force [N], surface stiffness [N/m], tip and commanded tip
position along ``n`` relative to the true surface [m], offset ``u`` [m]. The strategy's
own ``signals()`` (the built-ins: ``sigma``, ``rho`` [m/s]) are traces too."""
TRACE_SET = frozenset((*TRACE_NAMES, "force_error"))
"""The names a strategy's signals may not take: :data:`TRACE_NAMES` and ``force_error``
(``f_d - f_e``, recorded beside them)."""

STOP_REASONS = ("diverged", "torque_limit", "force_limit", "runaway", "contact_lost", "strategy_error", "device_overflow")
"""The first word of every ``stop_reason`` (``"runaway: the tip is ..."``)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a bench: a strategy on a (possibly swept) scenario."""

    label: str
    strategy: str
    """What names the strategy (a registry or entry-point name, or ``module:attr``);
    every process resolves it again."""
    scenario: Scenario
    overrides: tuple[tuple[str, Any], ...] = ()
    """Keys changed from the scenario by a sweep, ``(dotted key, value)``."""
    timeout_s: float | None = None
    """Wall-clock limit of the run [s] (``--run-timeout``), or none: past it the run stops as
    ``strategy_error: timeout`` (not deterministic)."""
    params: Any = field(default=None, compare=False)
    """The strategy's validated ``Params``, resolved once when the run was planned
    (:func:`~fuzzy_foaic.bench.runner.check_plan`); ``None``: the run resolves them from its
    scenario (a spec made by hand, or a factory without ``Params``)."""


@dataclass
class RunResult:
    """What one run produced."""

    spec: RunSpec
    traces: dict[str, np.ndarray]
    """One array per period: :data:`TRACE_NAMES` and the strategy's signals."""
    metrics: dict
    warnings: dict[str, int] = field(default_factory=dict)
    scene: dict[str, np.ndarray] | None = None
    """With ``capture_scene``: ``body_pos`` (n, nbody, 3) and ``body_quat`` (n, nbody, 4, w x y z)
    in the world frame, ``contact_pos`` (n, 3) and ``contact_normal`` (n, 3), MuJoCo's contact normal
    pointing into the surface (NaN without contact), ``normal`` (3,) the controller's last normal."""
    stop_reason: str | None = None
    """Why an unstable run stopped early (``None`` for a stable run): ``"<kind>: <details>"``, the
    kind one of :data:`STOP_REASONS`."""
    strategy_name: str = ""
    """The table name of the strategy (its factory's ``name``)."""
    strategy_parameters: dict = field(default_factory=dict)
    """Every parameter the strategy was built with, defaults and resolved choices included."""
    signal_names: tuple[str, ...] = ()
