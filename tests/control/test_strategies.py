"""The six strategies: registry, validation, reductions between them, closed-loop behaviour."""

import dataclasses

import numpy as np
import pytest

from fuzzy_foaic.control.admittance import (
    FractionalMassDamperSpring,
    IOAEffective,
    IOAParallel,
    MassDamperSpring,
)
from fuzzy_foaic.control.builtin_laws import (
    BUILTINS,
    AdaptiveParams,
    AdmittanceStrategy,
    FractionalParams,
    ImpedanceParams,
    PIDParams,
    PrePID,
    StrategyConfig,
    build,
)
from fuzzy_foaic.control.fractional import GrunwaldLetnikov
from fuzzy_foaic.control.fuzzy import FuzzyParams, FuzzySigma
from fuzzy_foaic.control.linear_contact import simulate_linear
from fuzzy_foaic.control.registry import StrategyNotFound, builtin_names, resolve
from fuzzy_foaic.control.sigma import ConstantSigma, sigma_bound_eq38, sigma_bound_io

CFG = StrategyConfig()
T = 0.004
M, B, K = CFG.impedance.mass, CFG.impedance.damping, CFG.impedance.stiffness
K_E = 4000.0


def test_registry_holds_the_six_strategies():
    assert builtin_names() == ["io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic"]
    with pytest.raises(StrategyNotFound, match="io-ic"):
        resolve("pid")


PAPER_TABLE = {  # name: (admittance, update rate), the module's table of the six laws
    "io-ic": (MassDamperSpring, None),
    "io-aic": (MassDamperSpring, ConstantSigma),
    "fuzzy-io-aic": (MassDamperSpring, FuzzySigma),
    "fo-ic": (IOAParallel, None),
    "fo-aic": (IOAParallel, ConstantSigma),
    "fuzzy-fo-aic": (IOAEffective, FuzzySigma),
}


@pytest.mark.parametrize("law", BUILTINS, ids=lambda law: law.name)
def test_each_builtin_is_made_of_the_parts_its_row_names(law):
    """The table's named fields choose the parts: the admittance (the paper's IOA form for the
    fractional laws), the update rate, and the parameter groups a tuner varies."""
    admittance, sigma = PAPER_TABLE[law.name]
    s = build(law.name)
    assert type(s.admittance) is admittance
    assert (s.sigma_source is None) if sigma is None else type(s.sigma_source) is sigma
    rate = {None: (), ConstantSigma: ("adaptive",), FuzzySigma: ("fuzzy",)}[sigma]
    assert law.groups == ("impedance", "pre_pid", *(("fractional",) if law.fractional else ()), *rate)
    gl = build(law.name, StrategyConfig(fractional=FractionalParams(operator="gl", gl_memory=10)))
    assert type(gl.admittance) is (FractionalMassDamperSpring if law.fractional else MassDamperSpring)
    with pytest.raises(ValueError, match="sigma"):
        dataclasses.replace(law, sigma="adaptive")


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: ImpedanceParams(mass=0.0), "mass"),
        (lambda: ImpedanceParams(damping=-1.0), "damping"),
        (lambda: ImpedanceParams(stiffness=0.0), "stiffness"),
        (lambda: build("io-ic", period_s=0.0), "period_s"),
        (lambda: FractionalParams(alpha=1.0), "alpha"),
        (lambda: FractionalParams(alpha=2.0), "alpha"),
        (lambda: FractionalParams(gl_memory=0), "gl_memory"),
        (lambda: FractionalParams(operator="riemann"), "operator"),
        (lambda: IOAParallel(1.0, 44.0, 0.0, beta=1.0, period_s=T), "beta"),
        (lambda: IOAEffective(1.0, 44.0, 0.0, beta=0.0, period_s=T), "beta"),
        (lambda: AdaptiveParams(sigma_fraction=0.0), "sigma_fraction"),
        (lambda: PIDParams(kp=0.0), "kp"),
        (lambda: PIDParams(ki=-1.0), "ki"),
        (lambda: ImpedanceParams(mass=float("nan")), "mass"),
        (lambda: ImpedanceParams(mass="1"), "mass"),
    ],
)
def test_out_of_range_parameters_raise_naming_the_field(make, field):
    with pytest.raises(ValueError, match=rf"^{field} = .*(allowed|choose|must)"):
        make()


