"""What the Python API returns: a run, a set of runs, a study, a tuning and an evaluation, with arrays, tables and figures.

Every trace is a 1-D ``numpy.ndarray`` of ``float64``, one value per control period the run
reached (shape ``(n,)``, ``n <= duration_s / period_s + 1``; a run stopped early is shorter), in SI
units: :data:`TRACE_UNITS`. ``to_pandas()`` needs pandas (installed with SALib, a dependency; an
:class:`ImportError` naming it where it is missing);
``plot()`` needs matplotlib (a dependency) and returns the :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..bench.records import RunResult as EngineResult
from ..bench.runner import record_of
from ..scenario import Scenario

TRACE_UNITS = {
    "t": "s",
    "f_e": "N",
    "f_obs": "N",
    "f_d": "N",
    "force_error": "N",
    "k_e": "N/m",
    "x": "m",
    "x_c": "m",
    "u": "m",
}
"""The loop's traces and their units: time ``t`` [s]; the true contact force ``f_e`` [N] along the
surface normal, the force the controller sees ``f_obs`` [N] (sensor, noise), the desired force
``f_d`` [N], ``force_error = f_d - f_e`` [N]; the surface stiffness ``k_e`` [N/m]; the tip ``x`` and
the commanded tip ``x_c`` [m] along the normal from the true surface (> 0: penetrating) and the
strategy's offset ``u`` [m]. A strategy's own ``signals()`` are traces too (the built-ins:
``sigma`` [1], ``rho`` [m/s])."""


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ImportError("to_pandas() needs pandas: pip install pandas") from None
    return pandas


def _figure(ax):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 3.6), layout="constrained")
    return ax.figure, ax


@dataclass(frozen=True)
class RunResult:
    """One run: its traces as arrays, its metrics, and everything it was run with.

    ``result["f_e"]`` (or ``result.traces["f_e"]``) is a trace, a ``(n,)`` float64 array with one
    value per control period reached: ``t`` [s], ``f_e`` (the true normal contact force), ``f_obs``
    (what the controller sees), ``f_d`` (desired) and ``force_error = f_d - f_e`` [N], ``k_e`` [N/m]
    (the surface stiffness), ``x`` and ``x_c`` (the tip and the commanded tip along the normal from
    the true surface, > 0 penetrating) and ``u`` (the strategy's offset) [m] (:data:`TRACE_UNITS`),
    and the strategy's own, named in ``result.signals``. The fields: ``label``, ``strategy``,
    ``spec``, ``scenario``, ``traces``, ``metrics``, ``parameters`` (every parameter the strategy was
    built with), ``stop_reason``, ``signals``, ``record`` (as ``results.json`` holds it) and
    ``engine_result``. The metrics (:data:`fuzzy_foaic.bench.METRIC_NAMES`)
    are over the TRUE contact force: ``contact_time_s`` [s], ``peak_force_n`` [N], ``overshoot_pct``
    [%] (the contact stage's peak over ``f_d``), ``overshoot_settled_pct`` [%], ``settling_time_s``
    [s] (2 % band; ``None`` when not settled), ``rms_error_n``, ``max_abs_error_n`` [N],
    ``rms_error_pct``, ``max_error_pct`` [%], ``contact_lost_s`` [s], ``stable`` (bool),
    ``wall_time_s`` [s] and ``real_time_factor`` [1], the force guard's ``guard_trips`` [1] and
    ``guarded_s`` [s], and for the arms ``path_error_rms_m`` [m] and ``tool_axis_error_rms_deg`` [deg]."""

    label: str
    """The run's label in tables (the strategy's name, or ``name[key=value]`` for a sweep's run)."""
    strategy: str
    """The strategy's table name (its factory's ``name``)."""
    spec: str
    """What named the strategy for the engines (a name or ``module:attr``)."""
    scenario: Scenario
    """The validated scenario the run ran (its :attr:`~fuzzy_foaic.scenario.Scenario.overrides` say
    what was changed from the file)."""
    traces: dict[str, np.ndarray]
    """Name to a ``(n,)`` float64 array, one value per control period reached (:data:`TRACE_UNITS`)."""
    metrics: dict[str, Any]
    """The run's metrics (units in the class docstring)."""
    parameters: dict[str, Any]
    """Every parameter the strategy was built with, defaults and shared groups included."""
    stop_reason: str | None
    """Why an unstable run stopped early (``"runaway: ..."``), ``None`` for a stable run."""
    signals: tuple[str, ...]
    """The names of the strategy's own traces (its ``signals()``)."""
    record: dict = field(repr=False)
    """The run's record as ``results.json`` holds it (scenario parameters, provenance, ...)."""
    engine_result: EngineResult = field(repr=False, compare=False)
    """The engine's own result (:class:`fuzzy_foaic.bench.RunResult`)."""

    @classmethod
    def of(cls, result: EngineResult) -> RunResult:
        """The API's result of an engine's result."""
        traces = {k: np.asarray(v, dtype=float) for k, v in result.traces.items()}
        if "f_d" in traces and "f_e" in traces and "force_error" not in traces:
            traces["force_error"] = traces["f_d"] - traces["f_e"]
        spec = result.spec
        return cls(spec.label, result.strategy_name, spec.strategy, spec.scenario, traces, dict(result.metrics),
                   dict(result.strategy_parameters), result.stop_reason, tuple(result.signal_names),
                   record_of(result), result)

    @property
    def stable(self) -> bool:
        """Whether the run reached its end (no ``stop_reason``)."""
        return self.stop_reason is None

    @property
    def t(self) -> np.ndarray:
        """Time [s], shape ``(n,)``."""
        return self.traces["t"]

    @property
    def f_e(self) -> np.ndarray:
        """True normal contact force [N], shape ``(n,)``."""
        return self.traces["f_e"]

    @property
    def f_d(self) -> np.ndarray:
        """Desired normal force [N], shape ``(n,)``."""
        return self.traces["f_d"]

    def __getitem__(self, name: str) -> np.ndarray:
        """The trace ``name`` (:data:`TRACE_UNITS`, or one of :attr:`signals`)."""
        try:
            return self.traces[name]
        except KeyError:
            raise KeyError(f"{name!r}: no such trace; the run has {', '.join(self.traces)}") from None

    def to_pandas(self):
        """The traces as a ``pandas.DataFrame``, one row per control period (columns as
        :attr:`traces`, SI units), indexed by ``t`` [s]."""
        pd = _pandas()
        return pd.DataFrame({k: v for k, v in self.traces.items() if k != "t"}, index=pd.Index(self.t, name="t"))

    def plot(self, ax=None):
        """The contact force ``f_e`` and the desired force ``f_d`` [N] against ``t`` [s]; drawn on
        ``ax`` when given; returns the figure."""
        fig, ax = _figure(ax)
        ax.plot(self.t, self.f_d, color="0.4", ls="--", lw=1.0, label="f_d")
        ax.plot(self.t, self.f_e, lw=1.2, label=f"{self.label} f_e")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("normal force [N]")
        ax.set_title(self.scenario.name)
        ax.legend(loc="best", fontsize="small")
        return fig


@dataclass(frozen=True)
class RunSet:
    """Many runs (:func:`fuzzy_foaic.run_many`), in the order planned; iterate it, index it by
    position or label, ``to_pandas()`` for the metrics table, ``plot()`` for the forces."""

    runs: tuple[RunResult, ...]
    """The runs, each a :class:`RunResult`."""
    out: Path | None = None
    """The folder holding ``results.json``, ``results.csv`` and ``table.md``, where one was given."""

    def __len__(self) -> int:
        return len(self.runs)

    def __iter__(self) -> Iterator[RunResult]:
        return iter(self.runs)

    def __getitem__(self, key: int | str) -> RunResult:
        """The run at position ``key``, or the first run labelled ``key``."""
        if isinstance(key, str):
            for r in self.runs:
                if r.label == key:
                    return r
            raise KeyError(f"{key!r}: no run of that label; the labels: {', '.join(r.label for r in self.runs)}")
        return self.runs[key]

    def to_pandas(self):
        """One row per run: ``scenario``, ``label``, ``strategy``, ``seed``, ``stop_reason`` and every
        metric (units in :class:`RunResult`)."""
        pd = _pandas()
        rows = [{"scenario": r.scenario.name, "label": r.label, "strategy": r.strategy, "seed": r.scenario.seed,
                 "stop_reason": r.stop_reason, **r.metrics} for r in self.runs]
        return pd.DataFrame(rows)

    def plot(self, ax=None):
        """Every run's contact force ``f_e`` [N] against ``t`` [s], each scenario's ``f_d`` once;
        returns the figure."""
        fig, ax = _figure(ax)
        drawn = set()
        for r in self.runs:
            if r.scenario.name not in drawn:
                drawn.add(r.scenario.name)
                ax.plot(r.t, r.f_d, color="0.4", ls="--", lw=1.0, label=f"f_d {r.scenario.name}")
            ax.plot(r.t, r.f_e, lw=1.1, label=r.label if len(drawn) == 1 else f"{r.scenario.name} {r.label}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("normal force [N]")
        ax.legend(loc="best", fontsize="small")
        return fig


@dataclass(frozen=True)
class StudyResult:
    """A study (:func:`fuzzy_foaic.run_study`): its table and its summary."""

    name: str
    """The study's name (its base scenario's)."""
    table: Any = field(repr=False)
    """``study.parquet`` as a ``pyarrow.Table``: one row per sample and strategy (``sample``,
    ``strategy``, the varied keys' values in their units, every metric but the wall-clock ones,
    ``stable``, ``contact_lost``, ``failed``, ``stop_reason``, ``seed``)."""
    summary: dict = field(repr=False)
    """``summary.json``: per strategy and metric the median, interquartile mean with its 95 %
    bootstrap interval, percentiles, failure rates, rankings (and Sobol indices with ``saltelli``)."""
    out: Path | None = None
    """The folder of ``study.parquet``, ``summary.md``, ``summary.json`` and the figures, where one was given."""

    def to_pandas(self):
        """:attr:`table` as a ``pandas.DataFrame`` (one row per sample and strategy)."""
        _pandas()
        return self.table.to_pandas()

    def plot(self, metric: str = "rms_error_pct", ax=None):
        """The distribution of ``metric`` per strategy (a box plot over the samples); returns the figure."""
        fig, ax = _figure(ax)
        rows = self.table.to_pylist()
        names = list(dict.fromkeys(r["strategy"] for r in rows))
        if rows and metric not in rows[0]:
            raise KeyError(f"{metric!r}: not a column of the study; the columns: {', '.join(rows[0])}")
        data = [[r[metric] for r in rows if r["strategy"] == n and r[metric] is not None] for n in names]
        ax.boxplot(data, tick_labels=names)
        ax.set_ylabel(metric)
        ax.set_title(self.name)
        ax.tick_params(axis="x", labelrotation=30)
        return fig


@dataclass(frozen=True)
class TuningResult:
    """A tuning (:func:`fuzzy_foaic.run_tuning`): the best parameters of each strategy and every trial."""

    best: dict[str, dict[str, Any]]
    """Strategy name to its tuned parameters (the best trial's values, in the ``Params`` units)."""
    doc: dict = field(repr=False)
    """``tuning.json``: every trial's parameters and objective, and the held-out comparison (``test``)."""
    out: Path
    """The folder of ``tuning.json``, ``comparison.md``, ``<strategy>.toml`` and the figures."""

    def to_pandas(self):
        """One row per trial: ``strategy``, ``number``, ``objective`` and the trial's parameters."""
        pd = _pandas()
        rows = [{"strategy": n, "number": t["number"], "objective": t["objective"], **t.get("params", {})}
                for n, s in self.doc["strategies"].items() for t in s["trials"]]
        return pd.DataFrame(rows)


@dataclass(frozen=True)
class EvaluationResult:
    """An evaluation (:func:`fuzzy_foaic.run_evaluation`): the scorecard."""

    scorecard: dict = field(repr=False)
    """``scorecard.json``: the protocol's identity, each strategy's metrics and failures, the sentences."""
    out: Path
    """The folder of ``scorecard.json``, ``scorecard.md``, ``scorecard.html`` and the figures."""

    @property
    def sentences(self) -> dict[str, dict[str, str]]:
        """Per evaluated strategy, the scorecard's sentences (what it does better or worse than the built-ins)."""
        return self.scorecard.get("sentences", {})
