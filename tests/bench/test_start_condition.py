"""The start condition (``plant.start_offset_m``, ``plant.approach``, ``plant.approach_speed_m_s``):
its validation, today's runs unchanged at 0, a step start against the inner loop's closed-form
response, a ramp at its speed, the arms' start pose, the guarded approach (its handover at the
threshold, the strategy from its reset state, the metrics from the handover, the windup it
prevents), and both engines bit for bit."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from fuzzy_foaic.bench.batch import run_lockstep
from fuzzy_foaic.bench.loop import Episode, run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.bench.runner import default_scenarios
from fuzzy_foaic.scenario import ScenarioError, load_scenario, with_override

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _scenario(name: str, **keys) -> object:
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    for key, value in keys.items():
        sc = with_override(sc, key.replace("__", "."), value)
    return sc


def _drive(sc, u: float = 0.0) -> dict[str, np.ndarray]:
    """An episode driven with a constant offset ``u`` [m] (no strategy: the reference alone)."""
    ep = Episode(sc)
    ep.observe()
    while not ep.step(u):
        ep.observe()
    return ep.traces


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("plant.start_offset_m", -0.001, "plant.start_offset_m = -0.001 is out of range: allowed [0, 0.1]"),
        ("plant.start_offset_m", 0.2, "plant.start_offset_m = 0.2 is out of range: allowed [0, 0.1]"),
        ("plant.approach", "jump", "plant.approach = 'jump' is not allowed: choose one of 'step', 'ramp', 'guarded'"),
        ("plant.contact_threshold_n", 0.0, "plant.contact_threshold_n = 0.0 is out of range: allowed (0, 1000)"),
        ("plant.approach_speed_m_s", 0.0, "plant.approach_speed_m_s = 0.0 is out of range: allowed (0, 1]"),
        ("plant.approach_speed_m_s", 2.0, "plant.approach_speed_m_s = 2.0 is out of range: allowed (0, 1]"),
    ],
)
def test_the_start_keys_are_checked_in_one_line(key, value, message):
    sc = load_scenario(SCENARIOS / "onedof-constant.toml")
    with pytest.raises(ScenarioError) as err:
        with_override(sc, key, value)
    assert str(err.value) == message and "\n" not in str(err.value)


def test_a_start_beyond_the_workspace_bound_is_refused():
    """The tip would start farther from the surface than ``plant.max_excursion_m`` (a runaway at t = 0)."""
    sc = _scenario("onedof-constant", plant__max_excursion_m=0.01)
    with pytest.raises(ScenarioError, match=r"plant.max_excursion_m = 0.01: the tip starts 0.012 m from the surface"):
        with_override(sc, "plant.start_offset_m", 0.01)


def test_the_cli_names_a_bad_start_key_and_exits_2(capsys):
    from fuzzy_foaic.cli import main

    assert main(["run", "onedof-constant", "--strategy", "io-ic", "--set", "plant.approach=glide"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "plant.approach" in err and "'step', 'ramp'" in err and "\n" not in err


def _fingerprint(result) -> str:
    h = hashlib.sha256(repr(sorted((k, v) for k, v in result.metrics.items() if k not in ("wall_time_s", "real_time_factor"))).encode())
    for name in sorted(result.traces):
        h.update(name.encode() + np.ascontiguousarray(result.traces[name]).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("path", default_scenarios(), ids=lambda p: Path(p).stem)
def test_a_zero_start_offset_is_today_s_run_bit_for_bit(path):
    """Every default scenario, a short run (0.3 s: the approach, the first contact and the start of
    tracking): the keys absent, ``start_offset_m = 0`` given, and a ``ramp`` of no length are the same
    run, every trace and metric equal. (Against the code before the keys existed: the same, checked
    over every default scenario with io-aic and fuzzy-fo-aic when they were added.)"""
    sc = load_scenario(path)
    sc = with_override(with_override(sc, "timing.contact_stage_s", 0.15), "timing.duration_s", 0.3)
    absent = run(RunSpec("x", "fuzzy-fo-aic", sc))
    zero = run(RunSpec("x", "fuzzy-fo-aic", with_override(sc, "plant.start_offset_m", 0.0)))
    ramp = with_override(with_override(sc, "plant.approach", "ramp"), "plant.approach_speed_m_s", 0.02)
    assert "start_offset_m" not in sc.raw.get("plant", {})
    assert _fingerprint(absent) == _fingerprint(zero) == _fingerprint(run(RunSpec("x", "fuzzy-fo-aic", ramp)))
    assert absent.traces["x"][0] == pytest.approx(sc.surface.location_error_m, abs=2e-6)  # at rest at x_r


def _sampled_step(d: float, kp: float, kd: float, period: float, h: float, n: int) -> tuple[np.ndarray, float, float]:
    """The inner loop's step response in closed form: the distance ``e_k`` still to go at ``t = k T``.

    Computed torque on an exact model makes the 1-DOF a double integrator driven by
    ``a = -kp e - kd e'``, the acceleration held for the period ``T`` (a step of the reference:
    ``v_ref = a_ref = 0``). Over the period, MuJoCo's ``T / h`` semi-implicit Euler substeps move it
    by ``T e' + a T (T + h) / 2`` (``a T^2 / 2`` exactly as ``h -> 0``: the zero-order-hold response
    of the continuous loop ``e'' + kd e' + kp e = 0``), and the tip MuJoCo reports is its position
    one substep back, ``e - h e'`` (the kinematics come before the last substep's integration). So
    ``s_(k+1) = A s_k`` with ``A = [[1 - kp c, T - kd c], [-kp T, 1 - kd T]]``, ``c = T (T + h) / 2``,
    and the observation ``e_k - h e'_k`` (``e_0 = d``, at rest). Returns the observations and the
    largest ``|e'|`` and ``|a|`` along the way."""
    c = period * (period + h) / 2.0
    a_mat = np.array([[1.0 - kp * c, period - kd * c], [-kp * period, 1.0 - kd * period]])
    s = np.array([d, 0.0])
    out, vmax, amax = [], 0.0, 0.0
    for _ in range(n):
        out.append(s[0] - h * s[1])
        vmax, amax = max(vmax, abs(s[1])), max(amax, abs(kp * s[0] + kd * s[1]))
        s = a_mat @ s
    return np.array(out), vmax, amax


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_a_step_start_follows_the_inner_loop_s_closed_form_response(h):
    """The 1-DOF starts 5 mm behind ``x_r`` (far from the surface: no contact), the reference a step to
    ``x_r``: the tip follows the sampled closed loop of :func:`_sampled_step` (an exact model:
    ``model_mass_scale = 1``, no Coulomb friction, the joint damping compensated). The residual left
    is the compensation's (``D v`` held for the period against the damping of the moving slider:
    ``c |dv| T^2 / m`` ~ 1.5e-5 m with ``c`` = 1.2 N s/m, ``|dv|`` <= 0.8 m/s); and against the
    zero-order-hold response (``h -> 0``) the difference is of the physics step's order,
    below ``h (max|e'| + T max|a| / 2)``."""
    d = 0.005
    sc = _scenario(
        "onedof-constant", surface__location_error_m=-0.05, plant__model_mass_scale=1.0,
        plant__coulomb_friction_scale=0.0, plant__compensate_joint_damping=True, plant__start_offset_m=d,
        timing__physics_dt_s=h, timing__contact_stage_s=0.1, timing__duration_s=0.2,
        plant__contact_lost_max_fraction=1.0,  # it never touches, on purpose: no contact-loss stop
    )  # fmt: skip
    tr = _drive(sc)
    assert np.all(tr["f_e"] == 0.0)  # never touched
    e = sc.surface.location_error_m - tr["x"]  # still to go
    period, kp, kd = sc.timing.period_s, sc.plant.kp, sc.plant.kd
    model, vmax, amax = _sampled_step(d, kp, kd, period, h, len(e))
    assert e[0] == pytest.approx(d, abs=1e-12)  # at rest, d behind x_r
    assert np.max(np.abs(e - model)) < 2e-5
    zoh, _, _ = _sampled_step(d, kp, kd, period, 0.0, len(e))
    assert np.max(np.abs(e - zoh)) < h * (vmax + period * amax / 2.0)
    assert abs(e[-1]) < 1e-6  # arrived: critically damped (kd = 2 sqrt(kp)), 0.2 s is 40 / omega_n


