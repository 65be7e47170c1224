"""Fractional operators against closed forms and independent references."""

import math

import numpy as np
import pytest
from scipy.special import binom, gamma

from fuzzy_foaic.control.fractional import GrunwaldLetnikov, Oustaloup, gl_coefficients

T = 0.004


def _run(op, xs):
    return np.array([op.step(float(x)) for x in xs])


def test_gl_coefficients_are_signed_binomials():
    for alpha in (0.3, 1.0, 1.7, 2.0):
        i = np.arange(40)
        np.testing.assert_allclose(gl_coefficients(alpha, 40), (-1.0) ** i * binom(alpha, i), rtol=1e-12, atol=1e-15)


def test_gl_order_one_is_first_difference_and_order_zero_identity():
    x = np.random.default_rng(0).normal(size=200)
    d1 = _run(GrunwaldLetnikov(1.0, T, memory=50), x)
    np.testing.assert_allclose(d1, np.diff(np.concatenate([[0.0], x])) / T, rtol=0, atol=1e-9)
    d0 = _run(GrunwaldLetnikov(0.0, T, memory=50), x)
    np.testing.assert_allclose(d0, x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("alpha", [0.5, 1.3, 1.7])
def test_gl_of_t_squared_matches_analytic(alpha):
    n = int(round(1.0 / T))
    t = np.arange(n + 1) * T
    y = _run(GrunwaldLetnikov(alpha, T, memory=n + 1), t**2)  # full memory
    exact = 2.0 / gamma(3.0 - alpha) * 1.0 ** (2.0 - alpha)
    assert abs(y[-1] - exact) / exact < 0.005


def test_gl_short_memory_truncates_the_sum():
    # With memory L only the last L+1 samples count: a constant input's
    # derivative is T^-alpha times the partial sum of the weights.
    alpha, L = 0.6, 7
    y = _run(GrunwaldLetnikov(alpha, T, memory=L), np.ones(30))
    assert y[-1] == pytest.approx(T**-alpha * gl_coefficients(alpha, L + 1).sum(), rel=1e-12)


@pytest.mark.parametrize("make", [lambda: GrunwaldLetnikov(1.4, T, 20), lambda: Oustaloup(1.4, T)])
def test_operator_is_affine_in_newest_sample(make):
    op = make()
    for x in np.random.default_rng(1).normal(size=50):
        predicted = op.feedthrough * x + op.free_response()
        assert op.step(float(x)) == pytest.approx(predicted, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("alpha", [0.5, 1.3, 1.7])
def test_oustaloup_slope_and_phase_inside_band(alpha):
    w_b, w_h = 0.01, 100.0
    op = Oustaloup(alpha, T, order=5, w_b=w_b, w_h=w_h)
    w = np.logspace(math.log10(10 * w_b), math.log10(w_h / 10), 201)
    h = op.frequency_response(w)
    slope = np.gradient(20 * np.log10(np.abs(h)), np.log10(w))
    phase = np.degrees(np.unwrap(np.angle(h)))
    assert np.max(np.abs(slope - 20 * alpha)) < 1.0
    assert np.max(np.abs(phase - 90 * alpha)) < 3.0
    # and the magnitude itself is w^alpha (the gain is right, not only the slope)
    assert np.max(np.abs(20 * np.log10(np.abs(h)) - 20 * alpha * np.log10(w))) < 0.5


def test_oustaloup_time_response_matches_gl_on_a_smooth_signal():
    # Two independent discretisations of D^0.5 applied to sin(2t) agree once
    # the transients have died out (both approximate the same operator).
    alpha = 0.5
    t = np.arange(0, 20.0, T)
    x = np.sin(2.0 * t)
    y_o = _run(Oustaloup(alpha, T, order=6, w_b=0.001, w_h=200.0), x)
    y_g = _run(GrunwaldLetnikov(alpha, T, memory=len(t)), x)
    tail = t > 10.0
    assert np.max(np.abs(y_o[tail] - y_g[tail])) < 0.02 * np.max(np.abs(y_g[tail]))


def test_oustaloup_alpha_one_is_backward_difference():
    x = np.random.default_rng(2).normal(size=50)
    np.testing.assert_allclose(_run(Oustaloup(1.0, T), x), np.diff(np.concatenate([[0.0], x])) / T, atol=1e-9)


def test_reset_forgets_history():
    for op in (GrunwaldLetnikov(1.3, T, 30), Oustaloup(1.3, T)):
        x = np.random.default_rng(3).normal(size=40)
        first = _run(op, x)
        op.reset()
        np.testing.assert_array_equal(first, _run(op, x))


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: Oustaloup(1.5, T, w_h=1000.0), "w_h"),  # above Nyquist pi/T = 785 rad/s
        (lambda: Oustaloup(1.5, T, w_b=200.0, w_h=100.0), "w_b"),
        (lambda: Oustaloup(1.5, T, order=0), "order"),
        (lambda: GrunwaldLetnikov(2.5, T, 10), "alpha"),
        (lambda: GrunwaldLetnikov(1.5, T, 0), "memory"),
        (lambda: GrunwaldLetnikov(1.5, 0.0, 10), "period_s"),
    ],
)
def test_bad_operator_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()
