"""A conformance check for strategy authors: ``check_strategy(Factory, **params)``.

Run it in your own tests::

    from fuzzy_foaic.testing import check_strategy
    report = check_strategy(MyController, kp=2e-5)
    assert report.closed_loop_stable

It checks what the loop relies on (see :mod:`fuzzy_foaic.control.interface`):

1. the factory builds from ``(period_s, **params)`` (validated through its
   ``Params`` when it declares one);
2. ``step`` returns a finite float for bounded inputs (forces in
   ``[0, 50] N``, desired forces in ``[1, 20] N``);
3. after ``reset()`` the same inputs give the same outputs, bit for bit;
4. ``signals()``, when present, maps non-empty strings to finite floats and
   keeps the same names every step;
5. a short closed-loop run on the 1-DOF scenario completes (to its end, or to
   a clean divergence stop that the report states).

A failed check raises :class:`ConformanceError` saying which and why.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .assets import scenarios_dir
from .bench.loop import TRACE_NAMES, Episode
from .control.interface import StrategyFactory
from .control.params import build_params
from .scenario import load_scenario

PERIOD_S = 0.004
"""The control period of the checks [s] (the paper's)."""


class ConformanceError(AssertionError):
    """A strategy that breaks the interface."""


@dataclass(frozen=True)
class ConformanceReport:
    """What :func:`check_strategy` found."""

    steps_checked: int
    signal_names: tuple[str, ...]
    closed_loop_stable: bool
    closed_loop_stop_reason: str | None
    closed_loop_rms_error_n: float | None


def _inputs(n: int, seed: int = 12345) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    f_e = np.concatenate([np.zeros(10), rng.uniform(0.0, 50.0, n - 10)])
    f_d = rng.uniform(1.0, 20.0, n)
    return f_e, f_d


def build(factory: StrategyFactory, period_s: float = PERIOD_S, **params: Any):
    """Build the strategy as the bench does: ``params`` validated through ``Params`` if declared."""
    params_cls = getattr(factory, "Params", None)
    if params_cls is not None:
        validated = build_params(params_cls, params, "params")
        params = {f.name: getattr(validated, f.name) for f in dataclasses.fields(validated) if f.init}
    return factory(period_s, **params)


def _run_open_loop(strategy, f_e: np.ndarray, f_d: np.ndarray) -> tuple[list[float], list[dict]]:
    strategy.reset()
    us, sigs = [], []
    has_signals = callable(getattr(strategy, "signals", None))
    for k, (fe, fd) in enumerate(zip(f_e.tolist(), f_d.tolist())):
        u = strategy.step(fe, fd)
        if not isinstance(u, (float, int, np.floating)) or isinstance(u, bool):
            raise ConformanceError(f"step() returned {type(u).__name__} at step {k}; expected a float [m]")
        if not math.isfinite(float(u)):
            raise ConformanceError(f"step() returned {u!r} at step {k} for f_e = {fe:.3g} N, f_d = {fd:.3g} N")
        us.append(float(u))
        if has_signals:
            sig = strategy.signals()
            if not isinstance(sig, Mapping):
                raise ConformanceError(f"signals() returned {type(sig).__name__}; expected a mapping")
            for name, value in sig.items():
                if not isinstance(name, str) or not name or name in TRACE_NAMES:
                    raise ConformanceError(f"signals(): name {name!r} is empty, not a string, or a loop trace name")
                if not math.isfinite(float(value)):
                    raise ConformanceError(f"signals()[{name!r}] = {value!r} at step {k} is not finite")
            if sigs and set(sig) != set(sigs[0]):
                raise ConformanceError(f"signals() changed its names at step {k}: {sorted(sig)} vs {sorted(sigs[0])}")
            sigs.append({n: float(v) for n, v in sig.items()})
    return us, sigs


def check_strategy(
    factory: StrategyFactory, *, steps: int = 500, closed_loop_s: float = 1.0, **params: Any
) -> ConformanceReport:
    """Check ``factory`` (built with ``params``) against the strategy interface; see the module docstring."""
    strategy = build(factory, PERIOD_S, **params)
    for method in ("reset", "step"):
        if not callable(getattr(strategy, method, None)):
            raise ConformanceError(f"{factory!r} built {strategy!r}, which has no {method}()")
    f_e, f_d = _inputs(steps)
    first, sig1 = _run_open_loop(strategy, f_e, f_d)
    second, sig2 = _run_open_loop(strategy, f_e, f_d)
    if first != second:
        k = next(i for i, (a, b) in enumerate(zip(first, second)) if a != b)
        raise ConformanceError(f"after reset() step {k} gave {second[k]!r} instead of {first[k]!r}: state survives reset()")
    if sig1 != sig2:
        raise ConformanceError("after reset() signals() differ for the same inputs: state survives reset()")

    scenario = load_scenario(
        scenarios_dir() / "onedof-constant.toml",
        {"timing.duration_s": closed_loop_s, "timing.contact_stage_s": closed_loop_s / 2},
    )
    episode = Episode(scenario)
    strategy = build(factory, scenario.timing.period_s, **params)
    strategy.reset()
    while not episode.done:
        obs = episode.observe()
        episode.step(strategy.step(obs.f_obs, obs.f_d))
    tracking = episode.traces["t"][: episode.k] >= scenario.timing.contact_stage_s
    err = (episode.traces["f_e"] - episode.traces["f_d"])[: episode.k][tracking]
    rms = float(np.sqrt(np.mean(err * err))) if err.size and np.all(np.isfinite(err)) else None
    return ConformanceReport(steps, tuple(sig1[0]) if sig1 else (), episode.stable, episode.stop_reason, rms)
