"""The loop, the metrics and the bench: determinism, divergence, result files."""

import json

import numpy as np
import pytest
from conftest import SAFETY_S

from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.metrics import compute_metrics
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.bench.results import write_atomic
from fuzzy_foaic.bench.runner import plan, run_bench
from fuzzy_foaic.control.registry import builtin_names
from fuzzy_foaic.scenario import load_scenario

SHORT = {"timing.duration_s": 1.5, "timing.contact_stage_s": 0.5}


def _timing_free(metrics):
    return {k: v for k, v in metrics.items() if k not in ("wall_time_s", "real_time_factor")}


def test_same_scenario_and_seed_give_identical_results():
    sc = load_scenario("scenarios/onedof-sine.toml", {**SHORT, "sensor.noise_std_n": 0.2})
    a = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", sc))
    b = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", sc))
    assert _timing_free(a.metrics) == _timing_free(b.metrics)
    for name in a.traces:
        np.testing.assert_array_equal(a.traces[name], b.traces[name])
    # the seed is what makes the noise: another seed, another trace
    other = load_scenario("scenarios/onedof-sine.toml", {**SHORT, "sensor.noise_std_n": 0.2, "scenario.seed": 1})
    c = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", other))
    assert not np.array_equal(a.traces["f_obs"], c.traces["f_obs"])