def test_a_ramp_arrives_at_the_set_speed():
    """A ramp of 8 mm at 20 mm/s towards a reference 1 mm inside the surface (``u`` = 3 mm past
    ``x_r`` = -2 mm): the tip moves at 20 mm/s (computed torque + PD with the reference's velocity
    fed forward tracks a ramp without a lag on an exact model) once the transient of ``u``'s step at
    t = 0 has died out, touches when the ramp crosses the surface, and comes to rest at the reference."""
    d, v, u = 0.008, 0.02, 0.003
    sc = _scenario(
        "onedof-constant", plant__model_mass_scale=1.0, plant__coulomb_friction_scale=0.0,
        plant__compensate_joint_damping=True, plant__start_offset_m=d, plant__approach="ramp",
        plant__approach_speed_m_s=v, timing__contact_stage_s=0.5, timing__duration_s=1.0,
    )  # fmt: skip
    tr = _drive(sc, u)
    t, x, period = tr["t"], tr["x"], sc.timing.period_s
    x_r = sc.surface.location_error_m
    assert np.allclose(tr["x_c"], x_r + u - np.maximum(0.0, d - v * t), rtol=0, atol=1e-15)
    crossing = (d - (x_r + u)) / v  # the reference reaches the true surface (x = 0)
    touch = float(t[np.nonzero(tr["f_e"] > 0.0)[0][0]])
    assert abs(touch - crossing) <= 2 * period
    moving = (t > 0.15) & (t < crossing - 0.01)  # after the transient of u's step at t = 0, before the contact
    speed = np.diff(x)[moving[1:]] / period
    assert speed == pytest.approx(np.full(speed.size, v), rel=1e-3)
    # at rest at the reference, less the PD's give under the surface's push: f / (m kp), f <= 5 N
    assert x[-1] == pytest.approx(x_r + u, abs=5.0 / sc.plant.kp)


