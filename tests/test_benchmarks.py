"""The speed scripts report their targets and, with --check, exit 1 on a miss.

Speed itself is never asserted here: each script runs in a tiny mode and its
targets are overridden (``--target KEY=LIMIT``) to limits that any measured value
meets (0 for a speed-up, 1e9 for a ratio) or none can (inf, -inf), so the verdict
and the exit status are known whatever the machine.
"""

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import SAFETY_S

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
TINY = {
    "bench_batch": ["--skip", "study", "--skip", "memory", "--skip", "threads", "--skip", "setup", "--shapes", "flat",
                    "--sizes", "64", "--duration", "0.02",
                    "--repeat", "1"],  # fmt: skip
    "bench_fuzzy": ["--reference-calls", "2", "--fast-calls", "200"],
    "bench_loop": ["--duration", "0.3"],
    "bench_recording": ["--scenarios", "onedof-constant", "--duration", "0.3", "--repeat", "1"],
    "bench_threads": ["--duration", "0.3", "--bench-duration", "0.3"],
}
ALWAYS_MET = {
    "bench_batch": ["--target", "ratio_flat_64=1e9"],
    "bench_fuzzy": ["--target", "speedup=0"],  # agreement keeps its real 1e-9 target
    "bench_loop": ["--target", "ratio=1e9", "--target", "rtf=0"],
    "bench_recording": ["--target", "overhead=1e9"],
    "bench_threads": ["--target", "gl_run_s=1e9", "--target", "limited_vs_one=1e9", "--target", "gain=0"],
}
NEVER_MET = {
    "bench_batch": ["--target", "ratio_flat_64=-inf"],
    "bench_fuzzy": ["--target", "speedup=0", "--target", "agreement=-1"],  # |difference| >= 0 > -1
    "bench_loop": ["--target", "ratio=1e9", "--target", "rtf=inf"],
    "bench_recording": ["--target", "overhead=-inf"],
    "bench_threads": ["--target", "gl_run_s=-inf", "--target", "limited_vs_one=1e9", "--target", "gain=0"],
}


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCH / f"{script}.py"), *args], capture_output=True, text=True, cwd=BENCH.parent, timeout=SAFETY_S)


def _result(proc: subprocess.CompletedProcess) -> dict:
    last = proc.stdout.rstrip().splitlines()[-1]
    assert last.startswith("RESULT "), proc.stdout + proc.stderr
    return json.loads(last[len("RESULT ") :])


@pytest.mark.parametrize("script", sorted(TINY))
def test_check_exits_0_when_met(script):
    met = _run(script, *TINY[script], *ALWAYS_MET[script], "--check")
    assert met.returncode == 0, met.stdout + met.stderr
    doc = _result(met)
    assert doc["script"] == script and doc["figures"] and all(f["met"] for f in doc["figures"])
    for f in doc["figures"]:  # each figure printed beside its target
        assert f["figure"] in met.stdout and "met" in met.stdout
        assert f["op"] in ("<=", ">=")


@pytest.mark.parametrize(
    "script", [s if s in ("bench_loop", "bench_fuzzy") else pytest.param(s, marks=pytest.mark.slow) for s in sorted(TINY)]
)  # the verdict is the shared targets module's: two scripts in the default run, every one in make test-all
def test_check_exits_1_when_missed(script):
    missed = _run(script, *TINY[script], *NEVER_MET[script], "--check")
    assert missed.returncode == 1, missed.stdout + missed.stderr
    doc = _result(missed)
    assert any(not f["met"] for f in doc["figures"]) and "NOT met" in missed.stdout
    if script == "bench_fuzzy":  # the agreement is measured, not overridden: only its limit moved
        agreement = next(f for f in doc["figures"] if f["key"] == "agreement")
        assert agreement["target"] == -1 and 0.0 <= agreement["value"] <= 1e-9 and not agreement["met"]


def test_an_unknown_target_is_one_error_line():
    proc = _run("bench_fuzzy", *TINY["bench_fuzzy"], "--target", "nosuch=1")
    assert proc.returncode != 0 and proc.stderr.strip().startswith("error: --target nosuch") and "speedup" in proc.stderr


