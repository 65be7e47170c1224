"""The metrics of a run: a registry of functions of its record, each with its name, unit and direction.

A metric is one function of the run's :class:`RunSamples` registered with :func:`metric` (its
name, unit, and whether lower is better); :data:`METRICS` holds them in the order of the output
format (results.json/csv, tables, the study's columns), and the studies, the tuning objective,
the protocols and the scorecards read it. A metric the engine reports itself (the force guard's,
the plant's path metrics) reads :attr:`RunSamples.reported`.

All forces are the TRUE normal contact force ``f_e`` [N] (MuJoCo's contact
solution), not the sensor estimate the strategy sees.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .approach import metric_traces

SETTLING_BAND = 0.02
"""Settling: ``|f_e - f_d| <= 2 % f_d`` from then on."""
SETTLED_WINDOW_S = 0.2
"""``overshoot_settled_pct``'s settled force: the mean ``f_e`` over the contact stage's last this
many seconds [s] (the whole stage when it is shorter)."""
SETTLING_DWELL_S = 0.5
"""Settling also needs the band held this long [s] before the run's last sample: a signal that
enters the band in the last samples has not shown that it stays (not settled: null)."""

Value = float | bool | None


class RunSamples:
    """What a run's metrics are computed from: its samples (``t`` [s], true force ``f_e`` and
    desired force ``f_d`` [N]; ``traces``, every trace over the same samples, for a metric that
    needs more), its stages, whether it was stable, its wall-clock time, and what the engine
    reported itself (``reported``: the guard's and the plant's path metrics)."""

    def __init__(
        self,
        t: np.ndarray,
        f_e: np.ndarray,
        f_d: np.ndarray,
        contact_stage_s: float,
        stable: bool,
        wall_time_s: float,
        duration_s: float,
        period_s: float | None = None,
        settling_dwell_s: float = SETTLING_DWELL_S,
        reported: Mapping[str, Value] | None = None,
        traces: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        self.t, self.f_e, self.f_d = t, f_e, f_d
        self.traces = traces if traces is not None else {"t": t, "f_e": f_e, "f_d": f_d}
        self.contact_stage_s = contact_stage_s
        self.stable = stable
        self.wall_time_s = wall_time_s
        self.duration_s = duration_s
        self.period_s = period_s
        self.settling_dwell_s = settling_dwell_s
        self.reported = dict(reported or {})

    @functools.cached_property
    def contact(self) -> np.ndarray:
        """The contact stage's samples (``t < contact_stage_s``)."""
        return self.t < self.contact_stage_s

    @functools.cached_property
    def tracking(self) -> np.ndarray:
        """The tracking stage's samples (``t >= contact_stage_s``)."""
        return ~self.contact

    @functools.cached_property
    def error(self) -> np.ndarray:
        """``f_e - f_d`` [N]."""
        return self.f_e - self.f_d

    @functools.cached_property
    def tracking_error(self) -> tuple[float, float, float] | None:
        """``(rms, max |error|, mean f_d)`` over the tracking stage [N]; ``None`` without one."""
        if not self.tracking.any():
            return None
        e = self.error[self.tracking]
        rms = float(np.sqrt(np.mean(e * e)))
        peak = float(np.max(np.abs(e)))
        return rms, peak, float(np.mean(self.f_d[self.tracking]))


@dataclass(frozen=True)
class Metric:
    """One metric: its name (a column of every result), unit, direction and function."""

    name: str
    unit: str
    lower_is_better: bool | None
    """``True``: a score, lower is better (what a protocol may score and a tuner minimise);
    ``False``: higher is better; ``None``: describes the run or the machine, no direction."""
    machine: bool
    """It measures the machine, not the controller (left out of a study's table)."""
    compute: Callable[[RunSamples], Value]
    doc: str


METRICS: dict[str, Metric] = {}
"""Every metric by name, in the output format's order."""


def metric(name: str, unit: str, lower_is_better: bool | None, machine: bool = False):
    """Register the decorated function of a :class:`RunSamples` as the metric ``name``."""

    def add(compute: Callable[[RunSamples], Value]) -> Callable[[RunSamples], Value]:
        if name in METRICS:
            raise ValueError(f"metric {name!r} is registered already")
        METRICS[name] = Metric(name, unit, lower_is_better, machine, compute, (compute.__doc__ or "").strip())
        return compute

    return add


def reported(name: str, unit: str, lower_is_better: bool | None, doc: str) -> None:
    """Register ``name`` as a metric the engine reports itself (null until it does)."""

    def compute(record: RunSamples) -> Value:
        return record.reported.get(name)

    compute.__doc__ = doc
    metric(name, unit, lower_is_better)(compute)


@metric("contact_time_s", "s", None)
def contact_time_s(r: RunSamples) -> Value:
    """First sample with ``f_e > 0`` (null if none)."""
    touched = np.nonzero(r.f_e > 0.0)[0]
    return float(r.t[touched[0]]) if touched.size else None