def test_parameters_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        CFG.impedance.mass = 2.0


def test_sigma_bounds_closed_forms():
    assert sigma_bound_io(1.0, 44.0, 0.004) == pytest.approx(0.176 / 1.176, rel=1e-12)
    # eq. (38) for m = 1, b = 44, T = 4 ms, beta = 0.7, gamma = 2
    assert sigma_bound_eq38(1.0, 44.0, 0.004, 0.7, 2.0) == pytest.approx(0.176 * 2 * 0.21 / (0.3 + 0.176), rel=1e-12)
    assert resolve("io-aic").factory.sigma_bound(CFG, T) == pytest.approx(sigma_bound_io(M, B, T))
    assert resolve("fo-aic").factory.sigma_bound(CFG, T) == pytest.approx(sigma_bound_eq38(M, B, T, 0.7, 1.0))


def _trace(strategy, duration=2.0, f_d=10.0, k_e=K_E):
    return simulate_linear(strategy, duration, f_d, k_e)


def _sine_stiffness(t):
    return 4000.0 + 800.0 * np.sin(np.pi * t / 2.0)


def _ramp_force(t):
    return 5.0 + 2.0 * t


def test_fuzzy_io_aic_with_constant_sigma_is_io_aic():
    sigma = 0.5 * sigma_bound_io(M, B, T)
    io_aic = build("io-aic", StrategyConfig(adaptive=AdaptiveParams(0.5)))
    twin = AdmittanceStrategy(MassDamperSpring(M, B, 0.0, T), ConstantSigma(sigma), PrePID(PIDParams(), T))
    a = simulate_linear(io_aic, 3.0, _ramp_force, _sine_stiffness)
    b = simulate_linear(twin, 3.0, _ramp_force, _sine_stiffness)
    np.testing.assert_array_equal(a["f_e"], b["f_e"])
    np.testing.assert_array_equal(a["u"], b["u"])


def _sigma_sources():
    bound = sigma_bound_io(M, B, T)
    return {
        "none": lambda: None,
        "constant": lambda: ConstantSigma(0.5 * bound),
        "fuzzy": lambda: FuzzySigma(FuzzyParams(), bound, T),
    }


