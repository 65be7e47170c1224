"""The force sensor's stages against their closed forms (fuzzy_foaic.plants.sensor)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from fuzzy_foaic.bench.loop import Episode
from fuzzy_foaic.plants.sensor import ForceSensorPipeline, IIRFilter, butterworth_coefficients
from fuzzy_foaic.scenario import ScenarioError, load_scenario, with_override
from fuzzy_foaic.scenario.schema import SensorParams

T = 0.004


def pipeline(**kw) -> ForceSensorPipeline:
    p = ForceSensorPipeline(SensorParams(**kw), T)
    p.reset(0.0)
    return p


def test_defaults_are_the_identity():
    p = pipeline()
    assert p.identity
    xs = np.random.default_rng(1).normal(size=50)
    assert [p.process(float(x), 0.004 * k) for k, x in enumerate(xs)] == xs.tolist()
    assert not pipeline(bias_n=0.1).identity and not pipeline(tare=True).identity


def test_delay_is_a_shift_by_whole_samples():
    d = 7
    p = pipeline(delay_samples=d)
    xs = np.arange(1.0, 41.0)
    ys = [p.process(float(x), k * T) for k, x in enumerate(xs)]
    # the history before the run is the first reading; then x_(k - d)
    assert ys[:d] == [xs[0]] * d
    assert ys[d:] == xs[: len(xs) - d].tolist()


def test_first_order_step_response_and_time_constant():
    a = 0.05
    p = pipeline(lowpass="first-order", filter_coefficient=a)
    assert p.process(0.0, 0.0) == 0.0  # at rest at 0
    ys = np.array([p.process(1.0, (j + 1) * T) for j in range(200)])
    j = np.arange(1, 201)
    np.testing.assert_allclose(ys, 1.0 - (1.0 - a) ** j, rtol=0, atol=1e-14)
    # the sampled exponential 1 - exp(-t / tau), tau = -T / ln(1 - a)
    tau = ForceSensorPipeline.first_order_time_constant_s(a, T)
    np.testing.assert_allclose(ys, 1.0 - np.exp(-j * T / tau), atol=1e-12)


def test_first_order_starts_at_rest_on_the_first_reading():
    p = pipeline(lowpass="first-order", filter_coefficient=0.1)
    ys = [p.process(4.0, k * T) for k in range(20)]
    assert ys == pytest.approx([4.0] * 20, abs=1e-12)


@pytest.mark.parametrize(("order", "cutoff"), [(1, 10.0), (2, 20.0), (4, 30.0)])
def test_butterworth_dc_gain_and_cutoff(order, cutoff):
    b, a = butterworth_coefficients(order, cutoff, T)
    w, h = signal.freqz(b, a, worN=[0.0, cutoff], fs=1.0 / T)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-9)
    assert abs(h[1]) == pytest.approx(1.0 / math.sqrt(2.0), abs=1e-9)
    # the per-sample filter gives the same amplitude on a sine at the cut-off (steady state)
    f = IIRFilter(b, a)
    f.reset(0.0)
    t = np.arange(4000) * T
    x = np.sin(2 * math.pi * cutoff * t)
    y = np.array([f.step(float(v)) for v in x])
    tail = y[2000:]
    assert np.max(np.abs(tail)) == pytest.approx(1.0 / math.sqrt(2.0), rel=2e-3)  # sampled peak


def test_iir_filter_is_scipys_lfilter_from_steady_state():
    b, a = butterworth_coefficients(3, 15.0, T)
    x = np.random.default_rng(3).normal(size=500) + 2.0
    f = IIRFilter(b, a)
    f.reset(float(x[0]))
    ours = np.array([f.step(float(v)) for v in x])
    ref, _ = signal.lfilter(b, a, x, zi=signal.lfilter_zi(b, a) * x[0])
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)


def test_quantisation_rounds_to_the_resolution():
    r = 0.05
    p = pipeline(resolution_n=r)
    xs = np.random.default_rng(5).uniform(-20, 20, size=500)
    ys = np.array([p.process(float(x), 0.0) for x in xs])
    steps = ys / r
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.max(np.abs(ys - xs)) <= r / 2 + 1e-12
    assert p.process(0.024, 0.0) == 0.0 and p.process(0.026, 0.0) == pytest.approx(0.05)


def test_bias_and_drift():
    p = pipeline(bias_n=1.5, bias_drift_n_per_s=-0.2)
    for k in range(10):
        t = k * 0.5
        assert p.process(2.0, t) == pytest.approx(2.0 + 1.5 - 0.2 * t, abs=1e-12)


def test_tare_removes_the_bias_and_the_rest_reading():
    p = ForceSensorPipeline(SensorParams(bias_n=3.0, tare=True), T)
    p.reset(0.7)  # the reading at rest (e.g. a tool weight residue)
    assert p.process(0.7, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert p.process(10.7, T) == pytest.approx(10.0, abs=1e-12)


def _short(path, **sensor) -> object:
    overrides = {"timing.duration_s": 0.6, "timing.contact_stage_s": 0.3}
    overrides.update({f"sensor.{key}": value for key, value in sensor.items()})
    return load_scenario(path, overrides)


def _observed(sc, u_of_f) -> np.ndarray:
    ep = Episode(sc)
    while not ep.done:
        obs = ep.observe()
        ep.step(u_of_f(obs.f_obs))
    return ep.traces["f_obs"][: ep.k]


def test_tare_in_a_run_removes_a_bias():
    from fuzzy_foaic.assets import scenarios_dir

    path = str(scenarios_dir() / "onedof-constant.toml")

    def law(f):  # a simple closed loop on the observed force: the runs are equal if f_obs is
        return 0.004 + 2e-4 * (10.0 - f)

    base = _observed(_short(path), law)
    biased = _observed(_short(path, bias_n=4.0), law)
    tared = _observed(_short(path, bias_n=4.0, tare=True), law)
    assert biased[0] == pytest.approx(base[0] + 4.0, abs=1e-9)
    np.testing.assert_allclose(tared, base, atol=1e-8)
    assert np.max(np.abs(biased - base)) > 1.0


def test_default_scenarios_skip_the_pipeline():
    from fuzzy_foaic.assets import scenarios_dir

    sc = load_scenario(scenarios_dir() / "puma560-constant.toml")
    assert sc.sensor == dataclasses.replace(SensorParams(), noise_std_n=sc.sensor.noise_std_n)
    assert Episode(_short(scenarios_dir() / "puma560-constant.toml"))._sensor is None


def test_bad_sensor_values_name_the_field():
    from fuzzy_foaic.assets import scenarios_dir

    sc = load_scenario(scenarios_dir() / "onedof-constant.toml")
    with pytest.raises(ScenarioError, match=r"sensor\.cutoff_hz = 200.0 .*\(0, 125\) Hz"):
        _short(scenarios_dir() / "onedof-constant.toml", lowpass="butterworth", cutoff_hz=200.0)
    with pytest.raises(ScenarioError, match=r"sensor\.lowpass"):
        with_override(sc, "sensor.lowpass", "kalman")
    with pytest.raises(ScenarioError, match=r"sensor\.delay_samples"):
        with_override(sc, "sensor.delay_samples", -1)