@metric("peak_force_n", "N", True)
def peak_force_n(r: RunSamples) -> Value:
    """Max ``f_e`` in the contact stage ``t < contact_stage_s``."""
    return float(np.max(r.f_e[r.contact])) if r.contact.any() else None


@metric("overshoot_pct", "%", True)
def overshoot_pct(r: RunSamples) -> Value:
    """Max of ``100 (f_e - f_d) / f_d`` in the contact stage, floored at 0."""
    if not r.contact.any():
        return None
    return max(0.0, float(np.max(100.0 * r.error[r.contact] / r.f_d[r.contact])))


@metric("overshoot_settled_pct", "%", True)
def overshoot_settled(r: RunSamples) -> Value:
    """Max of ``100 (f_e - f_s) / f_s`` in the contact stage over the force it settles to
    (:func:`overshoot_settled_pct`)."""
    return overshoot_settled_pct(r.t, r.f_e, r.contact_stage_s) if r.contact.any() else None


@metric("settling_time_s", "s", True)
def settling_time_s(r: RunSamples) -> Value:
    """First time after which ``|f_e - f_d| <= 2 % f_d`` holds to the end, held at least the dwell."""
    t = r.t
    outside = np.nonzero(np.abs(r.error) > SETTLING_BAND * np.abs(r.f_d))[0]
    settled = None
    if not outside.size:
        settled = float(t[0]) if len(t) else None
    elif outside[-1] < len(t) - 1 and r.stable:
        settled = float(t[outside[-1] + 1])
    if settled is not None and float(t[-1]) - settled >= r.settling_dwell_s - 1e-9:
        return settled
    return None


@metric("rms_error_n", "N", True)
def rms_error_n(r: RunSamples) -> Value:
    """The rms of ``f_e - f_d`` over the tracking stage."""
    return None if r.tracking_error is None else r.tracking_error[0]


@metric("max_abs_error_n", "N", True)
def max_abs_error_n(r: RunSamples) -> Value:
    """The largest ``|f_e - f_d|`` over the tracking stage."""
    return None if r.tracking_error is None else r.tracking_error[1]


@metric("rms_error_pct", "%", True)
def rms_error_pct(r: RunSamples) -> Value:
    """``rms_error_n`` over the tracking stage's mean ``f_d``, in %."""
    if r.tracking_error is None:
        return None
    rms, _, mean_fd = r.tracking_error
    return 100.0 * rms / mean_fd


@metric("max_error_pct", "%", True)
def max_error_pct(r: RunSamples) -> Value:
    """``max_abs_error_n`` over the tracking stage's mean ``f_d``, in %."""
    if r.tracking_error is None:
        return None
    _, peak, mean_fd = r.tracking_error
    return 100.0 * peak / mean_fd


@metric("contact_lost_s", "s", True)
def contact_lost_s(r: RunSamples) -> Value:
    """Time out of contact in the tracking stage: the periods with ``f_e <= 0`` times the period."""
    if not r.tracking.any():
        return None
    period_s = r.period_s
    if period_s is None:
        period_s = float(r.t[1] - r.t[0]) if len(r.t) > 1 else 0.0
    return float(np.count_nonzero(r.f_e[r.tracking] <= 0.0)) * period_s


reported("guard_trips", "", True, "How many times the force guard tripped (the engine's count).")
reported("guarded_s", "s", None, "Time the force guard held the command [s] (the engine's).")
reported("path_error_rms_m", "m", True, "The arms' rms distance of the tip from its path (the plant's).")
reported("tool_axis_error_rms_deg", "deg", True, "The arms' rms tool-axis error (the plant's).")


@metric("stable", "", False)
def stable(r: RunSamples) -> Value:
    """The run reached its end with a finite state and bounded force."""
    return bool(r.stable)


@metric("wall_time_s", "s", None, machine=True)
def wall_time_s(r: RunSamples) -> Value:
    """The run's wall-clock time."""
    return float(r.wall_time_s)


@metric("real_time_factor", "", None, machine=True)
def real_time_factor(r: RunSamples) -> Value:
    """Simulated over wall-clock time."""
    return float(r.duration_s / r.wall_time_s) if r.wall_time_s > 0 else math.inf


METRIC_NAMES = tuple(METRICS)
"""The metrics' names, in the output format's order."""

SCORES = tuple(m.name for m in METRICS.values() if m.lower_is_better)
"""The metrics a protocol may score and a tuner may minimise (lower is better)."""

MACHINE = tuple(m.name for m in METRICS.values() if m.machine)
"""The metrics that measure the machine, not the controller."""


