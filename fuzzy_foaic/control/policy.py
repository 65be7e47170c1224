"""Learned controllers as strategies: an observation any strategy can compute, and :class:`PolicyStrategy`.

A strategy sees only ``(f_e, f_d)`` each period (see
:mod:`fuzzy_foaic.control.interface`), so the observation of a policy is built
from those and from the strategy's own history, identically in the Gymnasium
environment (:mod:`fuzzy_foaic.gym`) and inside :class:`PolicyStrategy`: a
policy trained in the environment runs bit for bit the same in the bench, the
studies and the recordings.

Observation (one ``float64`` vector per period ``k``, ``t = k T``), each
component clipped to the bounds of :class:`ObservationBounds`:

====  ========================  =======  ==================================================
 i    name                      unit     meaning
====  ========================  =======  ==================================================
 0    ``f_obs``                 N        observed normal force (the wrist sensor, noise included)
 1    ``f_d``                   N        desired normal force
 2    ``f_d_rate``              N/s      ``(f_d,k - f_d,k-1) / T`` (0 at ``k = 0``)
 3    ``u``                     m        offset of the last period ``u_k-1`` (0 at ``k = 0``):
                                         the commanded tip position along the normal relative
                                         to the estimated surface, ``x_c - x_r``; the inner loop
                                         tracks it, so it stands for the tip position
 4    ``u_rate``                m/s      ``(u_k-1 - u_k-2) / T``: the commanded tip velocity
 5    ``contact``               1        1 when ``f_obs > contact_threshold_n``, else 0
 6    ``tracking``              1        0 in the contact stage ``t < t_c``, 1 after
 7    ``time_in_stage``         s        ``t`` in the contact stage, ``t - t_c`` after
====  ========================  =======  ==================================================

Bounds: ``f_obs``, ``f_d`` in ``[-force_n, force_n]``; ``f_d_rate`` in
``[-force_rate_n_per_s, force_rate_n_per_s]``; ``u`` in ``[-offset_m, offset_m]``;
``u_rate`` in ``[-velocity_m_s, velocity_m_s]``; the flags in ``[0, 1]``;
``time_in_stage`` in ``[0, time_s]`` (defaults below). A non-finite input is
given as 0 (the run stops on it anyway).

Action modes (:data:`ACTION_MODES`), bounds from :class:`ActionBounds`:

* ``offset``: the action is ``u`` [m] itself, shape ``(1,)``, in ``[-offset_m, offset_m]``.
* ``residual``: ``u = u_base + a``, ``a`` [m] in ``[-residual_m, residual_m]``, shape
  ``(1,)``; ``u_base`` is the base strategy's offset for the same ``(f_e, f_d)``.
* ``gains`` (variable impedance): ``a`` in ``[-1, 1]^2``, shape ``(2,)``; the base
  admittance takes ``m_d = m_d0 s^a0`` and ``b_d = b_d0 s^a1`` with ``s = gain_scale_max``
  (``a = 0``: the base law exactly) before its step, through
  :meth:`~fuzzy_foaic.control.admittance.Admittance.set_gains`. The base's adaptive
  term keeps its nominal ``B`` (the force ``B rho`` and the rate ``k_p / B`` of eq. 10),
  and its update-rate bound (eq. 38) is that of the nominal gains: with varying gains
  the paper's stability argument no longer applies.

An action outside its bounds is clipped to them.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .builtin_laws import GROUP_NAMES, AdaptiveParams, FractionalParams, ImpedanceParams, PIDParams
from .fuzzy import FuzzyParams
from .interface import signals_of
from .params import Validated, param
from .registry import StrategyError, resolve

ACTION_MODES = ("offset", "residual", "gains")

OBSERVATION_NAMES = ("f_obs", "f_d", "f_d_rate", "u", "u_rate", "contact", "tracking", "time_in_stage")
"""The components of the observation, in order (units in the module docstring)."""

OBSERVATION_UNITS = ("N", "N", "N/s", "m", "m/s", "1", "1", "s")


@dataclass(frozen=True)
class ObservationBounds(Validated):
    """Finite bounds of the observation (each component is clipped to them) and the contact threshold."""

    force_n: float = param(1000.0, unit="N", low=0.0, high=1e7, doc="bound of |f_obs| and |f_d|")
    force_rate_n_per_s: float = param(1e4, unit="N/s", low=0.0, high=1e9, doc="bound of |f_d_rate|")
    offset_m: float = param(0.5, unit="m", low=0.0, high=100.0, doc="bound of |u|")
    velocity_m_s: float = param(10.0, unit="m/s", low=0.0, high=1e4, doc="bound of |u_rate|")
    time_s: float = param(3600.0, unit="s", low=0.0, high=1e6, doc="bound of time_in_stage")
    contact_threshold_n: float = param(
        0.5, unit="N", low=0.0, high=1e4, low_open=False, doc="contact = 1 when f_obs exceeds it"
    )

    def low(self) -> np.ndarray:
        f, r, o, v = self.force_n, self.force_rate_n_per_s, self.offset_m, self.velocity_m_s
        return np.array([-f, -f, -r, -o, -v, 0.0, 0.0, 0.0])

    def high(self) -> np.ndarray:
        f, r, o, v = self.force_n, self.force_rate_n_per_s, self.offset_m, self.velocity_m_s
        return np.array([f, f, r, o, v, 1.0, 1.0, self.time_s])


@dataclass(frozen=True)
class ActionBounds(Validated):
    """Bounds of the actions of each mode."""

    offset_m: float = param(0.05, unit="m", low=0.0, high=1.0, high_open=False, doc="offset mode: |u| bound")
    residual_m: float = param(0.005, unit="m", low=0.0, high=1.0, high_open=False, doc="residual mode: |a| bound")
    gain_scale_max: float = param(4.0, low=1.0, high=1e3, doc="gains mode: m_d, b_d scaled within [1/s, s]")


def action_space_bounds(mode: str, bounds: ActionBounds) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the action of ``mode``."""
    if mode == "offset":
        b = bounds.offset_m
        return np.array([-b]), np.array([b])
    if mode == "residual":
        b = bounds.residual_m
        return np.array([-b]), np.array([b])
    if mode == "gains":
        return -np.ones(2), np.ones(2)
    raise StrategyError(f"mode = {mode!r} is not allowed: choose one of {', '.join(ACTION_MODES)}")


