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
6. several instances side by side, as the batched engine steps them (built and reset one after
   the other, then stepped in turn each period, each with other parameters and other inputs),
   give what each gives alone, bit for bit: a law whose state lives outside its instance (a
   class attribute, a module variable) is shared between the worlds of a batch;
7. when the factory offers ``batch(period_s, parameters)`` (the batched form,
   ``docs/batch.md``), it gives those instances' numbers: ``step()`` returns ``n`` floats, shape
   ``(n,)``, equal to the scalar form's within :data:`BATCH_RTOL`, and ``signals()`` the scalar
   form's names, ``n`` values each;
8. a closed-loop run on the reference plant (the 1-DOF scenario ``onedof-constant``,
   ``closed_loop_s`` long) is stable: it reaches its end with no stop (a wrong-sign law loses
   contact, a runaway gain hits a limit).

Every failure is one line of :attr:`ConformanceReport.failures`; by default they are raised
together as one :class:`ConformanceError` (``raise_on_failure=False`` returns the report).
"""

from __future__ import annotations

import copy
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
from .bench.loop import Episode
from .bench.records import TRACE_NAMES
from .control.interface import StrategyFactory
from .control.params import build_params, search_space
from .control.registry import StrategyError, resolve
from .scenario import load_scenario

PERIOD_S = 0.004
"""The control period of the checks [s] (the paper's)."""

REFERENCE_SCENARIO = "onedof-constant"
"""The reference plant of the closed-loop check (a shipped scenario's name)."""

SIDE_BY_SIDE = 3
"""Instances stepped side by side (the first with the given parameters, the others with other
values inside each tunable parameter's ``search`` range, and each with inputs of its own)."""

BATCH_RTOL = 1e-9
"""How far the batched form's offsets may be from the scalar form's, relative to the largest
offset of the instance (the same IEEE operations in the same order give 0; ``numpy`` and ``math``
functions may differ in the last bits)."""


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
    side_by_side: int = 0
    """How many instances were checked side by side against each alone (0: not reached)."""
    batch_checked: bool = False
    """Whether the factory's ``batch()`` was checked against the scalar form."""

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


def bench_kwargs(factory: StrategyFactory, params: dict) -> dict:
    """The keyword arguments the bench passes to ``factory`` (and to its ``batch()``): ``params``
    validated through ``Params`` if declared, every field given."""
    params_cls = getattr(factory, "Params", None)
    if params_cls is None:
        return dict(params)
    validated = build_params(params_cls, params, "params")
    return {f.name: getattr(validated, f.name) for f in dataclasses.fields(validated) if f.init}


def build(factory: StrategyFactory, period_s: float = PERIOD_S, **params: Any):
    """Build the strategy as the bench does: ``params`` validated through ``Params`` if declared."""
    return factory(period_s, **bench_kwargs(factory, params))


def _short(value: Any) -> str:
    return " ".join(repr(value).split())[:60]


def _scalar(where: str, value: Any, k: int) -> float:
    """``value`` as a finite float, else :class:`_Failed` naming ``where`` (``step()``, ``signals()[...]``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise _Failed(f"{where} gave {type(value).__name__} {_short(value)} at step {k}; expected a finite real scalar")
    if not math.isfinite(float(value)):
        raise _Failed(f"{where} gave {value!r} at step {k}; expected a finite value")
    return float(value)


def _offset(u: Any, when: str) -> float:
    """``step()``'s return value as the offset [m] (a Python or NumPy int or float, as the bench
    takes it), else :class:`_Failed` saying what it returned and what is expected."""
    if isinstance(u, np.ndarray):
        raise _Failed(
            f"step() returned an array ({u.dtype} of shape {u.shape}: {_short(u)}) {when}; expected one float, "
            "the offset u [m] (a batched form of many worlds is the factory's batch(), docs/batch.md)"
        )
    if isinstance(u, (bool, np.bool_)) or not isinstance(u, (float, int, np.floating, np.integer)):
        raise _Failed(f"step() returned {type(u).__name__} {_short(u)} {when}; expected a float [m]")
    return float(u)


def _run_open_loop(strategy, f_e: np.ndarray, f_d: np.ndarray) -> tuple[list[float], list[dict]]:
    strategy.reset()
    us, sigs = [], []
    has_signals = callable(getattr(strategy, "signals", None))
    for k, (fe, fd) in enumerate(zip(f_e.tolist(), f_d.tolist())):
        u = _offset(strategy.step(fe, fd), f"at step {k}")
        if not math.isfinite(u):
            raise _Failed(f"step() returned {u!r} at step {k} for f_e = {fe:.3g} N, f_d = {fd:.3g} N")
        us.append(u)
        if has_signals:
            sigs.append(_signals_row(strategy.signals(), k, sigs[0] if sigs else None))
    return us, sigs


def _signals_row(sig: Any, k: int, first: dict | None) -> dict:
    """One step's ``signals()``, checked (names, finite real scalars, the first step's names)."""
    if not isinstance(sig, Mapping):
        raise _Failed(f"signals() returned {type(sig).__name__} {_short(sig)}; expected a mapping of names to numbers")
    row = {}
    for name, value in sig.items():
        if not isinstance(name, str) or not name or name in (*TRACE_NAMES, "force_error"):
            raise _Failed(f"signals(): name {name!r} is empty, not a string, or a loop trace name")
        row[name] = _scalar(f"signals()[{name!r}]", value, k)
    if first is not None and set(row) != set(first):
        raise _Failed(f"signals() changed its names at step {k}: {sorted(row)} vs {sorted(first)}")
    return row


def _variants(factory: Any, params: dict, n: int) -> list[dict]:
    """``n`` parameter sets: ``params``, then ``params`` with each tunable parameter (a ``search``
    range of ``Params``) at the point ``j / n`` of its range, a set that does not validate
    replaced by ``params``."""
    params_cls = getattr(factory, "Params", None)
    out = [dict(params)]
    space = {}
    if params_cls is not None and dataclasses.is_dataclass(params_cls):
        groups = getattr(factory, "groups", None)
        space = search_space(params_cls, tuple(groups) if groups is not None else None)
    for j in range(1, n):
        frac = j / n
        variant = copy.deepcopy(params)
        for key, (lo, hi, scale, kind) in space.items():
            value = lo * (hi / lo) ** frac if scale == "log" else lo + (hi - lo) * frac
            *path, last = key.split(".")
            table = variant
            for part in path:
                table = table.setdefault(part, {})
                if not isinstance(table, dict):
                    break
            else:
                table[last] = round(value) if kind is int else value
        try:
            bench_kwargs(factory, variant)
        except Exception:
            variant = dict(params)
        out.append(variant)
    return out


def _describe(params: dict) -> str:
    text = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v!r}"
                     for k, v in params.items() if not isinstance(v, Mapping))
    return f" ({text})" if text else ""


def _side_by_side(factory: Any, variants: list[dict], steps: int) -> list[tuple[list[float], list[dict]]]:
    """Each variant alone, then all side by side as a batch steps them; :class:`_Failed` where an
    instance gives other numbers beside the others than alone. Returns the runs alone."""
    inputs = [_inputs(steps, 12345 + j) for j in range(len(variants))]
    alone = [_run_open_loop(build(factory, PERIOD_S, **p), *io) for p, io in zip(variants, inputs)]
    instances = []
    for p in variants:  # built and reset one after the other, as the engine builds its worlds
        instances.append(build(factory, PERIOD_S, **p))
        instances[-1].reset()
    n = len(instances)
    for k in range(steps):
        for j, s in enumerate(instances):
            u = _offset(s.step(float(inputs[j][0][k]), float(inputs[j][1][k])), f"at step {k}")
            row = dict(s.signals()) if callable(getattr(s, "signals", None)) else None
            ref, ref_sig = alone[j][0][k], (alone[j][1][k] if alone[j][1] else None)
            if u != ref or (row is not None and ref_sig is not None and row != ref_sig):
                what = f"u = {u!r} instead of {ref!r}" if u != ref else "other signals() than"
                raise _Failed(
                    f"side by side: instance {j + 1} of {n}{_describe(variants[j])} gave {what} alone at step {k}, "
                    "stepped in turn with others of other parameters and inputs: the instances share state "
                    "(a class attribute or a module variable?); keep the state on the instance (self.x, set in reset())"
                )
    return alone


def _batch_form(factory: Any, variants: list[dict], alone: list, steps: int) -> bool:
    """The factory's ``batch(period_s, parameters)`` against the scalar instances ``alone``."""
    n = len(variants)
    inputs = [_inputs(steps, 12345 + j) for j in range(n)]
    f_e, f_d = np.array([i[0] for i in inputs]), np.array([i[1] for i in inputs])
    where = f"batch(period_s, parameters) of {n} instances"
    try:
        batch = factory.batch(PERIOD_S, [bench_kwargs(factory, p) for p in variants])
        batch.reset()
    except Exception as exc:
        raise _Failed(f"{where}: batch() or reset() raised {type(exc).__name__}: {exc}") from None
    signals = getattr(batch, "signals", None)
    u_scale = [max(map(abs, us)) or 1.0 for us, _ in alone]  # the offsets' size of each instance [m]
    names = list(alone[0][1][0]) if alone[0][1] else []
    s_scale = {m: max(abs(row[m]) for _, sigs in alone for row in sigs) or 1.0 for m in names}
    for k in range(steps):
        try:
            out = batch.step(f_e[:, k].copy(), f_d[:, k].copy())
            sig = signals() if callable(signals) else None
        except Exception as exc:
            raise _Failed(f"{where}: step() raised {type(exc).__name__}: {exc} at step {k}") from None
        u = np.asarray(out)
        if u.shape != (n,) or u.dtype.kind != "f":
            raise _Failed(
                f"{where}: step() returned {type(out).__name__} {u.dtype} of shape {u.shape} at step {k}; "
                f"expected a float array of shape ({n},), one offset u [m] per instance"
            )
        for j in range(n):
            ref = alone[j][0][k]
            if not abs(float(u[j]) - ref) <= BATCH_RTOL * u_scale[j]:
                raise _Failed(
                    f"{where}: instance {j + 1}{_describe(variants[j])} gave u = {float(u[j])!r} at step {k}, its "
                    f"scalar form {ref!r}; the batched form must give the scalar form's numbers"
                )
        _batch_signals(where, sig, alone, k, s_scale)
    return True


