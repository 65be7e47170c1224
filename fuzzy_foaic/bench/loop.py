"""The simulation loop, one piece of code for every scenario, plant and strategy.

Per control period ``k`` (``t = k T``):

1. observe the wrist force along ``n`` (plus seeded sensor noise) and ``f_d(t)``;
2. ``u = strategy.step(f_obs, f_d)``; commanded tip ``x_c = x_r + u`` (on a ``ramp`` approach,
   ``x_r`` less the distance the reference still has to go: ``plant.approach``; on a ``guarded``
   one, the approach alone until the handover, :mod:`fuzzy_foaic.bench.approach`);
3. inner loop: computed torque + PD towards ``x_c`` (torque held for ``T``);
4. physics substeps, the surface stiffness following ``k_e(t)``.

:class:`Episode` is that loop a period at a time (:meth:`Episode.observe`,
then :meth:`Episode.step` with the offset); :func:`run` drives it with a
strategy, and so does anything else that chooses ``u`` (a learned policy).
The run stops early, reported ``stable = false`` with a ``stop_reason`` that
starts with what stopped it (:data:`~fuzzy_foaic.bench.records.STOP_REASONS`): ``diverged`` (non-finite or
reset state), ``torque_limit``, ``force_limit`` (contact force beyond
``plant.force_limit_n``), ``runaway`` (tip farther than ``plant.max_excursion_m``
from the surface) or ``contact_lost`` (no contact force for longer than
``plant.contact_lost_tolerance_s`` in the tracking stage without a break, or for more than
``plant.contact_lost_max_fraction`` of that stage all breaks together).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from ..control.registry import builtin_names, resolve
from ..plants import make_plant
from ..plants.guard import ForceGuard
from ..plants.sensor import ForceSensorPipeline
from ..scenario import Scenario, ScenarioError, with_override
from .approach import Handover, is_guarded
from .construct import (
    PLUGIN_FAULTS,
    RunTimeout,
    SignalError,
    check_runs,
    check_workdir,
    check_workdir_quietly,
    checked_signals,
    construct,
    finite_offset,
    offset_value,
    planned_strategy,
    reraise_if_ours,
    strategy_error,
    wall_clock_limit,
    workdir_of,
)
from .metrics import record_metrics
from .records import TRACE_NAMES, RunResult, RunSpec
from .stops import contact_lost_limit_s, lost_share_limit_s, period_checks, stop_message


class Observation(NamedTuple):
    """What is known at the start of a control period."""

    t: float
    """Time [s]."""
    f_obs: float
    """Normal force the controller sees [N] (wrist sensor, tool gravity and inertia removed, noise)."""
    f_d: float
    """Desired normal force [N]."""
    f_e: float
    """True normal contact force [N] (for metrics and rewards, not for the controller)."""
    x: float
    """Tip position along the normal from the true surface [m] (> 0: penetrating)."""


class Episode:
    """One run of a scenario, a control period at a time; knows nothing of strategies.

    Args:
        scenario: the validated scenario.
        capture_scene: also keep every body's pose and the contact point each
            period (for the recordings); it does not change the run.
    """

    def __init__(self, scenario: Scenario, capture_scene: bool = False) -> None:
        self.scenario = scenario
        self.capture_scene = capture_scene
        self.plant = make_plant(scenario)
        # the sensor stages (bias, quantisation, delay, low-pass, tare; docs/polishing.md); skipped when all off
        self.sensor = ForceSensorPipeline(scenario.sensor, scenario.timing.period_s)
        self._sensor = None if self.sensor.identity else self.sensor
        pp = scenario.plant  # the force guard (fuzzy_foaic.plants.guard), None when off
        self._guard = (
            ForceGuard(
                pp.force_guard_n, pp.force_guard_release_fraction, pp.force_guard_retract_m_s, scenario.timing.period_s
            )
            if pp.force_guard_n > 0.0
            else None
        )
        self.n = scenario.timing.steps + 1
        self._handover = Handover(1) if is_guarded(scenario) else None  # a guarded approach's state
        self._plant_fresh = True
        """The plant is as built (already at rest): the first :meth:`reset` need not reset it again."""
        self.reset()

    def reset(self) -> None:
        """Back to the start: the plant at rest, the noise generator re-seeded, empty traces."""
        sc = self.scenario
        if not self._plant_fresh:
            self.plant.reset()
        self._plant_fresh = False
        self.rng = np.random.default_rng(sc.seed)
        self.sensor.reset(self.plant.rest.observed_force_n)  # the tare's reading at rest, t = 0 (the plant's reset read it)
        if self._guard is not None:
            self._guard.reset()
        if self._handover is not None:
            self._handover.setup(0, sc)
        self._tau = 0.0
        """The force law's time [s]: ``t``, or the time since the handover of a guarded approach."""
        n = self.n
        self._table = np.full((n, len(TRACE_NAMES)), np.nan)
        """One row per period, one column per :data:`TRACE_NAMES` (a row written in one call)."""
        self.traces = {name: self._table[:, i] for i, name in enumerate(TRACE_NAMES)}
        """The traces so far (views of the table's columns; NaN where not reached)."""
        self.signal_names: tuple[str, ...] = ()
        if self.capture_scene:
            nbody = self.plant.model.nbody
            self._body_pos = np.full((n, nbody, 3), np.nan)
            self._body_quat = np.full((n, nbody, 4), np.nan)
            self._contact_pos = np.full((n, 3), np.nan)
            self._contact_normal = np.full((n, 3), np.nan)
        self.k = 0
        self.done = False
        self.stable = True
        self.stop_reason: str | None = None
        self._lost_periods = 0
        """Consecutive periods of the tracking stage without contact force, up to now."""
        self._lost_total = 0
        """Every period of the tracking stage without contact force, up to now."""
        self._limits = (sc.plant.force_limit_n, sc.plant.max_excursion_m, contact_lost_limit_s(sc), lost_share_limit_s(sc))
        """The period checks' limits (:func:`~fuzzy_foaic.bench.stops.period_checks`)."""
        self._obs: Observation | None = None
        self._t0: float | None = None
        self._wall = 0.0
        """Wall time [s] from the first observation to the end (the strategy's time included)."""

    @property
    def x_r(self) -> float:
        """The reference (the estimated surface) along the normal [m]."""
        return self.plant.reference_position

    @property
    def approaching(self) -> bool:
        """A guarded approach before its handover: the offset is ignored (the driver need not step)."""
        return self._handover is not None and bool(self._handover.k_h[0] < 0)

    def observe(self) -> Observation:
        """The observation of the current period (drawn once; repeated calls return it)."""
        if self.done:
            raise RuntimeError("the episode is over: reset() it")
        if self._obs is None:
            if self._t0 is None:
                self._t0 = time.perf_counter()
            sc, plant = self.scenario, self.plant
            t = self.k * sc.timing.period_s
            f_obs = plant.observed_force()
            noise = sc.sensor.noise_std_n
            if noise:
                f_obs += noise * float(self.rng.standard_normal())
            if self._sensor is not None:  # the sensor stages (fuzzy_foaic.plants.sensor)
                f_obs = self._sensor.process(f_obs, t)
            self._tau = t if self._handover is None else self._handover_at(f_obs)
            self._obs = Observation(t, f_obs, sc.desired_force(self._tau), plant.contact_force(),
                                    plant.tip_normal_position())
        return self._obs

    def step(self, u: float, signals: Mapping[str, float] | None = None) -> bool:
        """Finish the current period with offset ``u`` [m]: record it, check for divergence,
        command the inner loop and run the physics to the next period. Returns :attr:`done`.
        ``signals`` that cannot be recorded raise a :class:`SignalError` before anything changes."""
        obs = self.observe()
        u = float(u)
        k, plant = self.k, self.plant
        if signals is not None:  # first: a SignalError leaves the period as it was
            self._record_signals(k, signals)
        if self._handover is None:
            x_c = plant.reference_at(obs.t) + u
        else:
            u = 0.0 if self.approaching else u
            w, k_ = np.zeros(1, dtype=np.intp), np.array([k])
            x_c = float(self._handover.references(w, k_, self.scenario.timing.period_s, np.zeros(1))[0]) + u
        if self._guard is not None:  # the force guard's reflex may override the command
            x_c = self._guard.command(obs.f_obs, x_c, plant.x_c)
        t = obs.t  # the row in TRACE_NAMES order
        self._table[k] = (t, obs.f_e, obs.f_obs, obs.f_d, self.scenario.surface.stiffness(t), obs.x, x_c, u)
        if self.capture_scene:
            data = plant.data
            self._body_pos[k] = data.xpos
            self._body_quat[k] = data.xquat
            if data.ncon:
                contact = data.contact
                self._contact_pos[k] = contact.pos[0]
                self._contact_normal[k] = contact.frame[0, :3]
        self._obs = None
        reason = self._divergence(obs, u)
        if reason is None and k < self.n - 1:
            plant.command(x_c)
            if not plant.command_is_finite():
                reason = f"torque_limit: joint torque beyond MuJoCo's limit (1e10) or non-finite at t = {obs.t:.3f} s"
            else:
                plant.advance()
        if reason is not None:
            self.stable = False
            self.stop_reason = reason
            self.done = True
        elif k == self.n - 1:
            self.done = True
        self.k = k + 1
        if self.done:
            self._wall = time.perf_counter() - self._t0
        return self.done

    def fail(self, reason: str) -> None:
        """End the run now, at the current period (not recorded), as failed: ``stable = false``
        with ``reason`` (``"<kind>: ..."``, :data:`~fuzzy_foaic.bench.records.STOP_REASONS`) as its ``stop_reason``; for what
        drives the episode (:func:`run`: ``strategy_error``)."""
        if self.done:
            raise RuntimeError("the episode is over: reset() it")
        self.stable = False
        self.stop_reason = reason
        self.done = True
        self._obs = None
        self._wall = time.perf_counter() - self._t0 if self._t0 is not None else 0.0

    def _divergence(self, obs: Observation, u: float) -> str | None:
        """Why the run must stop at this period (``"<kind>: ..."``, :data:`~fuzzy_foaic.bench.records.STOP_REASONS`),
        or ``None``: :func:`~fuzzy_foaic.bench.stops.period_checks` on this one world."""
        sc = self.scenario
        reset = self.plant.diverged()
        tracking = self._tau >= sc.timing.contact_stage_s and not self.approaching
        stop, self._lost_periods, self._lost_total = period_checks(
            obs.f_e, u, obs.x, reset, tracking, self._lost_periods, self._lost_total, sc.timing.period_s, *self._limits
        )
        if not stop:
            return None
        return stop_message(sc, obs.t, obs.f_e, u, obs.x, reset, self._lost_periods, self._lost_total)

    def _handover_at(self, f_obs: float) -> float:
        """Hand a guarded approach over when ``f_obs`` exceeds its threshold; the force law's time [s]."""
        w, k = np.zeros(1, dtype=np.intp), np.array([self.k])
        self._handover.update(w, k, np.array([f_obs]))
        return float(self._handover.tau(w, k, self.scenario.timing.period_s)[0])

    def _record_signals(self, k: int, signals: Mapping[str, float]) -> None:
        """Row ``k`` of the strategy's signals (:func:`~fuzzy_foaic.bench.construct.checked_signals`:
        a :class:`SignalError` before anything is written)."""
        traces = self.traces
        for name, value in checked_signals(signals):
            arr = traces.get(name)
            if arr is None:
                arr = traces[name] = np.full(self.n, np.nan)
                self.signal_names = (*self.signal_names, name)
            arr[k] = value

    def result(self, spec: RunSpec, strategy_name: str = "", parameters: dict | None = None) -> RunResult:
        """The run's traces (up to the last period reached), metrics and scene."""
        reached = self.k
        traces = {name: np.ascontiguousarray(arr[:reached]) for name, arr in self.traces.items()}
        k_h = None if self._handover is None else int(self._handover.k_h[0])
        metrics, stage = record_metrics(traces, self.scenario.timing, self.stable, self._wall, self._guard, k_h)
        metrics.update(self.plant.path_metrics(traces["t"], stage))
        scene = None
        if self.capture_scene:
            scene = {
                "body_pos": self._body_pos[:reached],
                "body_quat": self._body_quat[:reached],
                "contact_pos": self._contact_pos[:reached],
                "contact_normal": _inward(self._contact_normal[:reached], self.plant.normal),
                "normal": self.plant.normal.copy(),
            }
        return RunResult(
            spec,
            traces,
            metrics,
            self.plant.warnings(),
            scene,
            self.stop_reason,
            strategy_name or spec.strategy,
            parameters or {},
            self.signal_names,
        )