@pytest.mark.parametrize("name", ["puma560-constant", "ur5-constant", "panda-cylinder-constant"])
def test_an_arm_starts_behind_x_r_at_rest(name):
    """The arms (the 6-DOF start shared by the PUMA 560, UR5 and Panda; a workpiece too): the tip
    starts ``start_offset_m`` farther behind than today's start at ``x_r``, along the normal (the
    IK's start poses: to a few um on the workpiece, whose depth is the true curved one)."""
    sc = _scenario(name, timing__contact_stage_s=0.02, timing__duration_s=0.04)
    today = run(RunSpec("x", "io-ic", sc)).traces
    tr = run(RunSpec("x", "io-ic", with_override(sc, "plant.start_offset_m", 0.004))).traces
    assert tr["x"][0] - today["x"][0] == pytest.approx(-0.004, abs=5e-6)
    assert tr["x_c"][0] - tr["u"][0] == sc.surface.location_error_m  # a step: the reference is x_r from t = 0


def test_start_conditions_give_the_same_runs_in_both_engines():
    """Steps and ramps from behind ``x_r``, on the 1-DOF and the arms (a flat wall and a workpiece),
    batched together with today's start: every world equals its single run, bit for bit."""
    specs = []
    for name, keys in (
        ("onedof-constant", {"plant.start_offset_m": 0.006}),
        ("onedof-constant", {"plant.start_offset_m": 0.006, "plant.approach": "ramp", "plant.approach_speed_m_s": 0.03}),
        ("onedof-sine", {}),
        ("puma560-constant", {"plant.start_offset_m": 0.003, "plant.approach": "ramp", "plant.approach_speed_m_s": 0.02}),
        ("puma560-constant", {"plant.start_offset_m": 0.003}),
        ("ur5-cylinder-constant", {"plant.start_offset_m": 0.002, "plant.approach": "ramp", "plant.approach_speed_m_s": 0.01}),
    ):
        sc = _scenario(name, timing__contact_stage_s=0.3, timing__duration_s=0.6)
        for key, value in keys.items():
            sc = with_override(sc, key, value)
        specs += [RunSpec(f"{name}-{s}-{len(specs)}", s, sc) for s in ("io-aic", "fuzzy-fo-aic")]
    from test_batch_engine import assert_same

    for spec, batched in zip(specs, run_lockstep(specs)):
        assert_same(run(spec), batched)


