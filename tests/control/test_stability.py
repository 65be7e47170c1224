"""The sampled closed loop of Fig. 7 and the true sigma boundary."""

import numpy as np
import pytest

from fuzzy_foaic.control.admittance import IOAEffective, MassDamperSpring
from fuzzy_foaic.control.builtin_laws import AdmittanceStrategy, PIDParams, PrePID
from fuzzy_foaic.control.linear_contact import simulate_linear
from fuzzy_foaic.control.sigma import ConstantSigma, sigma_bound_eq38_rederived, sigma_bound_io
from fuzzy_foaic.control.stability import SampledLaw

T, K_E = 0.004, 4000.0


def test_damper_law_boundary_by_hand():
    # M = 0: with G = k_p k_e T / B the characteristic polynomial is
    # z [z^2 + (G - 2) z + 1 - G + sigma G]; for G < 2 Jury's conditions
    # reduce to sigma < 1, so the boundary is exactly 1.
    law = SampledLaw(mass=0.0, damping=44.0, stiffness=0.0, kp=1.0, period_s=T, k_e=K_E)
    assert law.kp * law.k_e * T / law.damping < 2.0
    assert law.sigma_boundary() == pytest.approx(1.0, abs=1e-8)
    # and the characteristic polynomial is the hand-derived one
    sigma = 0.4
    g = law.kp * K_E * T / law.damping
    np.testing.assert_allclose(np.poly(law.matrix(sigma)), [1.0, g - 2.0, 1.0 - g + sigma * g, 0.0], atol=1e-12)


def _strategy(law_kind, sigma, beta=0.7, gamma=1.0):
    if law_kind == "io":
        return AdmittanceStrategy(MassDamperSpring(1.0, 44.0, 0.0, T), ConstantSigma(sigma), PrePID(PIDParams(), T))
    return AdmittanceStrategy(IOAEffective(1.0, 44.0, 0.0, beta, T), ConstantSigma(sigma), PrePID(PIDParams(kp=gamma), T))


@pytest.mark.parametrize("kind, law", [("io", SampledLaw.io_aic(1.0, 44.0, T, K_E)), ("eff", SampledLaw.effective_ioa(1.0, 44.0, 0.7, 2.0, T, K_E))])
def test_matrix_is_the_implemented_loop(kind, law):
    # the matrix predicts the implemented strategy in the bilateral Fig. 7 loop, sample for sample
    sigma = 0.05
    strat = _strategy(kind, sigma, gamma=law.kp)
    r = simulate_linear(strat, 1.0, 0.0, K_E, location_error_m=0.0, bilateral=True)
    assert np.all(r["u"] == 0.0)  # at rest: no excitation
    # excite with a force step and compare against x_{k+1} = A x_k + b f_d
    r = simulate_linear(_strategy(kind, sigma, gamma=law.kp), 1.0, 10.0, K_E, bilateral=True)
    a = law.matrix(sigma)
    # the input enters u and rho through c = f_d - k_e u_{k-1}: find b from the first two samples
    x = np.zeros(3)
    u = r["u"]
    rho = r["rho"]
    m_, b_, kp = law.mass, law.damping, law.kp
    a_coef = m_ / T**2 + b_ / T
    bvec = np.array([(kp + sigma * kp) / a_coef, 0.0, sigma * kp / b_])  # response to f_d held constant
    for k in range(1, len(u) - 1):
        x = np.array([u[k], u[k - 1], rho[k]])
        predicted = a @ x + bvec * 10.0
        assert predicted[0] == pytest.approx(u[k + 1], rel=1e-9, abs=1e-15)
        assert predicted[2] == pytest.approx(rho[k + 1], rel=1e-9, abs=1e-15)


def test_io_aic_boundary_is_jungs_bound():
    law = SampledLaw.io_aic(1.0, 44.0, T, K_E)
    assert law.sigma_boundary() == pytest.approx(sigma_bound_io(1.0, 44.0, T), rel=1e-6)


@pytest.mark.parametrize("beta, gamma", [(0.7, 1.0), (0.3, 4.0)])
def test_boundary_confirmed_by_simulation(beta, gamma):
    law = SampledLaw.effective_ioa(1.0, 44.0, beta, gamma, T, K_E)
    sb = law.sigma_boundary()
    assert sb == pytest.approx(sigma_bound_eq38_rederived(1.0, 44.0, T, beta), rel=1e-6)

    def peak_error(fraction, start, stop):
        r = simulate_linear(_strategy("eff", fraction * sb, beta, gamma), 20.0, 10.0, K_E, bilateral=True)
        e = np.abs(r["f_e"] - 10.0)
        n = len(e)
        return e[int(start * n) : int(stop * n)].max()

    assert peak_error(0.97, 0.9, 1.0) < peak_error(0.97, 0.4, 0.5)  # decays just below
    assert peak_error(1.03, 0.9, 1.0) > 5 * peak_error(1.03, 0.4, 0.5)  # grows just above
