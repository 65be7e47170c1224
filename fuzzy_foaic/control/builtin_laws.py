"""The six outer-loop strategies, composed from parts and found through a registry.

A strategy maps force samples ``(f_e, f_d)`` [N] at period ``T`` to the offset
``u`` [m] along the surface normal (positive = into the surface; see
:mod:`fuzzy_foaic.control.interface`). It holds no simulator handle. Each is the same
:class:`AdmittanceStrategy` with different parts:

======================  ==========================  ==================  ==========
name                    admittance (operator)       stiffness           sigma
======================  ==========================  ==================  ==========
``io-ic``               integer order               ``k_d``             none
``io-aic``              integer order               0                   constant
``fuzzy-io-aic``        integer order               0                   fuzzy
``fo-ic``               fractional (IOA/GL/Oust.)   ``k_d``             none
``fo-aic``              fractional                  0                   constant
``fuzzy-fo-aic``        fractional                  0                   fuzzy
======================  ==========================  ==================  ==========

Per sample ``k`` (eq. 9-10 in the convention ``c = f_d - f_e``):

    sigma_k = source(e_f,k)                       e_f = f_e - f_d
    rho_k   = rho_{k-1} + sigma_k k_p c_{k-1} / B   (B = the law's ``rho_gain``)
    w_k     = gamma(c)_k + B rho_k                 gamma = k_p + k_i/s + k_d s (pre-PID)
    u_k     = admittance.step(w_k)

With ``gamma = k_p`` and the effective IOA this is eq. (9)-(10) exactly; with
``gamma = 1`` and the integer-order law it is IO-AIC (Jung 2004).

A built-in's batched form, for the batched engine, is the same law constructed from the
parameters of many worlds (:meth:`BuiltinLaw.batch`): every number an array of one value per
world (:func:`~fuzzy_foaic.control.params.columns`), stepped by the same code.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .._check import check_choice, check_range
from . import lanes
from .admittance import (
    Admittance,
    FractionalMassDamperSpring,
    IOAEffective,
    IOAParallel,
    MassDamperSpring,
)
from .fractional import GL_MEMORY_MAX, OUSTALOUP_ORDER_MAX, GrunwaldLetnikov, Oustaloup
from .fuzzy import FuzzyParams, FuzzySigma
from .params import Validated, columns, param
from .sigma import ConstantSigma, SigmaSource, sigma_bound_eq38, sigma_bound_io

# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class ImpedanceParams(Validated):
    """Target impedance of the admittance laws."""

    mass: float = param(1.0, unit="N s^2/m", low=0.0, high=1e6, search=(0.1, 100.0, "log"),
                        doc="m_d (1-DOF paper value 1; 6-DOF 30)")
    damping: float = param(44.0, unit="N s/m", low=0.0, high=1e7, search=(5.0, 1000.0, "log"),
                           doc="b_d (1-DOF paper value 44; 6-DOF 120)")
    stiffness: float = param(500.0, unit="N/m", low=0.0, high=1e7, search=(10.0, 5000.0, "log"),
                             doc="k_d of the impedance controllers IO-IC and FO-IC; the adaptive laws have none")


@dataclass(frozen=True)
class FractionalParams(Validated):
    """Fractional order and how ``D^alpha`` is realised."""

    alpha: float = param(1.7, unit="", low=1.0, high=2.0, search=(1.05, 1.95),
                         doc="order alpha in (1, 2); beta = alpha - 1 is the IOA's percentage (6-DOF paper value 0.7)")
    operator: str = param("ioa", choices=("ioa", "gl", "oustaloup"),
                          doc="ioa (the paper's choice), gl (Grunwald-Letnikov) or oustaloup")
    ioa_form: str = param("paper", choices=("paper", "parallel", "effective"),
                          doc="with ioa: parallel (eq. 6), effective (eq. 9), or paper: eq. 9 for "
                          "Fuzzy-FO-AIC, eq. 6 for FO-IC and FO-AIC")
    gl_memory: int = param(250, unit="samples", low=1, high=GL_MEMORY_MAX,
                           doc="Grunwald-Letnikov short memory L")
    oustaloup_order: int = param(5, low=1, high=OUSTALOUP_ORDER_MAX, doc="Oustaloup N (2N + 1 pole/zero pairs)")
    oustaloup_w_b: float = param(0.01, unit="rad/s", low=0.0, high=1e6, doc="Oustaloup band low edge w_b")
    oustaloup_w_h: float = param(100.0, unit="rad/s", low=0.0, high=1e6,
                                 doc="Oustaloup band high edge w_h, below the Nyquist rate pi / T")

    def __post_init__(self) -> None:
        super().__post_init__()
        lanes.check_range("oustaloup_w_b", self.oustaloup_w_b, 0.0, self.oustaloup_w_h)

    @property
    def beta(self) -> float:
        """IOA percentage ``beta = alpha - 1`` in ``(0, 1)``."""
        return self.alpha - 1.0


@dataclass(frozen=True)
class AdaptiveParams(Validated):
    """Constant update rate of IO-AIC and FO-AIC."""

    sigma_fraction: float = param(0.5, low=0.0, high=10.0, high_open=False, search=(0.05, 1.5),
                                  doc="sigma as a fraction of the law's bound (b T/(m + b T) for IO, eq. 38 for FO)")


@dataclass(frozen=True)
class PIDParams(Validated):
    """Pre-PID regulator ``gamma = k_p + k_i / s + k_d s`` on the force error (eq. 7); paper: P only."""

    kp: float = param(1.0, low=0.0, high=1e6, search=(0.2, 5.0, "log"),
                      doc="k_p (dimensionless): the gamma of eq. (10) and (38)")
    ki: float = param(0.0, unit="1/s", low=0.0, high=1e6, low_open=False, doc="k_i")
    kd: float = param(0.0, unit="s", low=0.0, high=1e3, low_open=False, doc="k_d")


@dataclass(frozen=True)
class StrategyConfig(Validated):
    """The ``Params`` of the six built-ins: one family of parameter groups, each law using those it needs.

    In a scenario the groups are the tables ``[strategy.impedance]``,
    ``[strategy.fractional]``, ... (shared by every built-in) and
    ``[strategy.<name>.<group>]`` (one strategy only, over the shared ones).
    """

    impedance: ImpedanceParams = field(default_factory=ImpedanceParams)
    fractional: FractionalParams = field(default_factory=FractionalParams)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    fuzzy: FuzzyParams = field(default_factory=FuzzyParams)
    pre_pid: PIDParams = field(default_factory=PIDParams)


GROUPS: dict[str, type] = {f.name: typing.get_type_hints(StrategyConfig)[f.name] for f in fields(StrategyConfig)}
"""The built-ins' parameter groups by name, each its table's dataclass (the one list of them:
:class:`StrategyConfig`'s fields)."""

GROUP_NAMES = tuple(GROUPS)
"""The shared parameter groups of the built-ins; no strategy may take one of these names."""


# --------------------------------------------------------------------------- parts


class PrePID:
    """``gamma(c)_k = k_p c_k + k_i T sum c + k_d (c_k - c_{k-1}) / T`` (gains floats, or arrays of
    one value per world)."""

    def __init__(self, params: PIDParams, period_s: float) -> None:
        self.kp, self.ki, self.kd = params.kp, params.ki, params.kd
        self.lanes = lanes.count(self.kp, self.ki, self.kd)
        self.period_s = period_s
        self.reset()

    def step(self, c: float) -> float:
        self._sum = self._sum + c * self.period_s
        out = self.kp * c + self.ki * self._sum
        if lanes.anywhere(self.kd):  # a lane with k_d = 0 adds an exact zero
            out = out + self.kd * (c - self._prev) / self.period_s
        self._prev = c
        return out

    def reset(self) -> None:
        self._sum = lanes.zeros(self.lanes)
        self._prev = lanes.zeros(self.lanes)


class AdmittanceStrategy:
    """Force error in, offset out: one admittance, an optional adaptive term, a pre-PID.

    A :class:`~fuzzy_foaic.control.interface.Strategy`. Signals of the last step
    (:meth:`signals`): ``sigma``, ``rho`` [m/s]; also kept as attributes with
    ``c`` (force error ``f_d - f_e`` [N]), ``w`` [N] and ``u`` [m].

    Args:
        admittance: the law ``Z(u) = w``.
        sigma_source: gives ``sigma_k``; ``None`` for a non-adaptive law (``rho = 0``).
        pre_pid: the ``gamma`` regulator.
        name: registry name, for reports.
        params: the parameters it was built from (for the run records).
    """

    def __init__(
        self,
        admittance: Admittance,
        sigma_source: SigmaSource | None,
        pre_pid: PrePID,
        name: str = "",
        params: StrategyConfig | None = None,
    ) -> None:
        self.admittance = admittance
        self.sigma_source = sigma_source
        self.pre_pid = pre_pid
        self.name = name
        self.params = params
        self.period_s = admittance.period_s
        self._rho_gain = admittance.rho_gain
        self._rho_rate = pre_pid.kp / admittance.rho_gain
        self.lanes = admittance.lanes
        """``None`` for one world; for a batch (parts built from arrays), the number of worlds:
        then :meth:`step` takes and gives arrays, ``step(f_e[n], f_d[n]) -> u[n]``, and
        :meth:`signals` gives arrays."""
        for name, part in (("pre_pid", pre_pid), ("sigma_source", sigma_source)):
            if part is not None and part.lanes != self.lanes:
                raise ValueError(f"{name}: built for {part.lanes} worlds, the admittance for {self.lanes}")
        self.reset()

    def structure(self) -> tuple:
        """What worlds sharing a batch must have in common (a hashable key)."""
        source = None if self.sigma_source is None else self.sigma_source.structure()
        return (self.name, self.admittance.structure(), source)

    def reset(self) -> None:
        """Back to rest: zero offset, zero adaptive term, empty histories."""
        self.admittance.reset()
        self.pre_pid.reset()
        if self.sigma_source is not None:
            self.sigma_source.reset()
        zero = lanes.zeros(self.lanes)
        self.c = zero
        self.sigma = zero
        self.rho = zero
        self.w = zero
        self.u = zero
        self._c_prev = zero

    def step(self, f_e: float, f_d: float) -> float:
        """Take the measured and desired normal forces [N]; return the offset ``u`` [m]
        (one world: floats; a batch: arrays of one lane per world)."""
        if self.lanes is None:
            c = float(f_d) - float(f_e)  # plain floats: numpy scalars are slow in this loop
        else:
            c = np.asarray(f_d, dtype=float) - np.asarray(f_e, dtype=float)
        if self.sigma_source is not None:
            self.sigma = self.sigma_source.sigma(-c)
            self.rho = self.rho + self.sigma * self._rho_rate * self._c_prev
        self.w = self.pre_pid.step(c) + self._rho_gain * self.rho
        self.u = self.admittance.step(self.w)
        self.c = c
        self._c_prev = c
        return self.u

    def signals(self) -> dict[str, float]:
        """``sigma`` (update rate) and ``rho`` [m/s] (adaptive term) of the last step."""
        return {"sigma": self.sigma, "rho": self.rho}


# --------------------------------------------------------------------------- the six built-ins


def _integer_order(imp: ImpedanceParams, fr: FractionalParams, k: Any, period_s: float) -> Admittance:
    return MassDamperSpring(imp.mass, imp.damping, k, period_s)


def _ioa(imp: ImpedanceParams, fr: FractionalParams, k: Any, period_s: float) -> Admittance:
    form = lanes.one("fractional.ioa_form", fr.ioa_form)
    cls = IOAParallel if form == "parallel" else IOAEffective
    return cls(imp.mass, imp.damping, k, fr.beta, period_s)


def _grunwald_letnikov(imp: ImpedanceParams, fr: FractionalParams, k: Any, period_s: float) -> Admittance:
    operator = GrunwaldLetnikov(fr.alpha, period_s, lanes.one("fractional.gl_memory", fr.gl_memory))
    return FractionalMassDamperSpring(operator, imp.mass, imp.damping, k)


def _oustaloup(imp: ImpedanceParams, fr: FractionalParams, k: Any, period_s: float) -> Admittance:
    operator = Oustaloup(fr.alpha, period_s, lanes.one("fractional.oustaloup_order", fr.oustaloup_order),
                         fr.oustaloup_w_b, fr.oustaloup_w_h)
    return FractionalMassDamperSpring(operator, imp.mass, imp.damping, k)


FRACTIONAL_ADMITTANCES: dict[str, Callable[..., Admittance]] = {
    "ioa": _ioa,
    "gl": _grunwald_letnikov,
    "oustaloup": _oustaloup,
}
"""The fractional admittance of each ``fractional.operator``: ``(impedance, fractional, k_d, T)``."""


def _no_sigma(law: BuiltinLaw, config: StrategyConfig, period_s: float) -> SigmaSource | None:
    return None


def _constant_sigma(law: BuiltinLaw, config: StrategyConfig, period_s: float) -> SigmaSource | None:
    return ConstantSigma(config.adaptive.sigma_fraction * law.sigma_bound(config, period_s))


def _fuzzy_sigma(law: BuiltinLaw, config: StrategyConfig, period_s: float) -> SigmaSource | None:
    return FuzzySigma(config.fuzzy, law.sigma_bound(config, period_s), period_s)


SIGMA_SOURCES: dict[str, tuple[Callable[..., SigmaSource | None], tuple[str, ...]]] = {
    "none": (_no_sigma, ()),
    "constant": (_constant_sigma, ("adaptive",)),
    "fuzzy": (_fuzzy_sigma, ("fuzzy",)),
}
"""Each kind of update rate: the function that makes it ``(law, config, T)`` and the groups it reads."""

SIGMA_KINDS = tuple(SIGMA_SOURCES)


@dataclass(frozen=True, repr=False)
class BuiltinLaw:
    """Factory of one of the six laws, described by what makes it; ``__call__(period_s, **groups)``.

    ``Params`` is :class:`StrategyConfig`; the keyword arguments are its groups
    (``impedance=ImpedanceParams(...)``, ...; a missing group takes its defaults).
    """

    Params = StrategyConfig

    name: str
    title: str
    fractional: bool
    """Fractional-order admittance (``alpha``) instead of the integer-order one."""
    impedance: bool
    """Hogan's impedance with target stiffness ``k_d`` (the ``-IC`` laws); else no stiffness."""
    sigma: str
    """The update rate (:data:`SIGMA_SOURCES`): ``none``, ``constant`` or ``fuzzy``."""
    paper_ioa_form: str
    """The IOA form the paper uses for this law (``parallel`` eq. 6, ``effective`` eq. 9)."""
    reference: str

    def __post_init__(self) -> None:
        check_choice("sigma", self.sigma, SIGMA_KINDS)

    @property
    def groups(self) -> tuple[str, ...]:
        """The parameter groups this law uses (what a tuner varies)."""
        return ("impedance", "pre_pid", *(("fractional",) if self.fractional else ()), *SIGMA_SOURCES[self.sigma][1])

    def __repr__(self) -> str:
        return f"BuiltinLaw({self.name!r})"

    def resolve(self, config: StrategyConfig) -> StrategyConfig:
        """``config`` with ``ioa_form = "paper"`` replaced by the form this law actually uses."""
        fr = config.fractional
        paper = fr.ioa_form == "paper"
        if not self.fractional or not lanes.anywhere(paper):
            return config
        return replace(config, fractional=replace(fr, ioa_form=lanes.where(paper, self.paper_ioa_form, fr.ioa_form)))

    def batch(self, period_s: float, parameters: Sequence[Mapping[str, Any]]) -> AdmittanceStrategy:
        """The batched form for ``len(parameters)`` worlds in lockstep, ``parameters`` one keyword
        dict of groups per world (what :meth:`__call__` takes): the same constructor, given every
        field as the array of the worlds' values (:func:`~fuzzy_foaic.control.params.columns`).
        Lane ``i`` gives world ``i``'s single run bit for bit. The worlds must share what is not a
        number (:meth:`AdmittanceStrategy.structure`); else a ``ValueError`` names the field."""
        if not parameters:
            raise ValueError("parameters: expected one keyword dict per world, got none")
        config = columns([self.resolve(StrategyConfig(**groups)) for groups in parameters])
        return self(period_s, **{f.name: getattr(config, f.name) for f in fields(config)})

    def __call__(self, period_s: float, **groups) -> AdmittanceStrategy:
        """The law at period ``period_s`` [s] with the parameter groups ``groups``; groups whose
        fields are arrays of one value per world (:meth:`batch`) make its batched form."""
        return self.from_params(StrategyConfig(**groups), period_s)

    def from_params(self, config: StrategyConfig, period_s: float) -> AdmittanceStrategy:
        """The law at period ``period_s`` [s] from its validated parameters (what a planned run
        carries, :attr:`~fuzzy_foaic.bench.records.RunSpec.params`)."""
        check_range("period_s", period_s, 0.0, 1.0)
        config = self.resolve(config)
        return AdmittanceStrategy(
            self.admittance(config, period_s),
            self.sigma_source(config, period_s),
            PrePID(config.pre_pid, period_s),
            name=self.name,
            params=config,
        )

    def admittance(self, config: StrategyConfig, period_s: float) -> Admittance:
        """The admittance part (``config`` already resolved): the integer-order law, or the
        fractional one of ``fractional.operator`` (:data:`FRACTIONAL_ADMITTANCES`)."""
        imp = config.impedance
        k = imp.stiffness if self.impedance else 0.0
        fr = config.fractional
        if not self.fractional:
            return _integer_order(imp, fr, k, period_s)
        return FRACTIONAL_ADMITTANCES[lanes.one("fractional.operator", fr.operator)](imp, fr, k, period_s)

    def sigma_bound(self, config: StrategyConfig, period_s: float) -> float:
        """``B_sigma`` of the law: ``b T/(m + b T)`` (IO) or eq. (38) (FO, ``gamma = k_p``)."""
        imp = config.impedance
        if self.fractional:
            return sigma_bound_eq38(imp.mass, imp.damping, period_s, config.fractional.beta, config.pre_pid.kp)
        return sigma_bound_io(imp.mass, imp.damping, period_s)

    def sigma_source(self, config: StrategyConfig, period_s: float) -> SigmaSource | None:
        """The update rate of :attr:`sigma` (:data:`SIGMA_SOURCES`), or ``None`` for a law without one."""
        return SIGMA_SOURCES[self.sigma][0](self, config, period_s)


# fmt: off
BUILTINS: tuple[BuiltinLaw, ...] = (
    BuiltinLaw(name="io-ic", title="IO-IC", fractional=False, impedance=True, sigma="none",
               paper_ioa_form="parallel", reference="Hogan 1985 [7]"),
    BuiltinLaw(name="io-aic", title="IO-AIC", fractional=False, impedance=False, sigma="constant",
               paper_ioa_form="parallel", reference="Jung et al. 2004 [12]"),
    BuiltinLaw(name="fuzzy-io-aic", title="Fuzzy-IO-AIC", fractional=False, impedance=False, sigma="fuzzy",
               paper_ioa_form="parallel", reference="[19]"),
    BuiltinLaw(name="fo-ic", title="FO-IC", fractional=True, impedance=True, sigma="none",
               paper_ioa_form="parallel", reference="[30]"),
    BuiltinLaw(name="fo-aic", title="FO-AIC", fractional=True, impedance=False, sigma="constant",
               paper_ioa_form="parallel", reference="eq. 3-4, 6 [21]"),
    BuiltinLaw(name="fuzzy-fo-aic", title="Fuzzy-FO-AIC", fractional=True, impedance=False, sigma="fuzzy",
               paper_ioa_form="effective", reference="eq. 9-10, Tab. 1 (the paper)"),
)
# fmt: on
"""The six laws of the paper, in its order: integer- or fractional-order admittance, whether it
has the target stiffness ``k_d`` (the impedance controllers), its update rate
(:data:`SIGMA_SOURCES`), the IOA form the paper gives it, and where it comes from."""


def builtin(name: str) -> BuiltinLaw:
    """The built-in law named ``name`` (``ValueError`` listing the six if none is)."""
    law = {b.name: b for b in BUILTINS}.get(name)
    if law is None:
        raise ValueError(f"strategy = {name!r} is not a built-in: choose one of {', '.join(b.name for b in BUILTINS)}")
    return law


def build(name: str, config: StrategyConfig | None = None, period_s: float = 0.004) -> AdmittanceStrategy:
    """The built-in law ``name`` with ``config`` (defaults: the paper's 1-DOF) at period ``period_s`` [s]."""
    config = config or StrategyConfig()
    return builtin(name)(period_s, **{f.name: getattr(config, f.name) for f in fields(config)})
