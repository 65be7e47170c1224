"""Fault tolerance: crashed, killed and interrupted workers, broken files and loaders, each failure
reproduced and shown handled.

Signals and killed processes use real processes (``python -m fuzzy_foaic``), each
bounded by a timeout; the loader is fuzzed with hypothesis.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import SAFETY_S, cli, one_error_line
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.metrics import compute_metrics
from fuzzy_foaic.bench.records import STOP_REASONS, RunSpec
from fuzzy_foaic.bench.results import OutputError
from fuzzy_foaic.bench.runner import WorkerPool, plan, run_bench
from fuzzy_foaic.cli import main
from fuzzy_foaic.control.registry import StrategyError
from fuzzy_foaic.scenario import ScenarioError, load_scenario, parse_override, schema

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "onedof-constant.toml"
SHORT = {"timing.duration_s": 1.5, "timing.contact_stage_s": 0.5}
LINUX = sys.platform.startswith("linux")


# ----------------------------------------------------------------------------- signals, orphans

# runs long enough (about 1.3 s each on a 2-core machine) that the bench is mid-way when signalled
LONG_BENCH = ["bench", "onedof-constant", "onedof-sine", "--jobs", "2", "--set", "timing.duration_s=60"]


def _children(pid: int) -> list[int]:
    out = []
    for f in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            out += [int(x) for x in Path(f).read_text().split()]
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for a reaper counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "fuzzy_foaic", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, so the test can signal the whole group
    )


def _wait_for_workers(proc: subprocess.Popen, n: int, timeout: float = SAFETY_S) -> list[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        kids = _children(proc.pid)
        if len(kids) >= n:
            return kids
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    proc.kill()
    pytest.fail("the bench never started its workers")


def _wait_gone(pids: list[int], timeout: float) -> list[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and any(_alive(p) for p in pids):
        time.sleep(0.02)
    return [p for p in pids if _alive(p)]


@pytest.mark.skipif(not LINUX, reason="reads the process tree from /proc")
@pytest.mark.parametrize(
    "sig, group, status",
    [
        (signal.SIGINT, False, 130),
        (signal.SIGINT, True, 130),
        (signal.SIGTERM, False, 143),
        (signal.SIGTERM, True, 143),
    ],
    ids=["int-parent", "int-group", "term-parent", "term-group"],
)
def test_signal_stops_the_bench_at_once_and_keeps_finished_runs(tmp_path, sig, group, status):
    out = tmp_path / "out"
    proc = _start([*LONG_BENCH, "--out", str(out)], tmp_path)
    workers = _wait_for_workers(proc, 2)
    time.sleep(1.0)  # a run or two finish, the others are running or queued
    if group:
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)
    try:
        _, err = proc.communicate(timeout=SAFETY_S)  # the issue saw it hang here
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the bench did not end after the signal")
    assert proc.returncode == status
    name = signal.Signals(sig).name
    assert err.strip().startswith(f"interrupted ({name}): {out / 'results.json'} keeps the "), err
    assert "of 12 runs" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert _wait_gone(workers, SAFETY_S) == []
    doc = json.loads((out / "results.json").read_text())
    assert doc["metadata"]["complete"] is False and doc["metadata"]["planned_runs"] == 12
    assert doc["metadata"]["stopped_by"] == name
    assert len(doc["runs"]) < 12  # the queued runs were cancelled, not computed
    assert all(r["metrics"]["stable"] for r in doc["runs"])
    csv_lines = (out / "results.csv").read_text().splitlines()  # the incomplete note, the header, the runs
    assert csv_lines[0].startswith("# INCOMPLETE: ") and len(csv_lines) == len(doc["runs"]) + 2
    assert (out / "table.md").read_text().startswith("**INCOMPLETE: ")
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.skipif(not LINUX, reason="reads the process tree from /proc")
def test_workers_die_with_a_killed_bench(tmp_path):
    proc = _start([*LONG_BENCH, "--out", str(tmp_path / "out")], tmp_path)
    workers = _wait_for_workers(proc, 2)
    os.kill(proc.pid, signal.SIGKILL)  # no handler runs: the workers must notice by themselves
    proc.communicate(timeout=SAFETY_S)
    assert _wait_gone(workers, SAFETY_S) == []


def test_pool_kill_stops_running_tasks_and_cancels_queued_ones():
    pool = WorkerPool(2)
    futures = [pool.submit(time.sleep, 30.0) for _ in range(5)]
    t0 = time.monotonic()
    while len(pool.pids) < 2 and time.monotonic() - t0 < SAFETY_S:
        time.sleep(0.01)
    pids = pool.pids
    time.sleep(0.2)
    pool.kill()
    assert all(f.done() for f in futures)
    assert sum(f.cancelled() for f in futures) == 3  # never started
    assert [p for p in pids if _alive(p)] == []


def test_pool_runs_tasks_and_reports_their_errors_with_the_remote_traceback():
    with WorkerPool(2) as pool:
        assert list(pool.map(abs, [-3, 4, -5])) == [3, 4, 5]
        fut = pool.submit(int, "not a number")
        with pytest.raises(ValueError, match="invalid literal") as info:
            fut.result(timeout=SAFETY_S)
    assert "Traceback" in str(info.value.__cause__)


def test_a_worker_killed_from_outside_fails_the_pool_not_the_caller_forever():
    from fuzzy_foaic.bench.runner import WorkerLost

    with pytest.raises(WorkerLost, match="ended unexpectedly"):
        with WorkerPool(1) as pool:
            fut = pool.submit(time.sleep, 30.0)
            t0 = time.monotonic()
            while not pool.pids and time.monotonic() - t0 < SAFETY_S:
                time.sleep(0.01)
            time.sleep(0.2)
            os.kill(pool.pids[0], signal.SIGKILL)
            fut.result(timeout=SAFETY_S)


# ----------------------------------------------------------------------------- runaway runs


def test_adaptive_rate_beyond_its_bound_is_a_runaway_not_a_stable_run():
    sc = load_scenario(BASE, {"strategy.adaptive.sigma_fraction": 5.0})
    r = run(RunSpec("io-aic", "io-aic", sc))
    assert r.metrics["stable"] is False
    assert r.stop_reason.startswith("runaway: ") and "plant.max_excursion_m = 0.2 m" in r.stop_reason
    # it stopped at the first period beyond the bound: every earlier sample was inside it
    x = r.traces["x"]
    assert abs(x[-1]) > 0.2 and np.all(np.abs(x[:-1]) <= 0.2)


@pytest.mark.parametrize("override", [{"surface.location_error_m": -0.1}, {"sensor.noise_std_n": 0.5}])
def test_runs_the_issue_saw_end_metres_away_are_failures(override):
    r = run(RunSpec("fuzzy-io-aic", "fuzzy-io-aic", load_scenario(BASE, override)))
    assert r.metrics["stable"] is False
    assert r.stop_reason.split(":")[0] in ("runaway", "contact_lost")
    assert np.all(np.abs(r.traces["x"][:-1]) <= 0.2)


def test_contact_lost_longer_than_the_tolerance_stops_the_run():
    # The tool starts 0.1 m short of the surface and the contact stage ends after one period:
    # the tracking stage starts out of contact, and the run must stop once the loss exceeds
    # the tolerance: after ceil(tolerance / T) + 1 periods of the tracking stage.
    tol, period = 0.1, 0.004
    sc = load_scenario(
        BASE,
        {
            "surface.location_error_m": -0.1,
            "timing.contact_stage_s": period,
            "plant.contact_lost_tolerance_s": tol,
            "plant.max_excursion_m": 1.0,
        },
    )
    r = run(RunSpec("io-ic", "io-ic", sc))
    assert r.metrics["stable"] is False
    assert r.stop_reason.startswith("contact_lost: ") and "plant.contact_lost_tolerance_s = 0.1 s" in r.stop_reason
    t, f_e = r.traces["t"], r.traces["f_e"]
    tracking = t >= period
    assert np.all(f_e[tracking] <= 0.0)
    lost_periods = int(np.count_nonzero(tracking))
    assert lost_periods == round(tol / period) + 1
    assert r.metrics["contact_lost_s"] == pytest.approx(lost_periods * period)


def test_contact_lost_s_counts_the_tracking_stage_periods_out_of_contact():
    t = np.arange(0.0, 2.0, 0.004)
    f_d = np.full_like(t, 10.0)
    f_e = np.full_like(t, 10.0)
    f_e[t < 0.1] = 0.0  # contact stage: not counted
    lift = (t >= 1.2) & (t < 1.3)  # 25 periods off the surface in the tracking stage
    f_e[lift] = 0.0
    m = compute_metrics(t, f_e, f_d, 1.0, True, 1.0, 2.0, period_s=0.004)
    assert m["contact_lost_s"] == pytest.approx(np.count_nonzero(lift) * 0.004)
    assert np.count_nonzero(lift) == 25
    assert compute_metrics(t, f_d, f_d, 1.0, True, 1.0, 2.0)["contact_lost_s"] == 0.0


def test_default_runs_stay_in_contact_and_report_contact_lost_s():
    sc = load_scenario(BASE, SHORT)
    for spec in plan([sc], None):
        r = run(spec)
        assert r.metrics["stable"] and r.stop_reason is None, (spec.label, r.stop_reason)
        assert r.metrics["contact_lost_s"] == 0.0


@pytest.mark.parametrize(
    "override, key",
    [
        ({"force.magnitude_n": 9999.0}, "force.magnitude_n"),
        ({"force.magnitude_n": 999.0, "force.profile": "sine"}, "force.sine_amplitude_n"),
        ({"force.profile": "slope", "force.slope_n_per_s": 300.0}, "force.slope_n_per_s"),
        ({"force.profile": "slope", "force.slope_n_per_s": -3.0}, "force.slope_n_per_s"),
        ({"surface.location_error_m": -0.1, "plant.max_excursion_m": 0.05}, "plant.max_excursion_m"),
    ],
)
def test_a_desired_force_beyond_the_limit_is_refused_at_load(override, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario(BASE, override)


def test_integers_beyond_any_float_are_out_of_range_not_a_crash():
    from fuzzy_foaic._check import check_range

    with pytest.raises(ValueError, match="out of range"):
        check_range("x", 10**400, 0.0, 1.0)
    with pytest.raises(ScenarioError, match="timing.duration_s"):
        load_scenario(BASE, {"timing.duration_s": 10**30})
    with pytest.raises(ScenarioError, match="64 bits"):
        load_scenario(BASE, {"timing.duration_s": 10**400})


def test_every_stop_reason_starts_with_its_kind():
    sc = load_scenario(BASE, {**SHORT, "plant.kp": 2e5, "plant.kd": 900.0})
    r = run(RunSpec("io-aic", "io-aic", sc))
    assert r.stop_reason.split(":")[0] in STOP_REASONS


# ----------------------------------------------------------------------------- unbounded inputs


@pytest.mark.parametrize(
    "key, value, allowed",
    [
        ("strategy.fractional.gl_memory", "100000000", "[1, 100000]"),
        ("strategy.fractional.gl_memory", "1000000000000", "[1, 100000]"),
        ("strategy.fractional.oustaloup_order", "100000", "[1, 50]"),
        ("strategy.fuzzy.universe_subdivisions", "100000", "[1, 1000]"),
        ("timing.physics_dt_s", "1e-8", "[1e-05, 0.004]"),
        ("timing.duration_s", "3000", "(0, 600]"),
    ],
)
def test_size_and_time_parameters_are_bounded(tmp_path, capsys, key, value, allowed):
    code, err = cli(capsys, "run", "onedof-constant", "--set", f"{key}={value}", "--out", str(tmp_path / "o"))
    err = one_error_line(err)
    assert code == 2 and key in err and allowed in err
    assert not (tmp_path / "o").exists()


def test_physics_steps_of_a_run_are_bounded():
    with pytest.raises(ScenarioError, match=r"timing\.duration_s .*at most 5000000 physics steps"):
        load_scenario(BASE, {"timing.physics_dt_s": 2e-5, "timing.period_s": 0.004, "timing.duration_s": 200.0})
    sc = load_scenario(BASE, {"timing.physics_dt_s": 2e-5, "timing.duration_s": 100.0})  # 5e6 exactly
    assert sc.timing.duration_s / sc.timing.physics_dt_s == pytest.approx(schema.PHYSICS_STEPS_MAX)


def _sweep_file(tmp_path: Path, n: int) -> Path:
    values = ", ".join(f"{1.05 + 0.9 * i / n:.6f}" for i in range(n))
    path = tmp_path / "sweep.toml"
    path.write_text(
        f'[scenario]\nextends = "{BASE.as_posix()}"\nname = "big-sweep"\n'
        f'[sweep]\nstrategy = "fo-aic"\nparameter = "strategy.fractional.alpha"\nvalues = [{values}]\n'
    )
    return path


def test_sweep_length_is_bounded(tmp_path):
    with pytest.raises(ScenarioError, match="at most 10000"):
        load_scenario(_sweep_file(tmp_path, 10_001))


def test_a_long_sweep_validates_every_value_once(tmp_path):
    """Each value builds only the table it changes: the base tables are built once, not once per value."""
    n = 2000
    path = _sweep_file(tmp_path, n)
    built = {"FractionalParams": 0, "SurfaceParams": 0}
    original = schema._build

    def counting(cls, table, where):
        if cls.__name__ in built:
            built[cls.__name__] += 1
        return original(cls, table, where)

    schema._build = counting
    try:
        sc = load_scenario(path)
    finally:
        schema._build = original
    assert len(sc.sweep.values) == n
    assert built == {"FractionalParams": n + 1, "SurfaceParams": 1}
    bad = path.read_text().replace("1.050000", "2.5")
    path.write_text(bad)
    with pytest.raises(ScenarioError, match=r"sweep\.values\[0\] = 2\.5: strategy\.fractional\.alpha"):
        load_scenario(path)


def test_long_strings_and_big_files_are_refused(tmp_path, capsys):
    code, err = cli(capsys, "run", "onedof-constant", "--set", "scenario.description=" + "x" * 50_000, "--out", str(tmp_path))
    assert code == 2 and "scenario" in one_error_line(err) and len(err) < 600
    big = tmp_path / "big.toml"
    big.write_text(BASE.read_text().replace('description = "', 'description = "' + "y" * 2_000_000))
    with pytest.raises(ScenarioError, match="at most 1000000 bytes"):
        load_scenario(big)
    long_desc = tmp_path / "desc.toml"
    long_desc.write_text(BASE.read_text().replace('description = "', 'description = "' + "y" * 600))
    with pytest.raises(ScenarioError, match="scenario.description: .*at most 500"):
        load_scenario(long_desc)


def test_too_many_jobs_is_one_error_line(tmp_path, capsys):
    from fuzzy_foaic.bench.runner import max_jobs

    with pytest.raises(SystemExit) as info:
        main(["bench", "--jobs", "1000", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert "--jobs" in one_error_line(err) and "1000" in err and f"[1, {max_jobs()}]" in err
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- tracebacks


def test_deeply_nested_toml_is_one_error_line(tmp_path, capsys):
    for text in ("a = " + "[" * 5000 + "]" * 5000, "[strategy]\nx = " + "{a = " * 900 + "1" + "}" * 900):
        path = tmp_path / "deep.toml"
        path.write_text(text)
        code, err = cli(capsys, "run", str(path), "--out", str(tmp_path / "o"))
        assert code == 2 and "nested deeper" in one_error_line(err) and str(path) in err
    header = tmp_path / "header.toml"
    header.write_text("[" + ".".join(["a"] * 3000) + "]\nx = 1\n")
    with pytest.raises(ScenarioError, match="nested deeper than 8"):
        load_scenario(header)
    with pytest.raises(ScenarioError, match="nested deeper"):
        load_scenario(BASE, dict([parse_override("strategy.x.y=" + "[" * 3000 + "]" * 3000)]))


def test_a_long_extends_chain_is_one_error_line(tmp_path, capsys):
    (tmp_path / "s0.toml").write_text(BASE.read_text())
    for i in range(1, 1200):
        (tmp_path / f"s{i}.toml").write_text(f'[scenario]\nextends = "s{i - 1}.toml"\nname = "s{i}"\n')
    code, err = cli(capsys, "run", str(tmp_path / "s1199.toml"), "--out", str(tmp_path / "o"))
    assert code == 2 and "extends chain is longer than 16" in one_error_line(err)
    assert load_scenario(tmp_path / "s16.toml").name == "s16"  # 16 files above it: allowed


def test_non_utf8_file_names_the_file(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes(BASE.read_bytes().replace(b"1-DOF slider", b"1-DOF gl\xeessi\xe8re"))
    code, err = cli(capsys, "run", str(path), "--out", str(tmp_path / "o"))
    assert code == 2 and str(path) in one_error_line(err) and "UTF-8" in err


def test_results_json_that_is_a_folder_is_refused_before_running(tmp_path, capsys):
    (tmp_path / "o" / "results.json").mkdir(parents=True)
    code, err = cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(tmp_path / "o"))
    assert code == 2 and "results.json" in one_error_line(err)


@pytest.mark.parametrize("fault", ["folder deleted", "results.json became a folder"])
def test_an_oserror_mid_bench_is_an_output_error_naming_the_path(tmp_path, fault):
    out = tmp_path / "o"
    out.mkdir()
    specs = plan([load_scenario(BASE, SHORT)], ["io-ic", "fo-ic"])

    def sabotage(rec):
        if fault == "folder deleted":
            shutil.rmtree(out)
        else:
            (out / "results.json").unlink(missing_ok=True)
            (out / "results.json").mkdir()

    with pytest.raises(OutputError, match=r"cannot write the results .*after 1 of 2 runs") as info:
        run_bench(specs, out, jobs=1, on_record=sabotage)
    assert str(out) in str(info.value)


def test_and_6_names_that_become_files_are_checked_at_load(tmp_path, capsys):
    for name in ("a/b", "../escaped", "..", "a\\b", ".hidden", "x" * 65, ""):
        path = tmp_path / "named.toml"
        path.write_text(BASE.read_text().replace('name = "onedof-constant"', f"name = {json.dumps(name)}"))
        rec = tmp_path / "rec"
        code, err = cli(capsys, "bench", str(path), "--rerun", str(rec), "--jobs", "1", "--out", str(tmp_path / "o"))
        assert code == 2 and "scenario.name" in one_error_line(err), name
        assert not (tmp_path / "escaped.rrd").exists() and not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- lost runs


def test_a_second_bench_on_the_same_folder_is_refused_at_once(tmp_path):
    out = tmp_path / "out"
    first = _start(["bench", "onedof-constant", "--jobs", "1", "--set", "timing.duration_s=60", "--out", str(out)], tmp_path)
    try:
        t0 = time.monotonic()  # the lock file names the holder once it holds the lock
        lock = out / ".fuzzy-foaic.lock"
        while not (lock.is_file() and lock.read_text().strip() == str(first.pid)):
            assert first.poll() is None and time.monotonic() - t0 < SAFETY_S, first.communicate()
            time.sleep(0.02)
        second = subprocess.run(
            [sys.executable, "-m", "fuzzy_foaic", "bench", "onedof-constant", "--out", str(out)],
            capture_output=True, text=True, timeout=SAFETY_S,
        )  # fmt: skip
        assert second.returncode == 2
        err = one_error_line(second.stderr)
        assert str(out) in err and "another fuzzy-foaic command" in err and f"pid {first.pid}" in err
    finally:
        os.kill(first.pid, signal.SIGINT)
        first.communicate(timeout=SAFETY_S)
    assert first.returncode == 130
    # the lock goes with the process: the folder is free again
    code = main(["run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), "--set", "timing.duration_s=1.2"])
    assert code == 0


def test_run_does_not_overwrite_the_bench_results(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    sets = ["--set", "timing.duration_s=1.2", "--set", "timing.contact_stage_s=0.5"]
    assert main(["bench", "onedof-constant", "--strategy", "io-ic", "--strategy", "fo-ic", "--jobs", "1", *sets]) == 0
    bench_doc = (tmp_path / "results" / "results.json").read_text()
    assert main(["run", "onedof-sine", "--strategy", "io-ic", *sets]) == 0
    assert (tmp_path / "results" / "results.json").read_text() == bench_doc
    run_doc = json.loads((tmp_path / "results" / "run-onedof-sine" / "results.json").read_text())
    assert [r["label"] for r in run_doc["runs"]] == ["io-ic"]
    assert "results/run-onedof-sine/results.json" in capsys.readouterr().out


# ----------------------------------------------------------------------------- memory


def test_recordings_are_written_per_scenario_as_soon_as_its_runs_are_done(tmp_path):
    from fuzzy_foaic.cli import _Recordings

    scenarios = [load_scenario(ROOT / f"scenarios/onedof-{p}.toml", {"timing.duration_s": 0.6, "timing.contact_stage_s": 0.3})
                 for p in ("constant", "sine")]  # fmt: skip
    specs = plan(scenarios, ["io-ic", "fo-aic"])
    rec = _Recordings(tmp_path, specs, single_file=False)
    seen = []

    def check(record):
        seen.append(record["scenario"])
        held = sum(len(v) for v in rec.pending.values())
        if len(seen) == 2:  # the first scenario is complete: written, and no run of it held
            assert (tmp_path / "onedof-constant.rrd").is_file() and held == 0
            assert not (tmp_path / "onedof-sine.rrd").exists()
        assert held <= 1

    run_bench(specs, None, jobs=1, on_record=check, on_result=rec)
    assert (tmp_path / "onedof-sine.rrd").is_file() and not rec.pending


# ----------------------------------------------------------------------------- fuzzing

_KEYS = {
    "scenario": ["name", "description", "seed", "extends", "colour"],
    "timing": ["period_s", "physics_dt_s", "duration_s", "contact_stage_s"],
    "surface": ["stiffness_n_per_m", "stiffness_amplitude_n_per_m", "location_error_m", "friction"],
    "force": ["profile", "magnitude_n", "slope_n_per_s", "sine_amplitude_n", "sine_frequency_hz"],
    "plant": ["model", "kp", "kd", "force_limit_n", "max_excursion_m", "contact_lost_tolerance_s"],
    "sensor": ["noise_std_n"],
    "strategy": ["fractional", "impedance", "adaptive", "fuzzy", "io-aic", "my plug"],
    "sweep": ["strategy", "parameter", "values", "include"],
    "other": ["x"],
}

_scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.sampled_from(["constant", "sine", "slope", "onedof", "ur5", "ioa", "gl", "oustaloup", "fo-aic", "timing.duration_s"]),
    st.sampled_from([0.004, 0.001, 5.0, 1.0, 10.0, 1e-9, 1e9, -0.002, 0.0]),
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8,
)
_plausible = st.one_of(
    st.sampled_from([0.004, 0.002, 0.001, 1.0, 2.0, 0.5, 10.0, 4000.0, 0.1, 1.5, 1.7, 3, 5, 250, "sine", "slope", "gl"]),
    st.floats(min_value=-1.0, max_value=20.0),
    st.integers(min_value=0, max_value=300),
)
_field_values = st.one_of(_plausible, _plausible, _values)  # about two in three plausible


def _toml_key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "-_" for c in k) else json.dumps(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == float("inf") else "-inf" if v == float("-inf") else repr(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a TOML basic string (JSON's escapes are TOML's)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


@st.composite
def _documents(draw) -> str:
    lines = []
    for table in draw(st.lists(st.sampled_from(list(_KEYS)), max_size=5, unique=True)):
        lines.append(f"[{table}]")
        for key in draw(st.lists(st.sampled_from(_KEYS[table]), max_size=4, unique=True)):
            lines.append(f"{_toml_key(key)} = {_toml_value(draw(_field_values))}")
    text = "\n".join(lines) + "\n"
    if draw(st.integers(0, 3)) == 0:  # and sometimes a damaged character
        pos = draw(st.integers(0, len(text)))
        text = text[:pos] + draw(st.sampled_from(["", "[", "]", "=", '"', "\\", "\n", "\x00", "\u00e9"])) + text[pos:]
    return text


def _valid_or_one_line_error(fn):
    try:
        return fn()
    except (ScenarioError, StrategyError) as exc:
        message = str(exc)
        assert message and "\n" not in message and len(message) <= schema.MESSAGE_MAX
        return None


@settings(max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_documents(), st.booleans())
def test_fuzz_scenario_files_give_a_scenario_or_one_error_line(tmp_path, text, on_base):
    path = tmp_path / "fuzz.toml"
    if on_base:  # the document extends a shipped scenario, so that many are valid
        text = f'[scenario]\nextends = "{BASE.as_posix()}"\n' + text.replace("[scenario]\n", "[scenario.x]\n", 1)
    path.write_text(text, encoding="utf-8")
    sc = _valid_or_one_line_error(lambda: load_scenario(path))
    if sc is not None:
        assert sc.timing.steps >= 0 and sc.plant.max_excursion_m > -sc.surface.location_error_m
        _valid_or_one_line_error(lambda: plan([sc], None))


_dotted = st.one_of(
    st.sampled_from(["timing.duration_s", "force.magnitude_n", "surface.location_error_m", "sensor.noise_std_n",
                     "strategy.fractional.alpha", "strategy.fractional.operator", "force.profile", "plant.kp"]),
    st.builds(lambda t, k: f"{t}.{k}", st.sampled_from(list(_KEYS)), st.sampled_from(sum(_KEYS.values(), []))),
    st.builds(lambda g, k: f"strategy.{g}.{k}", st.sampled_from(["fractional", "fuzzy", "io-aic", "adaptive"]),
              st.sampled_from(["alpha", "gl_memory", "operator", "sigma_fraction", "universe_subdivisions", "x"])),
    st.text(max_size=30),
)  # fmt: skip


@settings(max_examples=200, deadline=None, database=None)
@given(st.lists(st.tuples(_dotted, st.one_of(_field_values.map(_toml_value), st.text(max_size=30))), max_size=4))
def test_fuzz_set_overrides_give_a_scenario_or_one_error_line(pairs):
    def load():
        overrides = dict(parse_override(f"{k}={v}") for k, v in pairs)
        return load_scenario(BASE, overrides)

    sc = _valid_or_one_line_error(load)
    if sc is not None:
        _valid_or_one_line_error(lambda: plan([sc], None))


# ----------------------------------------------------------------------------- a later probe of the CLI


TUNE = ["tune", "--strategy", "io-ic", "--train", "tuning/train", "--test", "tuning/test"]


@pytest.mark.parametrize(
    "args, option",
    [
        (["study", "onedof-paper-choices", "--jobs", "100000"], "--jobs"),
        ([*TUNE, "--budget", "2", "--jobs", "100000"], "--jobs"),
        ([*TUNE, "--budget", "1000000000"], "--budget"),
        ([*TUNE, "--budget", "2", "--seed", str(2**40)], "--seed"),
        (["bench", "--out", ""], "--out"),
        (["study", "onedof-paper-choices", "--out", " "], "--out"),
    ],
)
def test_study_and_tune_options_are_bounded_like_the_bench(tmp_path, capsys, args, option, monkeypatch):
    """``--jobs`` of study and tune is the bench's [1, 4 per core] (a study once forked thousands of
    workers); the trial budget and seed are bounded; an empty ``--out`` is not the current folder."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    err = one_error_line(capsys.readouterr().err)
    assert f"argument {option}: " in err and ("range" in err or "folder path" in err)
    assert not any(tmp_path.iterdir())