class ObservationBuilder:
    """The observation of the module docstring, from ``(f_obs, f_d)`` and the offsets chosen.

    Per period: :meth:`observe` with the forces, then :meth:`record` with the offset chosen.

    Args:
        period_s: the control period ``T`` [s].
        contact_stage_s: the end of the contact stage ``t_c`` [s].
        bounds: the clipping bounds.
    """

    def __init__(self, period_s: float, contact_stage_s: float, bounds: ObservationBounds | None = None) -> None:
        if not (isinstance(period_s, (int, float)) and 0.0 < period_s < 1.0):
            raise StrategyError(f"period_s = {period_s!r} is out of range: allowed (0, 1) s")
        if not (isinstance(contact_stage_s, (int, float)) and 0.0 <= contact_stage_s < math.inf):
            raise StrategyError(f"contact_stage_s = {contact_stage_s!r} is out of range: allowed [0, inf) s")
        self.period_s = float(period_s)
        self.contact_stage_s = float(contact_stage_s)
        self.bounds = bounds or ObservationBounds()
        self.low = self.bounds.low()
        self.high = self.bounds.high()
        self.reset()

    def reset(self) -> None:
        self.k = 0
        self._f_d = 0.0
        self._f_d_prev: float | None = None
        self._u1 = 0.0
        self._u2 = 0.0

    def observe(self, f_obs: float, f_d: float) -> np.ndarray:
        """The observation of the current period (a new array)."""
        t = self.k * self.period_s
        f_obs, f_d = float(f_obs), float(f_d)
        rate = 0.0 if self._f_d_prev is None else (f_d - self._f_d_prev) / self.period_s
        tracking = t >= self.contact_stage_s
        b = self.bounds
        raw = np.array([
            f_obs,
            f_d,
            rate,
            self._u1,
            (self._u1 - self._u2) / self.period_s,
            1.0 if f_obs > b.contact_threshold_n else 0.0,
            1.0 if tracking else 0.0,
            t - self.contact_stage_s if tracking else t,
        ])  # fmt: skip
        self._f_d = f_d
        np.nan_to_num(raw, copy=False, nan=0.0, posinf=math.inf, neginf=-math.inf)
        return np.clip(raw, self.low, self.high)

    def record(self, u: float) -> None:
        """The offset ``u`` [m] chosen for the current period; moves to the next one."""
        self._u2 = self._u1
        self._u1 = float(u)
        self._f_d_prev = self._f_d
        self.k += 1


@dataclass(frozen=True)
class PolicyParams(Validated):
    """What a scenario gives a :class:`PolicyStrategy` built in the bench (``[strategy.<name>]``).

    ``contact_stage_s`` must equal the scenario's ``timing.contact_stage_s`` (the
    observation's stage flag and time in stage use it). The groups are the
    base strategy's parameters when the base is named (the shared
    ``[strategy.impedance]``, ... tables, as for the built-ins).
    """

    contact_stage_s: float = param(
        1.0,
        unit="s",
        low=0.0,
        high=3600.0,
        low_open=False,
        doc="t_c of the observation: the scenario's timing.contact_stage_s",
    )
    impedance: ImpedanceParams = field(default_factory=ImpedanceParams)
    fractional: FractionalParams = field(default_factory=FractionalParams)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    fuzzy: FuzzyParams = field(default_factory=FuzzyParams)
    pre_pid: PIDParams = field(default_factory=PIDParams)


