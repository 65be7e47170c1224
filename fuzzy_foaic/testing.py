"""A conformance check for strategy authors: ``check_strategy(Factory, **params)``.

Run it in your own tests (or ``fuzzy-foaic check STRATEGY`` on the command line)::

    from fuzzy_foaic.testing import check_strategy
    check_strategy(MyController, kp=2e-5)          # raises ConformanceError on any failure
    check_strategy("mymodule:MyController")        # a registered name or module:attr works too

It checks what the loop relies on (see :mod:`fuzzy_foaic.control.interface`):

1. the factory's first parameter is ``period_s`` (``Factory(period_s, **params)``: a factory
   whose first parameter is a gain would silently get the period as that gain);
2. it builds from ``(period_s, **params)`` (validated through its ``Params`` when it declares
   one) into an object with ``reset()`` and ``step()``;
3. ``step`` returns a finite float (a Python or NumPy float; an int passes too) for bounded
   inputs (forces in ``[0, 50] N``, desired forces in ``[1, 20] N``);
4. after ``reset()`` the same inputs give the same outputs, bit for bit;
5. ``signals()``, when present, maps non-empty strings (none of the loop's trace names) to
   finite real scalars and keeps the same names every step;
6. a closed-loop run on the reference plant (the 1-DOF scenario ``onedof-constant``,
   ``closed_loop_s`` long) is stable: it reaches its end with no stop (a wrong-sign law loses
   contact, a runaway gain hits a limit).

Every failure is one line of :attr:`ConformanceReport.failures`; by default they are raised
together as one :class:`ConformanceError` (``raise_on_failure=False`` returns the report).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import numbers
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .assets import scenarios_dir
from .bench.loop import TRACE_NAMES, Episode
from .control.interface import StrategyFactory
from .control.params import build_params
from .control.registry import StrategyError, resolve
from .scenario import load_scenario

PERIOD_S = 0.004
"""The control period of the checks [s] (the paper's)."""

REFERENCE_SCENARIO = "onedof-constant"
"""The reference plant of the closed-loop check (a shipped scenario's name)."""


class ConformanceError(AssertionError):
    """A strategy that breaks the interface (its message: one line per failure)."""


@dataclass(frozen=True)
class ConformanceReport:
    """What :func:`check_strategy` found."""

    steps_checked: int
    signal_names: tuple[str, ...]
    closed_loop_stable: bool
    closed_loop_stop_reason: str | None
    closed_loop_rms_error_n: float | None
    failures: tuple[str, ...] = ()
    """One line per failed check (empty: the strategy passes)."""

    @property
    def ok(self) -> bool:
        return not self.failures


class _Failed(Exception):
    """A check that failed (its message one line of the report)."""


def _inputs(n: int, seed: int = 12345) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    f_e = np.concatenate([np.zeros(10), rng.uniform(0.0, 50.0, n - 10)])
    f_d = rng.uniform(1.0, 20.0, n)
    return f_e, f_d


def period_first(factory: Any) -> str | None:
    """Why ``factory`` cannot be called as ``Factory(period_s, **params)`` (its first parameter
    must be named ``period_s``), or ``None``; a signature that cannot be read passes."""
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):
        return None
    params = list(signature.parameters.values())
    if params and params[0].kind is inspect.Parameter.VAR_POSITIONAL:
        return None
    if not params or params[0].kind not in (
        inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD
    ):  # fmt: skip
        return f"factory{signature} does not take period_s: write Factory(period_s, **params)"
    first = params[0].name
    if first != "period_s":
        return (
            f"factory{signature}: its first parameter is {first!r}, expected period_s (it is called as "
            f"Factory(period_s, **params) and would get the control period T [s] as {first})"
        )
    return None


def build(factory: StrategyFactory, period_s: float = PERIOD_S, **params: Any):
    """Build the strategy as the bench does: ``params`` validated through ``Params`` if declared."""
    params_cls = getattr(factory, "Params", None)
    if params_cls is not None:
        validated = build_params(params_cls, params, "params")
        params = {f.name: getattr(validated, f.name) for f in dataclasses.fields(validated) if f.init}
    return factory(period_s, **params)