@pytest.mark.skipif(not LINUX, reason="signals and process groups as on Linux")
@pytest.mark.parametrize("delay_s", [0.0, 0.15, 0.3])
def test_a_signal_while_the_modules_load_is_an_interrupt_not_a_traceback(tmp_path, delay_s):
    """SIGINT within the first half second (MuJoCo, Pinocchio and numpy loading) once gave a
    traceback, an ImportError from an extension's initialisation, or was lost and the bench ran to
    its end: the entry point holds the stop signals until the CLI's handlers are in place. (Sent
    after twice the bare interpreter's start: before the entry point runs, a signal is Python's.)"""
    t0 = time.monotonic()  # the interpreter's own start comes before the entry point: not covered
    subprocess.run([sys.executable, "-c", "pass"], check=True, timeout=SAFETY_S)
    startup_s = time.monotonic() - t0
    proc = _start(["bench", "onedof-constant", "--jobs", "2", "--out", str(tmp_path / "o")], tmp_path)
    time.sleep(2.0 * startup_s + delay_s)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=SAFETY_S)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("interrupted (SIGINT): "), err
    assert not _children(proc.pid)


@pytest.mark.parametrize("command", ["study", "tune"])
def test_study_and_tune_refuse_a_folder_another_command_writes(tmp_path, capsys, command):
    from fuzzy_foaic.bench.results import lock_output

    out = tmp_path / "out"
    out.mkdir()
    args = {
        "study": ["study", "onedof-paper-choices", "--samples", "2", "--jobs", "1", "--out", str(out)],
        "tune": [*TUNE, "--budget", "1", "--jobs", "1", "--out", str(out)],
    }[command]
    with lock_output(out):
        code, err = cli(capsys, *args)
    assert code == 2 and "another fuzzy-foaic command" in one_error_line(err) and str(out) in err
    assert sorted(p.name for p in out.iterdir()) == [".fuzzy-foaic.lock"]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_full_standard_output_is_one_error_line():
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "fuzzy_foaic", "list"], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=SAFETY_S)  # fmt: skip
    assert proc.returncode == 1
    assert "cannot write the standard output" in one_error_line(proc.stderr)


@pytest.mark.skipif(not LINUX, reason="reads the process state from /proc")
def test_a_worker_counts_a_killed_parent_not_yet_reaped_as_gone():
    """A bench killed while its workers start is a zombie until its own parent reaps it; it still
    answers ``kill(pid, 0)``, so the workers' guard must read its state, or they would run on."""
    from fuzzy_foaic.bench import pool

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    t0 = time.monotonic()
    while not pool._zombie(child.pid) and time.monotonic() - t0 < SAFETY_S:
        time.sleep(0.01)
    try:
        os.kill(child.pid, 0)  # the zombie answers
        assert not pool._alive(child.pid)
        assert pool._alive(os.getpid())
    finally:
        child.wait()
    assert not pool._alive(child.pid)