def _inward(normals: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``normals`` (n, 3) flipped where they point away from ``reference`` (MuJoCo's contact frame
    points from its first geom to its second, whichever the surface is)."""
    sign = np.where(normals @ reference < 0.0, -1.0, 1.0)
    return normals * sign[:, None]


def run(spec: RunSpec, capture_scene: bool = False) -> RunResult:
    """Simulate one run; deterministic for a given scenario (and its seed).

    ``capture_scene`` also keeps every body's pose and the contact point each
    period (for the Rerun recordings); it does not change the run.

    A strategy that raises an :class:`Exception` or ``SystemExit`` (in its constructor, ``reset()``,
    ``step()`` or ``signals()``), gives something other than a number, or changes the working
    directory (changed back at once) makes a failed run (``stable = false``, ``stop_reason``
    ``"strategy_error: ..."``, the traces up to the period before); a ``KeyboardInterrupt`` (the
    user's SIGINT / SIGTERM) goes on. A bad name or table (what
    :func:`strategy_kwargs` or :func:`check_runs` refuses) is raised, as before any run.
    """
    check_runs([spec])
    with wall_clock_limit(spec.timeout_s) as armed:
        result = _run(spec, capture_scene, armed)
    return result


def _run(spec: RunSpec, capture_scene: bool, armed: list[bool]) -> RunResult:
    name, factory, kwargs, params = planned_strategy(spec)
    when = "in the constructor, before t = 0"
    home = workdir_of(name)  # a plug-in's run keeps the working directory (check_workdir)
    try:
        built = construct(name, factory, kwargs, params, spec.scenario.timing.period_s)
        strategy = built.strategy
        when = "in reset(), before t = 0"
        strategy.reset()
        check_workdir(home)
        signals = getattr(strategy, "signals", None)
        signals = signals if callable(signals) else None
        step = strategy.step
    except ScenarioError:
        raise  # the table's keys (a factory without Params): the user's input
    except PLUGIN_FAULTS as exc:  # sys.exit() too: the run's fault, not the command's end
        check_workdir_quietly(home)
        reraise_if_ours(exc, name)
        episode = Episode(spec.scenario, capture_scene)
        episode.fail(strategy_error(exc, when))
        used = dataclasses.asdict(params) if params is not None else dict(kwargs)
        armed[0] = False
        return episode.result(spec, name, used)
    episode = Episode(spec.scenario, capture_scene)
    try:
        _periods(episode, step, signals, name, home)
    except RunTimeout as exc:  # the alarm came outside the strategy's calls (in the physics)
        if not episode.done:
            episode.fail(strategy_error(exc, f"at t = {episode.k * spec.scenario.timing.period_s:.3f} s"))
    armed[0] = False
    return episode.result(spec, built.name, built.parameters)


def _periods(episode: Episode, step, signals, name: str, home: str | None) -> None:
    """The episode's periods: observe, step the strategy, advance (a strategy's fault ends it)."""
    s = None
    while not episode.done:
        obs = episode.observe()
        if episode.approaching:  # a guarded approach: the strategy waits for the handover
            episode.step(0.0)
            continue
        try:
            u = step(obs.f_obs, obs.f_d)
            if type(u) is not float:
                u = offset_value(u)
            if not math.isfinite(u):
                u = finite_offset(u, obs.f_obs, obs.f_d)
            if signals is not None:
                s = signals()
            if home is not None:
                check_workdir(home)
        except PLUGIN_FAULTS as exc:
            check_workdir_quietly(home)
            reraise_if_ours(exc, name)
            episode.fail(strategy_error(exc, f"at t = {obs.t:.3f} s"))
            break
        try:
            episode.step(u, s)  # checks the signals before anything else
        except SignalError as exc:
            episode.fail(strategy_error(exc, f"at t = {obs.t:.3f} s"))
            break


def expand_runs(scenario: Scenario, strategies: list[str] | None = None) -> list[RunSpec]:
    """The runs of a scenario: every (selected) strategy, or its sweep.

    ``strategies`` are names or ``module:attr`` specs; without them, the six built-ins.
    """
    if scenario.sweep is None:
        specs = strategies or builtin_names()
        return [RunSpec(resolve(s).name, s, scenario) for s in specs]
    sw = scenario.sweep
    runs = [RunSpec(resolve(n).name, n, scenario) for n in sw.include if not strategies or n in strategies]
    if not strategies or sw.strategy in strategies:
        key = sw.parameter.rsplit(".", 1)[-1]
        for value in sw.values:
            variant = with_override(scenario, sw.parameter, value, record=False)
            label = f"{resolve(sw.strategy).name}[{key}={value:g}]"
            runs.append(RunSpec(label, sw.strategy, variant, ((sw.parameter, value),)))
    return runs
