"""The six outer-loop strategies, composed from parts and found through a registry.

A strategy maps force samples ``(f_e, f_d)`` [N] at period ``T`` to the offset
``u`` [m] along the surface normal (positive = into the surface; see
``shared/docs/paper-notes.md``). It holds no simulator handle. Each is the same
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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ._check import check_choice, check_int, check_range
from .admittance import (
    Admittance,
    FractionalMassDamperSpring,
    IOAEffective,
    IOAParallel,
    MassDamperSpring,
)
from .fractional import GrunwaldLetnikov, Oustaloup
from .fuzzy import FuzzyParams, FuzzySigma
from .sigma import ConstantSigma, SigmaSource, sigma_bound_eq38, sigma_bound_io

# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class ImpedanceParams:
    """Target impedance and outer-loop timing."""

    mass: float = 1.0
    """``m_d`` [N s^2/m] (1-DOF paper value 1; 6-DOF 30)."""
    damping: float = 44.0
    """``b_d`` [N s/m] (1-DOF paper value 44; 6-DOF 120)."""
    stiffness: float = 500.0
    """``k_d`` [N/m] of the impedance controllers IO-IC and FO-IC; the adaptive laws have none."""
    period_s: float = 0.004
    """Outer-loop sample period ``T`` [s]."""

    def __post_init__(self) -> None:
        check_range("mass", self.mass, 0.0)
        check_range("damping", self.damping, 0.0)
        check_range("stiffness", self.stiffness, 0.0)
        check_range("period_s", self.period_s, 0.0, 1.0)


@dataclass(frozen=True)
class FractionalParams:
    """Fractional order and how ``D^alpha`` is realised."""

    alpha: float = 1.7
    """Order ``alpha`` in ``(1, 2)``; ``beta = alpha - 1`` is the IOA's percentage (6-DOF paper value 0.7)."""
    operator: str = "ioa"
    """``ioa`` (the paper's choice for every FO controller), ``gl`` (Grunwald-Letnikov) or ``oustaloup``."""
    ioa_form: str = "paper"
    """With ``ioa``: ``parallel`` (eq. 6), ``effective`` (eq. 9), or ``paper``: eq. 9 for
    Fuzzy-FO-AIC (the law its analysis and bound are for), eq. 6 for FO-IC and FO-AIC."""
    gl_memory: int = 250
    """Grunwald-Letnikov short memory ``L`` [samples]."""
    oustaloup_order: int = 5
    """Oustaloup ``N`` (``2N + 1`` pole/zero pairs)."""
    oustaloup_w_b: float = 0.01
    """Oustaloup band low edge ``w_b`` [rad/s]."""
    oustaloup_w_h: float = 100.0
    """Oustaloup band high edge ``w_h`` [rad/s], below the Nyquist rate ``pi / T``."""

    def __post_init__(self) -> None:
        check_range("alpha", self.alpha, 1.0, 2.0)
        check_choice("operator", self.operator, ("ioa", "gl", "oustaloup"))
        check_choice("ioa_form", self.ioa_form, ("paper", "parallel", "effective"))
        check_int("gl_memory", self.gl_memory, 1)
        check_int("oustaloup_order", self.oustaloup_order, 1)
        check_range("oustaloup_w_h", self.oustaloup_w_h, 0.0)
        check_range("oustaloup_w_b", self.oustaloup_w_b, 0.0, self.oustaloup_w_h)

    @property
    def beta(self) -> float:
        """IOA percentage ``beta = alpha - 1`` in ``(0, 1)``."""
        return self.alpha - 1.0


@dataclass(frozen=True)
class AdaptiveParams:
    """Constant update rate of IO-AIC and FO-AIC."""

    sigma_fraction: float = 0.5
    """``sigma`` as a fraction of the law's bound (``b T/(m + b T)`` for IO, eq. 38 for FO)."""

    def __post_init__(self) -> None:
        check_range("sigma_fraction", self.sigma_fraction, 0.0, 10.0, hi_open=False)