# ----------------------------------------------------------------------------- the guarded approach


def _guarded(name: str = "onedof-constant", **keys):
    base = {"plant__start_offset_m": 0.005, "plant__approach": "guarded", "plant__approach_speed_m_s": 0.02,
            "plant__contact_threshold_n": 3.0, "timing__contact_stage_s": 0.5, "timing__duration_s": 1.2}
    return _scenario(name, **{**base, **keys})


@pytest.mark.parametrize("strategy", ["io-ic", "fuzzy-fo-aic"])
def test_a_guarded_approach_hands_over_at_the_threshold_from_the_reset_state(strategy):
    """Before the first period whose measured force exceeds ``plant.contact_threshold_n`` the
    command is the approach ``x_s + v k T`` and the offset 0; from it on the offset adds to the
    approach's reference there (no jump), and equals, bit for bit, that of a fresh strategy fed the
    same observations from the handover on: it starts from its reset state then."""
    from fuzzy_foaic.bench.construct import build_strategy

    sc = _guarded(sensor__noise_std_n=0.1)
    tr = run(RunSpec("x", strategy, sc)).traces
    period, v = sc.timing.period_s, sc.plant.approach_speed_m_s
    x_s = sc.surface.location_error_m - sc.plant.start_offset_m
    above = np.nonzero(tr["f_obs"] > sc.plant.contact_threshold_n)[0]
    k_h = int(above[0])
    assert 0 < k_h < tr["t"].size - 1 and np.all(tr["f_obs"][:k_h] <= 3.0)
    k = np.arange(tr["t"].size)
    assert np.array_equal(tr["u"][:k_h], np.zeros(k_h))
    assert np.array_equal(tr["x_c"][:k_h], x_s + v * (k[:k_h] * period))
    assert np.allclose(tr["x_c"][k_h:] - tr["u"][k_h:], x_s + v * (k_h * period), rtol=0, atol=1e-15)
    # the reference does not jump: one more period of the approach, the law's first offset added to it
    assert abs(tr["x_c"][k_h] - tr["u"][k_h] - tr["x_c"][k_h - 1] - v * period) < 1e-15
    fresh = build_strategy(strategy, sc).strategy
    fresh.reset()
    u = [fresh.step(float(f), float(d)) for f, d in zip(tr["f_obs"][k_h:], tr["f_d"][k_h:])]
    assert np.array_equal(np.array(u), tr["u"][k_h:])