def test_bench_in_a_pool_equals_the_serial_bench(tmp_path):
    scenarios = [load_scenario(f"scenarios/onedof-{p}.toml", SHORT) for p in ("constant", "slope")]
    specs = plan(scenarios, None)
    serial = run_bench(specs, None, jobs=1)
    pooled = run_bench(specs, tmp_path, jobs=2)
    assert [r["label"] for r in pooled] == [r["label"] for r in serial] == builtin_names() * 2
    for a, b in zip(serial, pooled):
        assert _timing_free(a["metrics"]) == _timing_free(b["metrics"])
    doc = json.loads((tmp_path / "results.json").read_text())
    assert len(doc["runs"]) == 12
    table = (tmp_path / "table.md").read_text()
    assert "### onedof-constant" in table and "| fuzzy-fo-aic |" in table
    csv_lines = (tmp_path / "results.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 13 and csv_lines[0].startswith("plant,scenario,strategy,label,contact_time_s")


def test_smoke_bench_every_strategy_is_stable_and_presses():
    sc = load_scenario("scenarios/onedof-constant.toml", SHORT)
    for rec in run_bench(plan([sc], None), None, jobs=2):
        m = rec["metrics"]
        assert m["stable"], rec["label"]
        assert m["contact_time_s"] is not None and m["contact_time_s"] < 0.2
        assert m["peak_force_n"] > 5.0


def test_adaptive_strategies_track_better_than_impedance_in_the_mujoco_loop():
    sc = load_scenario("scenarios/onedof-constant.toml", {"timing.duration_s": 3.0})
    rms = {n: run(RunSpec(n, n, sc)).metrics["rms_error_n"] for n in ("io-ic", "fo-aic", "fuzzy-fo-aic")}
    # Hogan's law keeps a steady error of k_d / (k_d + k_e) of f_d plus the location error's share
    assert rms["fo-aic"] < 0.2 * rms["io-ic"]
    assert rms["fuzzy-fo-aic"] < 0.2 * rms["io-ic"]


def test_divergence_stops_the_run_and_the_bench_goes_on(tmp_path):
    good = load_scenario("scenarios/onedof-constant.toml", SHORT)
    # a position loop of 450 rad/s sampled at 4 ms is unstable (w T = 1.8)
    bad = load_scenario("scenarios/onedof-constant.toml", {**SHORT, "plant.kp": 2e5, "plant.kd": 900.0})
    specs = [RunSpec("io-aic", "io-aic", bad), RunSpec("io-ic", "io-ic", good)]
    recs = run_bench(specs, tmp_path, jobs=1)
    assert recs[0]["metrics"]["stable"] is False
    assert recs[1]["metrics"]["stable"] is True
    r = run(specs[0])
    assert len(r.traces["t"]) < good.timing.steps + 1
    # the oscillation grows until the tip leaves the workspace bound (or the torque or state blows up)
    assert r.stop_reason.split(":")[0] in ("runaway", "torque_limit", "diverged"), r.stop_reason
    assert json.loads((tmp_path / "results.json").read_text())["runs"][0]["metrics"]["stable"] is False


def test_interrupted_bench_keeps_finished_runs_in_whole_files(tmp_path):
    sc = load_scenario("scenarios/onedof-constant.toml", SHORT)
    specs = plan([sc], None)
    seen = []

    def interrupt_after_two(rec):
        seen.append(rec)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_bench(specs, tmp_path, jobs=1, on_record=interrupt_after_two)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert 1 <= len(doc["runs"]) <= 2
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_write_atomic_replaces_whole_file(tmp_path):
    p = tmp_path / "x.json"
    write_atomic(p, "old")
    write_atomic(p, "new")
    assert p.read_text() == "new"
    assert [q.name for q in tmp_path.iterdir()] == ["x.json"]


def test_metrics_on_a_known_signal():
    t = np.arange(0, 5.0, 0.004)
    f_d = np.full_like(t, 10.0)
    # contact at 0.1 s, overshoot to 12 N at 0.2 s, then exactly 10 N from 0.5 s, a 1 N bump at 3 s
    f_e = np.where(t < 0.1, 0.0, 10.0)
    f_e[(t >= 0.2) & (t < 0.204)] = 12.0
    f_e[(t >= 0.1) & (t < 0.5) & (f_e == 10.0)] = 9.0
    f_e[(t >= 3.0) & (t < 3.004)] = 11.0
    m = compute_metrics(t, f_e, f_d, contact_stage_s=1.0, stable=True, wall_time_s=0.5, duration_s=5.0)
    assert m["contact_time_s"] == pytest.approx(0.1)
    assert m["peak_force_n"] == pytest.approx(12.0)
    assert m["overshoot_pct"] == pytest.approx(20.0)
    assert m["settling_time_s"] == pytest.approx(3.004)
    n_track = np.count_nonzero(t >= 1.0)
    assert m["rms_error_n"] == pytest.approx(np.sqrt(1.0 / n_track))
    assert m["max_abs_error_n"] == pytest.approx(1.0)
    assert m["rms_error_pct"] == pytest.approx(10.0 * np.sqrt(1.0 / n_track))
    assert m["max_error_pct"] == pytest.approx(10.0)
    assert m["real_time_factor"] == pytest.approx(10.0)
    never = compute_metrics(t, f_e * 0.5, f_d, 1.0, True, 1.0, 5.0)
    assert never["settling_time_s"] is None and never["overshoot_pct"] == 0.0


def test_overshoot_settled_pct_on_a_hand_computed_trace():
    """The contact stage's peak over the force it settles to: the mean f_e over its last 0.2 s."""
    k = np.arange(500)
    t = k * 0.004  # contact stage: k < 250 (t < 1 s); the settled window: 200 <= k < 250
    f_d = np.full(t.size, 10.0)
    f_e = np.where(k < 25, 0.0, 8.0)
    f_e[50] = 12.0  # the peak
    f_e[225:] = 8.5  # the window: 25 samples of 8 N, 25 of 8.5 N: f_s = 8.25 N
    m = compute_metrics(t, f_e, f_d, contact_stage_s=1.0, stable=True, wall_time_s=1.0, duration_s=2.0)
    assert m["overshoot_pct"] == pytest.approx(20.0)  # (12 - 10) / 10
    assert m["overshoot_settled_pct"] == pytest.approx(100.0 * (12.0 - 8.25) / 8.25, rel=1e-12)
    below = np.where(k < 25, 0.0, 8.0 - 4.0 * np.exp(-(k - 25) / 10.0))  # a rise from below to 8 N
    assert 7.999 < below[200] < 8.0 and np.all(np.diff(below[25:250]) > 0.0)  # its peak: the stage's last sample
    rise = compute_metrics(t, below, f_d, 1.0, True, 1.0, 2.0)["overshoot_settled_pct"]
    assert rise == pytest.approx(100.0 * (below[249] - below[200:250].mean()) / below[200:250].mean(), rel=1e-12)
    assert 0.0 < rise < 1e-6  # an overdamped rise: no overshoot over the settled force
    lost = f_e.copy()
    lost[200:250] = 0.0  # no contact force at the stage's end: no settled force
    assert compute_metrics(t, lost, f_d, 1.0, True, 1.0, 2.0)["overshoot_settled_pct"] is None
    # a run that stopped inside the contact stage has no settled force either
    assert compute_metrics(t[:240], f_e[:240], f_d[:240], 1.0, False, 1.0, 2.0)["overshoot_settled_pct"] is None


def test_the_metrics_registry_declares_each_metric_once_and_every_reader_takes_it():
    """Each metric is declared once, its unit matching its name's suffix, and the study's columns,
    the tuning objective's names and the metrics a protocol may score are the registry's."""
    from fuzzy_foaic.bench.metrics import MACHINE, METRIC_NAMES, METRICS, SCORES, metric
    from fuzzy_foaic.evaluate.protocol import SCORE_METRICS
    from fuzzy_foaic.study.columns import RESULT_METRICS
    from fuzzy_foaic.tune.objective import METRICS as OBJECTIVE_METRICS

    suffix_units = {"_s": "s", "_n": "N", "_pct": "%", "_m": "m", "_deg": "deg"}
    assert METRIC_NAMES == tuple(METRICS)
    for name, m in METRICS.items():
        assert m.name == name and m.doc and m.lower_is_better in (True, False, None), name
        unit = next((u for suffix, u in suffix_units.items() if name.endswith(suffix)), "")
        assert m.unit == unit, name
    assert SCORES == tuple(n for n, m in METRICS.items() if m.lower_is_better is True) and SCORE_METRICS == SCORES
    assert MACHINE == ("wall_time_s", "real_time_factor")
    assert RESULT_METRICS == OBJECTIVE_METRICS == tuple(n for n in METRIC_NAMES if n not in (*MACHINE, "stable"))
    with pytest.raises(ValueError, match="metric 'rms_error_n' is registered already"):
        metric("rms_error_n", "N", True)(lambda record: 0.0)


def test_cli_reports_divergence_in_one_line_and_keeps_the_files(tmp_path, capsys):
    from fuzzy_foaic.cli import main

    out = tmp_path / "o"
    args = ["run", "onedof-constant", "--strategy", "io-aic", "--strategy", "io-ic", "--out", str(out)]
    sets = ["--set", "timing.duration_s=1.5", "--set", "timing.contact_stage_s=0.5"]
    code = main(args + sets + ["--set", "plant.kp=2e5", "--set", "plant.kd=900.0"])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert err.startswith("error: 2 of 2 runs failed") and "\n" not in err
    doc = json.loads((out / "results.json").read_text())
    assert [r["metrics"]["stable"] for r in doc["runs"]] == [False, False]
    assert doc["runs"][0]["stop_reason"]


def test_force_limit_stops_the_run_naming_the_key():
    # f_d = 10 N is below the limit, the contact-stage overshoot (about 14 %, 11.4 N) is not
    sc = load_scenario("scenarios/onedof-constant.toml", {**SHORT, "plant.force_limit_n": 10.5})
    r = run(RunSpec("io-aic", "io-aic", sc))
    assert not r.metrics["stable"]
    assert r.stop_reason.startswith("force_limit: ") and "plant.force_limit_n = 10.5 N" in r.stop_reason
    assert abs(r.traces["f_e"][-1]) > 10.5


def test_python_dash_m_is_the_cli():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "fuzzy_foaic", "list"], capture_output=True, text=True, timeout=SAFETY_S)
    assert proc.returncode == 0 and "fuzzy-fo-aic" in proc.stdout