@dataclass(frozen=True)
class PIDParams:
    """Pre-PID regulator ``gamma = k_p + k_i / s + k_d s`` on the force error (eq. 7); paper: P only."""

    kp: float = 1.0
    """``k_p`` (dimensionless); the ``gamma`` of eq. (10) and (38)."""
    ki: float = 0.0
    """``k_i`` [1/s]."""
    kd: float = 0.0
    """``k_d`` [s]."""

    def __post_init__(self) -> None:
        check_range("kp", self.kp, 0.0)
        check_range("ki", self.ki, 0.0, lo_open=False)
        check_range("kd", self.kd, 0.0, lo_open=False)


@dataclass(frozen=True)
class StrategyConfig:
    """All strategy parameters; each strategy uses the groups its law needs."""

    impedance: ImpedanceParams = field(default_factory=ImpedanceParams)
    fractional: FractionalParams = field(default_factory=FractionalParams)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    fuzzy: FuzzyParams = field(default_factory=FuzzyParams)
    pre_pid: PIDParams = field(default_factory=PIDParams)


# --------------------------------------------------------------------------- parts


class PrePID:
    """``gamma(c)_k = k_p c_k + k_i T sum c + k_d (c_k - c_{k-1}) / T``."""

    def __init__(self, params: PIDParams, period_s: float) -> None:
        self.kp, self.ki, self.kd = params.kp, params.ki, params.kd
        self.period_s = period_s
        self.reset()

    def step(self, c: float) -> float:
        self._sum += c * self.period_s
        out = self.kp * c + self.ki * self._sum
        if self.kd:
            out += self.kd * (c - self._prev) / self.period_s
        self._prev = c
        return out

    def reset(self) -> None:
        self._sum = 0.0
        self._prev = 0.0


class AdmittanceStrategy:
    """Force error in, offset out: one admittance, an optional adaptive term, a pre-PID.

    Signals of the last step are attributes, for logging: ``c`` (force error
    ``f_d - f_e`` [N]), ``sigma``, ``rho`` [m/s], ``w`` [N], ``u`` [m].

    Args:
        admittance: the law ``Z(u) = w``.
        sigma_source: gives ``sigma_k``; ``None`` for a non-adaptive law (``rho = 0``).
        pre_pid: the ``gamma`` regulator.
        name: registry name, for reports.
    """

    def __init__(
        self,
        admittance: Admittance,
        sigma_source: SigmaSource | None,
        pre_pid: PrePID,
        name: str = "",
    ) -> None:
        self.admittance = admittance
        self.sigma_source = sigma_source
        self.pre_pid = pre_pid
        self.name = name
        self.period_s = admittance.period_s
        self._rho_gain = admittance.rho_gain
        self._rho_rate = pre_pid.kp / admittance.rho_gain
        self.reset()

    def reset(self) -> None:
        """Back to rest: zero offset, zero adaptive term, empty histories."""
        self.admittance.reset()
        self.pre_pid.reset()
        if self.sigma_source is not None:
            self.sigma_source.reset()
        self.c = 0.0
        self.sigma = 0.0
        self.rho = 0.0
        self.w = 0.0
        self.u = 0.0
        self._c_prev = 0.0

    def step(self, f_e: float, f_d: float) -> float:
        """Take the measured and desired normal forces [N]; return the offset ``u`` [m]."""
        c = float(f_d) - float(f_e)  # plain floats: numpy scalars are slow in this loop
        if self.sigma_source is not None:
            self.sigma = self.sigma_source.sigma(-c)
            self.rho += self.sigma * self._rho_rate * self._c_prev
        self.w = self.pre_pid.step(c) + self._rho_gain * self.rho
        self.u = self.admittance.step(self.w)
        self.c = c
        self._c_prev = c
        return self.u


# --------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class StrategySpec:
    """One registry entry: which parts make the strategy."""

    name: str
    title: str
    fractional: bool
    """Fractional-order admittance (``alpha``) instead of the integer-order one."""
    impedance: bool
    """Hogan's impedance with target stiffness ``k_d`` (the ``-IC`` laws)."""
    sigma: str
    """``none``, ``constant`` or ``fuzzy``."""
    paper_ioa_form: str
    """The IOA form the paper uses for this law (``parallel`` eq. 6, ``effective`` eq. 9)."""
    reference: str