def test_run_all_prints_one_summary_and_honours_check():
    """Without --check a miss is reported (exit 0); with it, exit 1."""
    cmd = [sys.executable, str(BENCH / "run_all.py"), "--quiet", "--only", "bench_loop", "--", *TINY["bench_loop"], *NEVER_MET["bench_loop"]]
    summary = subprocess.run(cmd, capture_output=True, text=True, cwd=BENCH.parent, timeout=SAFETY_S)
    assert summary.returncode == 0, summary.stdout + summary.stderr
    lines = summary.stdout.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("script"))
    assert lines[header].split() == ["script", "figure", "measured", "target", "verdict"]
    rows = [line for line in lines[header + 2 :] if line.startswith("bench_loop")]
    assert len(rows) == 2 and any(r.rstrip().endswith("NOT met") for r in rows) and any(r.rstrip().endswith(" met") and "NOT" not in r for r in rows)
    assert "1 of 2 targets met" in summary.stdout
    checked = subprocess.run(cmd[:2] + ["--check"] + cmd[2:], capture_output=True, text=True, cwd=BENCH.parent, timeout=SAFETY_S)
    assert checked.returncode == 1


def test_bench_loop_bare_reference_replays_the_run_exactly():
    """The bare-physics reference replays the run's own mj_step calls: from the recorded start
    state with the recorded torques, stiffness and friction settings it ends in the run's final
    state, bit for bit (MuJoCo is deterministic), so it times the same physics the run did."""
    sys.path.insert(0, str(BENCH))
    try:
        import bench_loop
    finally:
        sys.path.remove(str(BENCH))
    from fuzzy_foaic.bench.records import RunSpec
    from fuzzy_foaic.scenario import load_scenario

    scenario = load_scenario(BENCH.parent / "scenarios" / "puma560-constant.toml", {"timing.duration_s": 1.2})
    mj_step = mujoco.mj_step
    result, physics = bench_loop.recorded_run(RunSpec("io-aic", "io-aic", scenario))
    assert mujoco.mj_step is mj_step  # the timing wrapper is removed after the run
    assert len(physics.inputs) == len(result.traces["t"]) - 1  # one mj_step(m, d, 4) call a period
    assert {nstep for *_, nstep in physics.inputs} == {scenario.timing.substeps}
    _, replayed = physics.replay()
    model, run_data, _ = physics.start_state
    assert run_data.time == replayed.time > 1.0
    np.testing.assert_array_equal(replayed.qpos, run_data.qpos)
    np.testing.assert_array_equal(replayed.qvel, run_data.qvel)


def test_bench_warp_counts_the_periods_stepped_and_runs_every_world_in_contact_by_default():
    """The warp benchmark's rate counts the periods whose physics its worlds stepped: a world that
    stops early counts to its stop, as many periods as the same run on the single-run engine records
    (but its last, after which the physics does not step: ``timing.steps`` for a run to its end).
    At 50 periods some worlds have not touched the surface and stop; at the default length every
    world runs to its end in contact. (The count is the loop's, the same on either backend: measured
    on the mujoco one.)"""
    sys.path.insert(0, str(BENCH))
    try:
        import bench_warp
    finally:
        sys.path.remove(str(BENCH))
    from fuzzy_foaic.bench.loop import run

    short = bench_warp.measure(6, 50, "mujoco")
    singles = [run(spec) for spec in bench_warp.worlds(6, 50)]
    planned = 6 * singles[0].spec.scenario.timing.steps
    assert short.periods == sum(len(r.traces["t"]) - 1 for r in singles) < planned
    assert short.in_contact == sum(r.stop_reason is None and r.metrics["contact_time_s"] is not None for r in singles) / 6
    assert short.in_contact < 1.0
    full = bench_warp.measure(6, bench_warp.DEFAULT_PERIODS, "mujoco")
    assert full.in_contact == 1.0
    assert full.periods == 6 * bench_warp.worlds(6, bench_warp.DEFAULT_PERIODS)[0].scenario.timing.steps