def _batch_signals(where: str, sig: Any, alone: list, k: int, scale: dict[str, float]) -> None:
    """Step ``k`` of the batched form's ``signals()`` against the scalar form's (``scale``: the
    largest size of each signal over the runs alone)."""
    n = len(alone)
    got = {} if sig is None else sig
    if not isinstance(got, Mapping) or set(got) != set(scale):
        shown = sorted(got) if isinstance(got, Mapping) else type(got).__name__
        raise _Failed(f"{where}: signals() gave {shown} at step {k}; the scalar form's are {sorted(scale)}")
    for name, value in got.items():
        v = np.asarray(value)
        if v.shape != (n,) or v.dtype.kind not in "fiub":
            raise _Failed(f"{where}: signals()[{name!r}] is {v.dtype} of shape {v.shape}; expected ({n},) numbers")
        ref = np.array([alone[j][1][k][name] for j in range(n)])
        if not np.all(np.abs(v - ref) <= BATCH_RTOL * scale[name]):
            raise _Failed(f"{where}: signals()[{name!r}] = {_short(v)} at step {k}, the scalar form's {_short(ref)}")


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
            out = strategy.step(obs.f_obs, obs.f_d)
        except Exception as exc:
            raise _Failed(f"closed loop: step() raised {type(exc).__name__}: {exc} at t = {obs.t:.3f} s") from None
        u = _offset(out, f"in the closed loop at t = {obs.t:.3f} s")
        if not math.isfinite(u):
            episode.fail(f"strategy_error: step() returned {u!r} at t = {obs.t:.3f} s")
            break
        episode.step(u)
    tracking = episode.traces["t"][: episode.k] >= scenario.timing.contact_stage_s
    err = (episode.traces["f_e"] - episode.traces["f_d"])[: episode.k][tracking]
    rms = float(np.sqrt(np.mean(err * err))) if err.size and np.all(np.isfinite(err)) else None
    return episode, rms