@pytest.mark.parametrize("kind", ["none", "constant", "fuzzy"])
@pytest.mark.parametrize("k", [0.0, K])
def test_gl_at_alpha_two_is_the_integer_order_law(kind, k):
    # FO-IC / FO-AIC / Fuzzy-FO-AIC built on Grunwald-Letnikov at alpha = 2
    # reproduce IO-IC / IO-AIC / Fuzzy-IO-AIC sample for sample.
    src = _sigma_sources()[kind]
    fo = AdmittanceStrategy(FractionalMassDamperSpring(GrunwaldLetnikov(2.0, T, 2), M, B, k), src(), PrePID(PIDParams(), T))
    io = AdmittanceStrategy(MassDamperSpring(M, B, k, T), src(), PrePID(PIDParams(), T))
    a = simulate_linear(fo, 3.0, _ramp_force, _sine_stiffness)
    b = simulate_linear(io, 3.0, _ramp_force, _sine_stiffness)
    np.testing.assert_allclose(a["u"], b["u"], rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(a["f_e"], b["f_e"], rtol=1e-9, atol=1e-10)


def test_fo_ic_at_alpha_one_is_a_pure_damper():
    # m D^1 u + b u' + k u = c  is the first-order law (m + b) u' + k u = c.
    fo = AdmittanceStrategy(FractionalMassDamperSpring(GrunwaldLetnikov(1.0, T, 50), M, B, K), None, PrePID(PIDParams(), T))
    damper = AdmittanceStrategy(MassDamperSpring(0.0, M + B, K, T), None, PrePID(PIDParams(), T))
    a, b = _trace(fo), _trace(damper)
    np.testing.assert_allclose(a["u"], b["u"], rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("kind, k", [("none", K), ("constant", 0.0)])
def test_parallel_ioa_reduces_to_integer_order_as_beta_goes_to_one(kind, k):
    src = _sigma_sources()[kind]
    io = _trace(AdmittanceStrategy(MassDamperSpring(M, B, k, T), src(), PrePID(PIDParams(), T)))["f_e"]
    errors = []
    for eps in (1e-2, 1e-3, 1e-4):
        fo = AdmittanceStrategy(IOAParallel(M, B, k, 1.0 - eps, T), src(), PrePID(PIDParams(), T))
        errors.append(np.max(np.abs(_trace(fo)["f_e"] - io)))
    # u = beta u_IO + (1 - beta) u_damper: the error is linear in 1 - beta
    assert errors[0] > 0.0
    assert errors[1] == pytest.approx(errors[0] / 10, rel=0.05)
    assert errors[2] == pytest.approx(errors[1] / 10, rel=0.05)


def test_effective_ioa_is_eq_9_with_the_pre_p_gain():
    # (m/(kp beta)) u'' + (b/(kp beta (1-beta))) (u' - rho) = c, rho += sigma kp beta (1-beta) c / b
    beta, kp, sigma = 0.7, 2.0, 0.03
    strat = AdmittanceStrategy(IOAEffective(M, B, 0.0, beta, T), ConstantSigma(sigma), PrePID(PIDParams(kp=kp), T))
    m_eff, b_eff = M / (kp * beta), B / (kp * beta * (1 - beta))
    u1 = u2 = rho = c_prev = 0.0
    rng = np.random.default_rng(7)
    for c in rng.normal(size=100):
        rho += sigma * kp * beta * (1 - beta) * c_prev / B
        u = (c + b_eff * rho + m_eff * (2 * u1 - u2) / T**2 + b_eff * u1 / T) / (m_eff / T**2 + b_eff / T)
        assert strat.step(0.0, c) == pytest.approx(u, rel=1e-9, abs=1e-15)
        u2, u1, c_prev = u1, u, c


def test_positive_force_error_drives_the_tool_deeper():
    for name in builtin_names():
        s = build(name)
        assert s.step(0.0, 10.0) > 0.0, name
        s.reset()
        assert s.step(20.0, 10.0) < 0.0, name


@pytest.mark.parametrize("name", [b.name for b in BUILTINS if b.sigma != "none"])
def test_adaptive_strategies_reach_constant_force(name):
    r = _trace(build(name), duration=3.0)
    assert r["t"][-1] == pytest.approx(3.0)
    assert abs(r["f_e"][-1] - 10.0) <= 0.001 * 10.0


@pytest.mark.parametrize("name", ["io-ic", "fo-ic"])
def test_impedance_strategies_settle_at_the_spring_divider(name):
    # Hogan's law in steady state: k u = c = f_d - k_e u  =>  f_e = k_e f_d / (k + k_e)
    r = _trace(build(name), duration=3.0)
    assert r["f_e"][-1] == pytest.approx(K_E * 10.0 / (K + K_E), rel=1e-6)


@pytest.mark.parametrize("operator", ["gl", "oustaloup"])
def test_fo_aic_through_true_fractional_operators_reaches_the_force(operator):
    cfg = StrategyConfig(fractional=FractionalParams(operator=operator))
    r = _trace(build("fo-aic", cfg), duration=3.0)
    assert abs(r["f_e"][-1] - 10.0) <= 0.001 * 10.0


def test_adaptation_removes_the_ramp_error_that_a_damper_keeps():
    # On a force ramp the plain mass-damper law lags by b * ramp / k_e; the
    # adaptive term integrates that away.
    plain = AdmittanceStrategy(MassDamperSpring(M, B, 0.0, T), None, PrePID(PIDParams(), T))
    r_plain = simulate_linear(plain, 4.0, _ramp_force, K_E)
    r_aic = simulate_linear(build("io-aic"), 4.0, _ramp_force, K_E)
    lag = B * 2.0 / K_E  # [N]: steady error of u' = c / b with f_e = k_e u
    assert r_plain["f_d"][-1] - r_plain["f_e"][-1] == pytest.approx(lag, rel=0.01)
    assert abs(r_aic["f_d"][-1] - r_aic["f_e"][-1]) < 0.01 * lag


def test_reset_makes_runs_repeatable():
    for name in builtin_names():
        s = build(name)
        a = simulate_linear(s, 1.0, _ramp_force, _sine_stiffness)
        b = simulate_linear(s, 1.0, _ramp_force, _sine_stiffness)
        np.testing.assert_array_equal(a["f_e"], b["f_e"])