def test_missing_model_file_is_a_clear_error(monkeypatch, tmp_path):
    from fuzzy_foaic.plants import make_plant, models
    from fuzzy_foaic.scenario import ScenarioError

    monkeypatch.setattr(models, "models_dir", lambda: tmp_path)
    with pytest.raises(ScenarioError, match="plant.model: model file .*onedof.xml not found"):
        make_plant(load_scenario("scenarios/onedof-constant.toml"))


def test_metrics_converge_at_first_order_in_the_physics_step():
    """MuJoCo's implicitfast step is first order: halving the physics step halves a metric's
    error, so successive differences at 1, 0.5 and 0.25 ms shrink by 2 (+ O(h): the next halving,
    to 0.125 ms, gives 2.01 for the peak force, 2.06 for the rms error; 2 +- 0.3 allowed). The
    1-DOF with IO-AIC, the strategy whose impact peak moves most with the step (docs/open-points.md, 22)."""
    metrics = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        scenario = load_scenario("scenarios/onedof-sine.toml", {"timing.physics_dt_s": dt})
        metrics.append(run(RunSpec("io-aic", "io-aic", scenario)).metrics)
    for name in ("peak_force_n", "rms_error_n"):
        coarse, mid, fine = (m[name] for m in metrics)
        assert (coarse - mid) / (mid - fine) == pytest.approx(2.0, abs=0.3), name