def compute_metrics(
    t: np.ndarray,
    f_e: np.ndarray,
    f_d: np.ndarray,
    contact_stage_s: float,
    stable: bool,
    wall_time_s: float,
    duration_s: float,
    period_s: float | None = None,
    settling_dwell_s: float = SETTLING_DWELL_S,
    traces: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Value]:
    """Metrics of one run from its samples (``t`` [s], ``f_e``, ``f_d`` [N]).

    * ``contact_time_s``: first sample with ``f_e > 0`` (null if none).
    * ``peak_force_n``: max ``f_e`` in the contact stage ``t < contact_stage_s``.
    * ``overshoot_pct``: max of ``100 (f_e - f_d) / f_d`` in the contact stage, floored at 0.
    * ``overshoot_settled_pct``: max of ``100 (f_e - f_s) / f_s`` in the contact stage, floored at
      0, where ``f_s`` is the force the run settles to: the mean ``f_e`` over the samples of the
      stage's last :data:`SETTLED_WINDOW_S` (``contact_stage_s - 0.2 <= t < contact_stage_s``; the
      whole stage when shorter). Null when ``f_s <= 0`` (no contact at the stage's end) or the run
      stopped before the stage's end.
    * ``settling_time_s``: first time ``t_s`` after which ``|f_e - f_d| <= 2 % f_d`` holds to the
      end, the end at least ``settling_dwell_s`` (:data:`SETTLING_DWELL_S`) later: null if it never
      enters the band for good, enters it less than the dwell before the end (not decidable:
      not settled), or the run is unstable and left the band.
    * ``rms_error_n``, ``max_abs_error_n``: over the tracking stage ``t >= contact_stage_s``;
      ``rms_error_pct`` and ``max_error_pct`` are those over the mean ``f_d`` of that stage, in %.
    * ``contact_lost_s``: time out of contact in the tracking stage [s]: the periods with
      ``f_e <= 0`` times the period ``period_s`` (the samples' spacing when not given); 0 when
      the run never lost contact there, null without a tracking stage.
    * ``stable``: the run reached its end with a finite state and bounded force.
    * ``wall_time_s``, ``real_time_factor`` (simulated / wall time).

    An unstable run's error metrics cover the samples it reached.
    """
    record = RunSamples(t, f_e, f_d, contact_stage_s, stable, wall_time_s, duration_s, period_s, settling_dwell_s,
                        traces=traces)
    return {name: m.compute(record) for name, m in METRICS.items()}


def guard_metrics(guard: Any) -> dict:
    """The force guard's metrics (a :class:`~fuzzy_foaic.plants.guard.ForceGuard` or ``None``):
    ``guard_trips`` and ``guarded_s`` [s] (0 without a guard)."""
    return {"guard_trips": guard.trips if guard else 0, "guarded_s": guard.guarded_s if guard else 0.0}


def run_metrics(traces: Mapping[str, np.ndarray], reached: int, timing, stable: bool, wall_s: float) -> dict:
    """:func:`compute_metrics` of a run's traces up to ``reached`` periods,
    over their finite samples (a diverged run's metrics stop at its first non-finite force); every
    metric ``None`` without a sample (a strategy that failed before ``t = 0``)."""
    bad = np.nonzero(~np.isfinite(traces["f_e"]))[0]
    good = slice(0, bad[0] if bad.size else reached)
    if good.stop:
        return compute_metrics(
            traces["t"][good],
            traces["f_e"][good],
            traces["f_d"][good],
            timing.contact_stage_s,
            stable,
            wall_s,
            float(traces["t"][-1]) if reached else 0.0,
            period_s=timing.period_s,
            traces={name: values[good] for name, values in traces.items()},
        )
    metrics = dict.fromkeys(METRIC_NAMES)
    metrics.update(stable=stable, wall_time_s=wall_s, real_time_factor=0.0)
    return metrics


def record_metrics(traces: Mapping[str, np.ndarray], timing, stable: bool, wall_s: float, guard: Any,
                   k_h: int | None) -> tuple[dict, float]:
    """A finished run's metrics from its traces (every period it reached), the single run's and
    each batched world's alike: the registry's (:func:`run_metrics`), from the handover on for a
    guarded approach (``k_h`` its handover period, ``-1`` where it never handed over; ``None``: not
    guarded), then the force guard's (:func:`guard_metrics`). Also returns the end of the contact
    stage on the run's clock [s] (``inf``: never handed over), from which the plant's path metrics count."""
    stage = timing.contact_stage_s
    if k_h is None:
        metrics = run_metrics(traces, len(traces["t"]), timing, stable, wall_s)
    else:
        since, periods = metric_traces(traces, k_h if k_h >= 0 else None, timing.period_s)
        metrics = run_metrics(since, periods, timing, stable, wall_s)
        stage = stage + k_h * timing.period_s if k_h >= 0 else math.inf
    metrics.update(guard_metrics(guard))
    return metrics, stage


def overshoot_settled_pct(t: np.ndarray, f_e: np.ndarray, contact_stage_s: float) -> float | None:
    """The contact stage's peak over the force it settles to, in % (``compute_metrics``' definition;
    null without a settled contact force)."""
    contact = t < contact_stage_s
    window = contact & (t >= contact_stage_s - SETTLED_WINDOW_S - 1e-9)  # (1e-9 s: t = k T rounds)
    if not window.any() or t[-1] < contact_stage_s:  # stopped before the stage's end
        return None
    settled = float(np.mean(f_e[window]))
    if settled <= 0.0:
        return None
    return max(0.0, 100.0 * (float(np.max(f_e[contact])) - settled) / settled)