@dataclass(frozen=True)
class PolicyRecord:
    """The parameters a :class:`PolicyStrategy` ran with (written to the run records)."""

    mode: str
    base: str
    contact_stage_s: float
    action_bounds: ActionBounds
    observation_bounds: ObservationBounds
    base_parameters: dict


def _is_instance(obj: Any) -> bool:
    return not isinstance(obj, type) and callable(getattr(obj, "step", None)) and callable(getattr(obj, "reset", None))


class PolicyStrategy:
    """A callable policy (observation -> action) as a strategy, and as a factory of it.

    ``PolicyStrategy(policy, mode="residual", base="fuzzy-fo-aic")`` is a strategy
    at ``period_s`` (``reset()``, ``step(f_e, f_d)``); calling it like a factory,
    ``strategy(period_s, **params)``, makes a fresh one at that period, so that it
    runs in the bench, the studies and the recordings like any strategy: put it in
    a module and name it ``--strategy my_module:my_policy`` (or
    :func:`~fuzzy_foaic.control.registry.register` it).

    Args:
        policy: ``policy(observation) -> action`` (the observation and actions of the
            module docstring); ``None`` when the actions come from elsewhere
            (:meth:`observe` then :meth:`act`, as the Gymnasium environment does).
            A policy with a ``reset()`` method is reset with the strategy.
        mode: ``offset``, ``residual`` or ``gains``.
        base: the base strategy of ``residual`` and ``gains``: a name or
            ``module:attr`` (built at ``period_s`` with the parameter groups its
            ``Params`` declares: the scenario's in the bench, defaults otherwise),
            a factory, or a strategy object (used as it is; copied by the factory
            call). ``gains`` needs an admittance with ``set_gains`` (the six built-ins).
        period_s: the control period ``T`` [s].
        contact_stage_s: ``t_c`` [s] of the observation (the scenario's ``timing.contact_stage_s``).
        action_bounds, observation_bounds: the bounds of the module docstring.
        name: the name in tables and of its ``[strategy.<name>]`` table.
        groups: parameter groups (``impedance=ImpedanceParams(...)``, ...) for a named base.
    """

    Params = PolicyParams
    title = "policy"

    def __init__(
        self,
        policy: Callable[[np.ndarray], Any] | None,
        mode: str = "offset",
        base: Any = None,
        *,
        period_s: float = 0.004,
        contact_stage_s: float = 1.0,
        action_bounds: ActionBounds | None = None,
        observation_bounds: ObservationBounds | None = None,
        name: str = "policy",
        **groups: Any,
    ) -> None:
        if mode not in ACTION_MODES:
            raise StrategyError(f"mode = {mode!r} is not allowed: choose one of {', '.join(ACTION_MODES)}")
        if policy is not None and not callable(policy):
            raise StrategyError(f"policy = {policy!r} is not callable (expected observation -> action)")
        unknown = sorted(set(groups) - set(GROUP_NAMES))
        if unknown:
            raise StrategyError(f"PolicyStrategy: unknown parameter {unknown[0]!r}; allowed: contact_stage_s, "
                                f"{', '.join(GROUP_NAMES)}")  # fmt: skip
        if mode != "offset" and base is None:
            raise StrategyError(f"mode = {mode!r} needs a base strategy (base = 'fuzzy-fo-aic', ...)")
        self.policy = policy
        self.mode = mode
        self.name = name
        self.period_s = float(period_s)
        self.action_bounds = action_bounds or ActionBounds()
        self.observation_bounds = observation_bounds or ObservationBounds()
        self._base_spec = base
        self._groups = groups
        self.builder = ObservationBuilder(period_s, contact_stage_s, self.observation_bounds)
        self.action_low, self.action_high = action_space_bounds(mode, self.action_bounds)
        self.base, base_name, base_parameters = self._build_base(base, groups) if mode != "offset" else (None, "", {})
        self._nominal: tuple[float, float] | None = None
        if mode == "gains":
            adm = getattr(self.base, "admittance", None)
            try:
                self._nominal = tuple(adm.gains)  # type: ignore[union-attr]
            except (AttributeError, NotImplementedError):
                raise StrategyError(
                    f"mode = 'gains': the base {base_name!r} has no admittance with set_gains (use a built-in law)"
                ) from None
            self._log_scale = math.log(self.action_bounds.gain_scale_max)
        self.params = PolicyRecord(mode, base_name, self.builder.contact_stage_s, self.action_bounds,
                                   self.observation_bounds, base_parameters)  # fmt: skip
        self.reset()

    # ----------------------------------------------------------------- factory

    def __call__(self, period_s: float, contact_stage_s: float | None = None, **groups: Any) -> PolicyStrategy:
        """A fresh strategy at ``period_s`` with the scenario's ``contact_stage_s`` and groups (the factory protocol)."""
        base = copy.deepcopy(self._base_spec) if _is_instance(self._base_spec) else self._base_spec
        return PolicyStrategy(
            self.policy,
            self.mode,
            base,
            period_s=period_s,
            contact_stage_s=self.builder.contact_stage_s if contact_stage_s is None else contact_stage_s,
            action_bounds=self.action_bounds,
            observation_bounds=self.observation_bounds,
            name=self.name,
            **{**self._groups, **groups},
        )

    def _build_base(self, base: Any, groups: dict) -> tuple[Any, str, dict]:
        if _is_instance(base):
            own = getattr(base, "period_s", self.period_s)
            if own != self.period_s:
                raise StrategyError(f"base strategy period_s = {own!r} differs from the policy's {self.period_s!r}")
            used = getattr(base, "params", None)
            parameters = dataclasses.asdict(used) if dataclasses.is_dataclass(used) else {}
            return base, getattr(base, "name", "") or type(base).__name__, parameters
        if isinstance(base, str):
            resolved = resolve(base)
            name, factory = resolved.name, resolved.factory
        elif callable(base):
            factory = base
            name = getattr(base, "name", "") or getattr(base, "__name__", "base")
        else:
            raise StrategyError(f"base = {base!r}: expected a strategy name, a factory or a strategy")
        params_cls = getattr(factory, "Params", None)
        kwargs: dict[str, Any] = {}
        if params_cls is not None and dataclasses.is_dataclass(params_cls):
            wanted = {f.name for f in dataclasses.fields(params_cls)}
            kwargs = {g: v for g, v in groups.items() if g in wanted}
        strategy = factory(self.period_s, **kwargs)
        if not _is_instance(strategy):
            raise StrategyError(f"base {name!r}: {factory!r} made {strategy!r}, which has no step() and reset()")
        used = getattr(strategy, "params", None)
        parameters = dataclasses.asdict(used) if dataclasses.is_dataclass(used) else dict(kwargs)
        return strategy, name, parameters

    # ----------------------------------------------------------------- strategy

    def reset(self) -> None:
        """Back to rest: the observation history, the base strategy and the policy (if it has ``reset``)."""
        self.builder.reset()
        if self.base is not None:
            if self._nominal is not None:
                self.base.admittance.set_gains(*self._nominal)
            self.base.reset()
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset()
        self._f_e = 0.0
        self._f_d = 0.0
        self._signals: dict[str, float] = {}

    def observe(self, f_e: float, f_d: float) -> np.ndarray:
        """The observation for the forces of the current period [N] (a new array)."""
        self._f_e, self._f_d = f_e, f_d
        return self.builder.observe(f_e, f_d)

    def act(self, action: Any) -> float:
        """The offset ``u`` [m] for ``action`` in the current period (after :meth:`observe`)."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != self.action_low.shape:
            raise StrategyError(
                f"policy action of shape {np.shape(action)}: mode {self.mode!r} expects {self.action_low.shape[0]} value(s)"
            )
        a = np.clip(a, self.action_low, self.action_high)
        if self.mode == "offset":
            u = float(a[0])
            self._signals = {}
        elif self.mode == "residual":
            u_base = self.base.step(self._f_e, self._f_d)
            u = u_base + float(a[0])
            self._signals = {**signals_of(self.base), "u_base": u_base, "u_residual": float(a[0])}
        else:
            s_m = math.exp(self._log_scale * float(a[0]))
            s_b = math.exp(self._log_scale * float(a[1]))
            m0, b0 = self._nominal  # type: ignore[misc]
            self.base.admittance.set_gains(m0 * s_m, b0 * s_b)
            u = float(self.base.step(self._f_e, self._f_d))
            self._signals = {**signals_of(self.base), "mass_scale": s_m, "damping_scale": s_b}
        self.builder.record(u)
        return u

    def step(self, f_e: float, f_d: float) -> float:
        """One period: observe, ask the policy, act; returns ``u`` [m]."""
        if self.policy is None:
            raise StrategyError("PolicyStrategy(None) has no policy: call observe() and act() instead")
        return self.act(self.policy(self.observe(f_e, f_d)))

    def signals(self) -> dict[str, float]:
        """The base's signals and the split of the offset (``u_base``, ``u_residual`` [m]) or the gain scales."""
        return dict(self._signals)