REGISTRY: dict[str, StrategySpec] = {}


def register(spec: StrategySpec) -> StrategySpec:
    if spec.name in REGISTRY:
        raise ValueError(f"strategy {spec.name!r} is registered twice")
    REGISTRY[spec.name] = spec
    return spec


for _spec in (
    StrategySpec("io-ic", "IO-IC", False, True, "none", "parallel", "Hogan 1985 [7]"),
    StrategySpec("io-aic", "IO-AIC", False, False, "constant", "parallel", "Jung et al. 2004 [12]"),
    StrategySpec("fuzzy-io-aic", "Fuzzy-IO-AIC", False, False, "fuzzy", "parallel", "[19]"),
    StrategySpec("fo-ic", "FO-IC", True, True, "none", "parallel", "[30]"),
    StrategySpec("fo-aic", "FO-AIC", True, False, "constant", "parallel", "eq. 3-4, 6 [21]"),
    StrategySpec("fuzzy-fo-aic", "Fuzzy-FO-AIC", True, False, "fuzzy", "effective", "eq. 9-10, Tab. 1 (the paper)"),
):
    register(_spec)


def strategy_names() -> list[str]:
    """Registered names, in the paper's order."""
    return list(REGISTRY)


def get_spec(name: str) -> StrategySpec:
    try:
        return REGISTRY[name]
    except KeyError:
        known = ", ".join(REGISTRY)
        raise ValueError(f"strategy = {name!r} is not known: choose one of {known}") from None


def ioa_form_for(spec: StrategySpec, params: FractionalParams) -> str:
    return spec.paper_ioa_form if params.ioa_form == "paper" else params.ioa_form


def build_admittance(spec: StrategySpec, config: StrategyConfig) -> Admittance:
    """The admittance part of a strategy."""
    imp = config.impedance
    k = imp.stiffness if spec.impedance else 0.0
    if not spec.fractional:
        return MassDamperSpring(imp.mass, imp.damping, k, imp.period_s)
    fr = config.fractional
    if fr.operator == "ioa":
        form = ioa_form_for(spec, fr)
        cls = IOAParallel if form == "parallel" else IOAEffective
        return cls(imp.mass, imp.damping, k, fr.beta, imp.period_s)
    operator_factories: dict[str, Callable[[], object]] = {
        "gl": lambda: GrunwaldLetnikov(fr.alpha, imp.period_s, fr.gl_memory),
        "oustaloup": lambda: Oustaloup(
            fr.alpha, imp.period_s, fr.oustaloup_order, fr.oustaloup_w_b, fr.oustaloup_w_h
        ),
    }
    return FractionalMassDamperSpring(operator_factories[fr.operator](), imp.mass, imp.damping, k)


def sigma_bound(spec: StrategySpec, config: StrategyConfig) -> float:
    """``B_sigma`` of a strategy's law: ``b T/(m + b T)`` (IO) or eq. (38) (FO, ``gamma = k_p``)."""
    imp = config.impedance
    if spec.fractional:
        return sigma_bound_eq38(imp.mass, imp.damping, imp.period_s, config.fractional.beta, config.pre_pid.kp)
    return sigma_bound_io(imp.mass, imp.damping, imp.period_s)


def build_sigma_source(spec: StrategySpec, config: StrategyConfig) -> SigmaSource | None:
    bound = sigma_bound(spec, config)
    sources: dict[str, Callable[[], SigmaSource | None]] = {
        "none": lambda: None,
        "constant": lambda: ConstantSigma(config.adaptive.sigma_fraction * bound),
        "fuzzy": lambda: FuzzySigma(config.fuzzy, bound, config.impedance.period_s),
    }
    return sources[spec.sigma]()


def build(name: str, config: StrategyConfig | None = None) -> AdmittanceStrategy:
    """Build the registered strategy ``name`` with ``config`` (defaults: the paper's 1-DOF)."""
    spec = get_spec(name)
    config = config or StrategyConfig()
    return AdmittanceStrategy(
        build_admittance(spec, config),
        build_sigma_source(spec, config),
        PrePID(config.pre_pid, config.impedance.period_s),
        name=name,
    )