def test_the_contact_stage_and_the_metrics_count_from_the_handover():
    """A sine force profile: ``f_d`` follows ``tau = (k - k_h) T``, and the metrics are those of the
    traces from the handover on, their clock starting at 0 (compute_metrics over them)."""
    from fuzzy_foaic.bench.metrics import compute_metrics

    sc = _guarded("onedof-sine", timing__duration_s=1.5)
    result = run(RunSpec("x", "io-aic", sc))
    tr, period = result.traces, sc.timing.period_s
    k_h = int(np.nonzero(tr["f_obs"] > 3.0)[0][0])
    tau = np.arange(tr["t"].size - k_h) * period
    assert np.array_equal(tr["f_d"][k_h:], [sc.desired_force(float(x)) for x in tau])
    assert np.all(tr["f_d"][:k_h] == sc.desired_force(0.0))
    want = compute_metrics(tau, tr["f_e"][k_h:], tr["f_d"][k_h:], sc.timing.contact_stage_s, True, 0.0,
                           float(tau[-1]), period_s=period)
    for key in ("contact_time_s", "peak_force_n", "overshoot_pct", "rms_error_pct", "max_error_pct", "contact_lost_s"):
        assert result.metrics[key] == want[key], key
    assert result.metrics["contact_time_s"] == 0.0  # the handover is a contact


def test_a_guarded_approach_keeps_an_integrating_law_from_winding_up():
    """The 1-DOF constant case from 10 mm behind the estimated surface at 20 mm/s: on a ramp the
    force law integrates the whole approach's error and Fuzzy-FO-AIC runs away into the surface;
    guarded, it meets the surface from its reset state and tracks: bounded, within the limits,
    its peak below twice f_d."""
    keys = {"plant.start_offset_m": 0.01, "plant.approach_speed_m_s": 0.02}
    ramp = load_scenario(SCENARIOS / "onedof-constant.toml")
    for key, value in keys.items():
        ramp = with_override(ramp, key, value)
    ramped = run(RunSpec("x", "fuzzy-fo-aic", with_override(ramp, "plant.approach", "ramp")))
    assert not ramped.metrics["stable"] and ramped.stop_reason.startswith("runaway")
    guarded = run(RunSpec("x", "fuzzy-fo-aic", with_override(ramp, "plant.approach", "guarded")))
    f_d = ramp.force.magnitude_n
    assert guarded.metrics["stable"] and guarded.stop_reason is None
    assert guarded.metrics["peak_force_n"] < 2 * f_d
    assert np.max(np.abs(guarded.traces["x"])) < 10 * f_d / ramp.surface.stiffness_n_per_m  # no runaway
    assert guarded.metrics["rms_error_pct"] < 5.0


def test_a_guarded_approach_gives_the_same_runs_alone_and_in_a_batch():
    """Guarded worlds (the 1-DOF with noise, a sine, the PUMA 560, a plug-in) batched with step and
    ramp worlds and alone: every world equals its single run, bit for bit."""
    import sys

    from test_batch_engine import EXAMPLE, assert_same
    sys.path.insert(0, str(EXAMPLE))
    try:
        specs = []
        for name, keys in (
            ("onedof-constant", {"sensor__noise_std_n": 0.1}),
            ("onedof-sine", {"plant__contact_threshold_n": 1.0}),
            ("puma560-constant", {"plant__start_offset_m": 0.002, "timing__contact_stage_s": 0.2,
                                  "timing__duration_s": 0.6}),
        ):
            sc = _guarded(name, **keys)
            specs += [RunSpec(f"{name}-{s}", s, sc) for s in ("io-aic", "fuzzy-fo-aic")]
        specs.append(RunSpec("pi", "pi_force_control:PIForceControl", _guarded()))
        short = {"plant__start_offset_m": 0.004, "timing__contact_stage_s": 0.4, "timing__duration_s": 0.8}
        specs.append(RunSpec("step", "fo-aic", _scenario("onedof-constant", **short)))
        specs.append(RunSpec("ramp", "io-ic", _scenario("onedof-constant", plant__approach="ramp", **short)))
        together = run_lockstep(specs)
        for spec, batched in zip(specs, together):
            single = run(spec)
            assert_same(single, batched)
            if spec.scenario.plant.approach == "guarded":
                assert_same(single, run_lockstep([spec])[0])
    finally:
        sys.path.remove(str(EXAMPLE))