def _built(factory: Any, params: dict, failures: list[str]):
    """The strategy built with ``params``, or ``None`` with the reason appended to ``failures``."""
    why = period_first(factory)
    if why is not None:
        failures.append(why)
        return None
    try:
        strategy = build(factory, PERIOD_S, **params)
    except Exception as exc:
        failures.append(f"{factory!r}(period_s, **params) raised {type(exc).__name__}: {exc}")
        return None
    missing = [m for m in ("reset", "step") if not callable(getattr(strategy, m, None))]
    if missing:
        failures.append(f"{factory!r} built {strategy!r}, which has no {' and no '.join(m + '()' for m in missing)}")
        return None
    return strategy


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
    side, batched = 0, False

    def check(fn, *args):
        try:
            return fn(*args)
        except _Failed as exc:
            failures.append(str(exc))
        except Exception as exc:  # the strategy's own exception: one line naming where
            where = "closed loop" if fn is _closed_loop else "open loop"
            failures.append(f"{where}: the strategy raised {type(exc).__name__}: {exc}")
        return None

    strategy = _built(factory, params, failures)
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
            else:
                variants = _variants(factory, params, SIDE_BY_SIDE)
                alone = check(_side_by_side, factory, variants, steps)
                side = len(variants) if alone is not None else 0
                if alone is not None and callable(getattr(factory, "batch", None)):
                    batched = check(_batch_form, factory, variants, alone, steps) is not None
        if not any(line.startswith("step() returned") for line in failures):  # else the same line again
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
        side,
        batched,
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
    batch = " and its batch()" if report.batch_checked else ""
    print(f"OK {factory.name}: {report.steps_checked} steps, {report.side_by_side} instances side by side{batch}, "
          f"signals: {signals}; closed loop stable{rms}")
    return 0