def _scalar(where: str, value: Any, k: int) -> float:
    """``value`` as a finite float, else :class:`_Failed` naming ``where`` (``step()``, ``signals()[...]``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        text = " ".join(repr(value).split())[:60]
        raise _Failed(f"{where} gave {type(value).__name__} {text} at step {k}; expected a finite real scalar")
    if not math.isfinite(float(value)):
        raise _Failed(f"{where} gave {value!r} at step {k}; expected a finite value")
    return float(value)


def _run_open_loop(strategy, f_e: np.ndarray, f_d: np.ndarray) -> tuple[list[float], list[dict]]:
    strategy.reset()
    us, sigs = [], []
    has_signals = callable(getattr(strategy, "signals", None))
    for k, (fe, fd) in enumerate(zip(f_e.tolist(), f_d.tolist())):
        u = strategy.step(fe, fd)
        if isinstance(u, (bool, np.bool_)) or not isinstance(u, (float, int, np.floating, np.integer)):
            text = " ".join(repr(u).split())[:60]
            raise _Failed(f"step() returned {type(u).__name__} {text} at step {k}; expected a float [m]")
        if not math.isfinite(float(u)):
            raise _Failed(f"step() returned {u!r} at step {k} for f_e = {fe:.3g} N, f_d = {fd:.3g} N")
        us.append(float(u))
        if has_signals:
            sig = strategy.signals()
            if not isinstance(sig, Mapping):
                text = " ".join(repr(sig).split())[:60]
                raise _Failed(f"signals() returned {type(sig).__name__} {text}; expected a mapping of names to numbers")
            row = {}
            for name, value in sig.items():
                if not isinstance(name, str) or not name or name in (*TRACE_NAMES, "force_error"):
                    raise _Failed(f"signals(): name {name!r} is empty, not a string, or a loop trace name")
                row[name] = _scalar(f"signals()[{name!r}]", value, k)
            if sigs and set(row) != set(sigs[0]):
                raise _Failed(f"signals() changed its names at step {k}: {sorted(row)} vs {sorted(sigs[0])}")
            sigs.append(row)
    return us, sigs


def _closed_loop(factory: Any, closed_loop_s: float, params: dict) -> tuple[Episode, float | None]:
    scenario = load_scenario(
        scenarios_dir() / f"{REFERENCE_SCENARIO}.toml",
        {"timing.duration_s": closed_loop_s, "timing.contact_stage_s": closed_loop_s / 2},
    )
    episode = Episode(scenario)
    strategy = build(factory, scenario.timing.period_s, **params)
    strategy.reset()
    while not episode.done:
        obs = episode.observe()
        try:
            u = float(strategy.step(obs.f_obs, obs.f_d))
        except Exception as exc:
            raise _Failed(f"closed loop: step() raised {type(exc).__name__}: {exc} at t = {obs.t:.3f} s") from None
        if not math.isfinite(u):
            episode.fail(f"strategy_error: step() returned {u!r} at t = {obs.t:.3f} s")
            break
        episode.step(u)
    tracking = episode.traces["t"][: episode.k] >= scenario.timing.contact_stage_s
    err = (episode.traces["f_e"] - episode.traces["f_d"])[: episode.k][tracking]
    rms = float(np.sqrt(np.mean(err * err))) if err.size and np.all(np.isfinite(err)) else None
    return episode, rms


def check_strategy(
    factory: StrategyFactory | str,
    *,
    steps: int = 500,
    closed_loop_s: float = 1.0,
    raise_on_failure: bool = True,
    **params: Any,
) -> ConformanceReport:
    """Check ``factory`` (a factory, a registered name or ``module:attr``; built with ``params``)
    against the strategy interface; see the module docstring. Raises :class:`ConformanceError`
    listing every failure unless ``raise_on_failure`` is false."""
    if isinstance(factory, str):
        factory = resolve(factory).factory
    failures: list[str] = []
    sig1: list[dict] = []
    episode, rms = None, None

    def check(fn, *args):
        try:
            return fn(*args)
        except _Failed as exc:
            failures.append(str(exc))
        except Exception as exc:  # the strategy's own exception: one line naming where
            where = "open loop" if fn is _run_open_loop else "closed loop"
            failures.append(f"{where}: the strategy raised {type(exc).__name__}: {exc}")
        return None

    why = period_first(factory)
    strategy = None
    if why is not None:
        failures.append(why)
    else:
        try:
            strategy = build(factory, PERIOD_S, **params)
        except Exception as exc:
            failures.append(f"{factory!r}(period_s, **params) raised {type(exc).__name__}: {exc}")
    if strategy is not None:
        missing = [m for m in ("reset", "step") if not callable(getattr(strategy, m, None))]
        if missing:
            failures.append(f"{factory!r} built {strategy!r}, which has no {' and no '.join(m + '()' for m in missing)}")
            strategy = None
    if strategy is not None:
        f_e, f_d = _inputs(steps)
        first = check(_run_open_loop, strategy, f_e, f_d)
        second = check(_run_open_loop, strategy, f_e, f_d) if first is not None else None
        if first is not None and second is not None:
            (us1, sig1), (us2, sig2) = first, second
            if us1 != us2:
                k = next(i for i, (a, b) in enumerate(zip(us1, us2)) if a != b)
                failures.append(f"after reset() step {k} gave {us2[k]!r} instead of {us1[k]!r}: state survives reset()")
            elif sig1 != sig2:
                failures.append("after reset() signals() differ for the same inputs: state survives reset()")
        closed = check(_closed_loop, factory, closed_loop_s, params)
        if closed is not None:
            episode, rms = closed
            if not episode.stable:
                failures.append(
                    f"closed loop on {REFERENCE_SCENARIO} ({closed_loop_s:g} s) not stable: {episode.stop_reason}"
                )
    report = ConformanceReport(
        steps,
        tuple(sig1[0]) if sig1 else (),
        bool(episode is not None and episode.stable),
        episode.stop_reason if episode is not None else None,
        rms,
        tuple(" ".join(line.split()) for line in failures),
    )
    if failures and raise_on_failure:
        raise ConformanceError("\n".join(report.failures))
    return report


def check_command(spec: str, sets: list[str]) -> int:
    """``fuzzy-foaic check STRATEGY [--set KEY=VALUE ...]``: one line per failure and status 1, or
    a short OK and 0 (``KEY`` a parameter of the strategy, the value read as TOML)."""
    factory = resolve(spec)
    params: dict[str, Any] = {}
    for text in sets:
        key, eq, value = text.partition("=")
        if not eq or not key.strip():
            raise StrategyError(f"--set {text!r}: expected KEY=VALUE, e.g. kp=2e-5")
        try:
            params[key.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            params[key.strip()] = value.strip()  # a bare word: a string
    report = check_strategy(factory.factory, raise_on_failure=False, **params)
    if report.failures:
        for line in report.failures:
            print(f"FAIL {factory.name}: {line}")
        return 1
    rms = f", rms error {report.closed_loop_rms_error_n:.3g} N" if report.closed_loop_rms_error_n is not None else ""
    signals = ", ".join(report.signal_names) or "none"
    print(f"OK {factory.name}: {report.steps_checked} steps, signals: {signals}; closed loop stable{rms}")
    return 0
