"""The batched engine against the per-run engine: the same runs, bit for bit.

``run_lockstep`` steps many worlds together (``docs/batch.md``); every operation it performs on
arrays is the single run's IEEE arithmetic lane by lane (the fuzzy kernels, MuJoCo's dense
routines in the IK step), so each world's traces, metrics and stop reason must EQUAL its single
run's: no tolerance. The reduced set here mixes plants, workpieces, strategies, parameters,
durations and failures in one batch; ``benchmarks/bench_batch.py --equal`` checks all 144 default runs.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fuzzy_foaic.bench.batch import run_lockstep
from fuzzy_foaic.bench.loop import expand_runs, run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import ScenarioError, load_scenario, with_override
from fuzzy_foaic.study import load_study, run_study

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
EXAMPLE = ROOT / "examples" / "pi_force_control"


def _short(name: str, duration: float = 1.0, **overrides) -> object:
    sc = load_scenario(SCENARIOS / f"{name}.toml")
    sc = with_override(sc, "timing.contact_stage_s", min(sc.timing.contact_stage_s, duration / 2))
    sc = with_override(sc, "timing.duration_s", duration)
    for key, value in overrides.items():
        sc = with_override(sc, key.replace("__", "."), value)
    return sc


def assert_same(single, batch) -> None:
    """Every metric (wall clock apart), trace and signal equal, bit for bit; the same stop reason."""
    assert batch.stop_reason == single.stop_reason, single.spec.label
    assert batch.strategy_name == single.strategy_name
    assert batch.strategy_parameters == single.strategy_parameters
    assert batch.signal_names == single.signal_names
    for key, value in single.metrics.items():
        if key in ("wall_time_s", "real_time_factor"):
            continue
        assert batch.metrics[key] == value or (value != value and batch.metrics[key] != batch.metrics[key]), (
            single.spec.label, key, value, batch.metrics[key])  # fmt: skip
    assert set(batch.traces) == set(single.traces)
    for key, trace in single.traces.items():
        assert np.array_equal(batch.traces[key], trace, equal_nan=True), (single.spec.label, key)
    assert batch.warnings == single.warnings


def _mixed_specs() -> list[RunSpec]:
    """One batch of worlds that differ in everything a study varies."""
    specs = [RunSpec(s.label, s.strategy, s.scenario) for s in expand_runs(_short("onedof-sine", 1.2))]
    specs += expand_runs(_short("puma560-sine"))  # friction 0.3, noise-free
    specs += expand_runs(_short("ur5-cylinder-sine", 0.8))  # a curved workpiece: its plant's own methods
    panda = _short(
        "panda-constant", 0.8, sensor__noise_std_n=0.2, plant__force_feedforward=True, plant__kp=600.0,
        plant__model_mass_scale=0.8, surface__friction=0.4, surface__stiffness_amplitude_n_per_m=1500.0,
    )  # fmt: skip
    specs += [RunSpec(s, s, panda) for s in ("io-aic", "fuzzy-fo-aic", "fo-ic")]
    tuned = with_override(_short("puma560-constant", 1.0), "strategy.fractional.alpha", 1.3)
    tuned = with_override(tuned, "strategy.fuzzy.error_range_n", 4.0)
    specs += [RunSpec(s, s, tuned) for s in ("fo-aic", "fuzzy-fo-aic")]
    gl = with_override(_short("onedof-constant", 1.0), "strategy.fractional.operator", "oustaloup")
    specs += [RunSpec("fo-ic-oustaloup", "fo-ic", gl)]
    # failures: a force limit the contact passes, a runaway start, a sensor with every stage on
    specs.append(RunSpec("limit", "io-ic", _short("puma560-constant", 1.0, plant__force_limit_n=11.0)))
    specs.append(RunSpec("lost", "fuzzy-fo-aic", _short("onedof-sine", 1.0, plant__contact_lost_tolerance_s=0.004,
                                                            sensor__bias_n=15.0)))  # fmt: skip
    sensed = _short("puma560-sine", 0.8, sensor__lowpass="butterworth", sensor__delay_samples=2, sensor__tare=True,
                    sensor__resolution_n=0.05, plant__force_guard_n=10.5)  # fmt: skip
    specs.append(RunSpec("sensed", "fo-aic", sensed))
    return specs


@pytest.mark.parametrize("form", ["small", "lanes"])
def test_a_mixed_batch_equals_its_single_runs(form, monkeypatch):
    """``form = "lanes"``: the fuzzy kernels as array operations whatever the batch size (large
    batches' form); ``small``: lane by lane, as a small batch does them."""
    if form == "lanes":
        from fuzzy_foaic.control import fuzzy

        monkeypatch.setattr(fuzzy, "LANE_FORM_MIN", 1)
    specs = _mixed_specs()
    batch = run_lockstep(specs)
    reasons = set()
    for spec, result in zip(specs, batch):
        assert_same(run(spec), result)
        reasons.add((result.stop_reason or "stable").split(":")[0])
    assert {"stable", "force_limit", "contact_lost"} <= reasons  # the failures happened, mid-batch


def test_worlds_do_not_depend_on_their_batch():
    """A world's numbers are the same alone, in a batch of its kind, and in reverse order."""
    specs = expand_runs(_short("puma560-sine", 0.8))
    together = run_lockstep(specs)
    backwards = run_lockstep(specs[::-1])[::-1]
    for i, spec in enumerate(specs):
        alone = run_lockstep([spec])[0]
        assert_same(alone, together[i])
        assert_same(alone, backwards[i])


def test_a_batch_gives_the_same_numbers_on_any_number_of_threads():
    """MuJoCo's batch steps the worlds on its own threads: one thread or two, every world's numbers
    are its single run's: a flat wall with friction, and worlds whose plant code reads its own data
    each period (a workpiece; force-based normal estimates on a tilted wall with friction)."""
    specs = expand_runs(_short("puma560-sine", 0.3)) + expand_runs(_short("ur5-cylinder-sine", 0.3))[:2]
    for estimate in ("force", "force_compensated"):
        tilted = _short("puma560-sine", 0.6, surface__tilt_error_deg=5.0, surface__normal_estimate=estimate)
        specs += [RunSpec(f"{estimate}-{s}", s, tilted) for s in ("fo-aic", "fuzzy-fo-aic")]
    one, two = run_lockstep(specs, threads=1), run_lockstep(specs, threads=2)
    for spec, a, b in zip(specs, one, two):
        single = run(spec)
        assert_same(single, a)
        assert_same(single, b)


def test_metrics_only_keeps_the_metric_traces():
    specs = expand_runs(_short("onedof-constant", 0.6))[:2]
    full, lean = run_lockstep(specs), run_lockstep(specs, traces=False)
    for a, b in zip(full, lean):
        assert set(b.traces) == {"t", "f_e", "f_d"} and b.signal_names == ()
        assert {k: v for k, v in a.metrics.items() if "wall" not in k and "real" not in k} == {
            k: v for k, v in b.metrics.items() if "wall" not in k and "real" not in k
        }


def test_a_batch_shares_one_control_period():
    a = _short("onedof-constant", 0.4)
    b = with_override(a, "timing.period_s", 0.002)
    with pytest.raises(ScenarioError, match="timing.period_s"):
        run_lockstep([RunSpec("a", "io-ic", a), RunSpec("b", "io-ic", b)])


class _Sometimes:
    """A plug-in that fails at t = 0.2 s in the worlds whose parameter says so."""

    name = "sometimes"

    def __init__(self, period_s, fail=0.0):
        self.period_s, self.fail = period_s, fail

    def reset(self):
        self.k, self.u = 0, 0.0

    def step(self, f_e, f_d):
        self.k += 1
        if self.fail and self.k * self.period_s > 0.2:
            raise RuntimeError("bad lane")
        self.u += 2e-6 * (f_d - f_e)
        return self.u

    def signals(self):
        return {"u_copy": self.u}


def test_a_failing_plug_in_stops_its_world_only(monkeypatch):
    module = type(sys)("ff_sometimes")
    module.Sometimes = _Sometimes
    monkeypatch.setitem(sys.modules, "ff_sometimes", module)
    base = _short("onedof-constant", 0.6)
    bad = dataclasses.replace(base, strategy_tables={"ff_sometimes:Sometimes": {"fail": 1.0}})
    specs = [RunSpec("ok", "ff_sometimes:Sometimes", base), RunSpec("bad", "ff_sometimes:Sometimes", bad),
             RunSpec("io-ic", "io-ic", base)]  # fmt: skip
    results = run_lockstep(specs)
    assert results[1].stop_reason.startswith("strategy_error: RuntimeError: bad lane at t = 0.2")
    for spec, result in zip(specs, results):
        assert_same(run(spec), result)


def _study(tmp_path: Path, base: str, samples: int, duration: float) -> Path:
    path = tmp_path / f"{base}-study.toml"
    path.write_text(
        f'[scenario]\nextends = "{SCENARIOS / base}.toml"\nname = "lockstep"\n'
        f"[timing]\nduration_s = {duration}\ncontact_stage_s = {duration / 2}\n"
        f'[study]\nsamples = {samples}\nseed = 2\nsampler = "sobol"\n[study.vary]\n'
        '"surface.location_error_m" = { uniform = [-0.004, -0.001] }\n'
        '"sensor.noise_std_n" = { uniform = [0.0, 0.2] }\n"plant.model_mass_scale" = { uniform = [0.8, 1.0] }\n'
        '"plant.force_feedforward" = { choice = [false, true] }\n"strategy.impedance.damping" = { uniform = [30, 130] }\n'
        '"plant.start_offset_m" = { uniform = [0.0, 0.005] }\n"plant.approach" = { choice = ["step", "ramp"] }\n'
        '"plant.approach_speed_m_s" = { loguniform = [0.005, 0.05] }\n'
    )
    return path


@pytest.mark.parametrize(("base", "samples", "duration"), [("onedof-sine", 8, 0.6), ("puma560-sine", 4, 0.5)])
def test_study_tables_are_identical_across_engines_and_jobs(tmp_path, base, samples, duration):
    study = load_study(_study(tmp_path, base, samples, duration))
    tables = {}
    for engine, jobs in (("run", 1), ("batch", 1), ("batch", 2)):
        out = tmp_path / f"{engine}-{jobs}"
        out.mkdir()
        run_study(study, out, jobs=jobs, engine=engine)
        tables[(engine, jobs)] = (out / "study.parquet").read_bytes()
    assert len(set(tables.values())) == 1
    assert pq.read_table(tmp_path / "batch-1" / "study.parquet").num_rows == samples * 6


def test_the_example_plug_in_runs_in_a_batched_study(tmp_path, monkeypatch):
    """The scalar-only example (PI force control) in a lockstep study: the per-run engine's numbers."""
    monkeypatch.syspath_prepend(str(EXAMPLE))
    path = _study(tmp_path, "onedof-constant", 4, 0.8)
    study = load_study(path, strategies=["pi_force_control:PIForceControl", "io-aic"])
    outs = []
    for engine in ("run", "batch"):
        out = tmp_path / engine
        out.mkdir()
        _, table = run_study(study, out, engine=engine)
        outs.append((out / "study.parquet").read_bytes())
        assert table.num_rows == 8 and not any(table.column("failed").to_pylist()[::2])
    assert outs[0] == outs[1]


def test_bench_engine_batch_gives_the_per_run_records(tmp_path):
    """``bench --engine batch``: the runs of each plant in lockstep batches, two workers; every
    record but the wall clock equal to ``--engine run``'s."""
    import json

    from fuzzy_foaic.cli import main

    short = ["--set", "timing.duration_s=0.6", "--set", "timing.contact_stage_s=0.3"]
    docs = {}
    for engine in ("run", "batch"):
        out = tmp_path / engine
        assert main(["bench", "onedof-sine", "puma560-constant", *short, "--jobs", "2", "--engine", engine,
                     "--out", str(out)]) == 0  # fmt: skip
        docs[engine] = json.loads((out / "results.json").read_text())["runs"]
    assert len(docs["run"]) == len(docs["batch"]) == 12
    for a, b in zip(docs["run"], docs["batch"]):
        for rec in (a, b):
            for key in ("wall_time_s", "real_time_factor"):
                rec["metrics"].pop(key)
        assert a == b


def test_bench_engine_batch_refuses_recordings(tmp_path, capsys):
    from fuzzy_foaic.cli import main

    assert main(["bench", "onedof-sine", "--engine", "batch", "--rerun", str(tmp_path / "rec"),
                 "--out", str(tmp_path / "out")]) == 2  # fmt: skip
    assert "--engine batch: not with --rerun" in capsys.readouterr().err


@pytest.mark.parametrize("nv", [1, 5, 6, 7])
def test_the_ik_step_is_mujocos_dense_routines_bit_for_bit(nv):
    """``plants.ik_step.damped_axis_steps`` over a stack of worlds: the task error, then MuJoCo's
    ``mju_mulMatMatT`` + lambda^2 I, ``mju_cholFactor`` + ``mju_cholSolve`` and ``mju_mulMatTVec``,
    bit for bit the C routines called world by world; no step where the error is below the tolerance."""
    import mujoco

    from fuzzy_foaic.plants.ik_step import damped_axis_steps

    rng = np.random.default_rng(nv)
    worlds = 50
    pose = np.zeros((worlds, 4, 4))
    for k in range(worlds):
        pose[k, :3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    pose[:, :3, 3] = rng.normal(size=(worlds, 3))
    jac = rng.normal(size=(worlds, 6, nv))
    target = rng.normal(size=(worlds, 3))
    axis = rng.normal(size=(worlds, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    lambda2 = rng.uniform(1e-8, 1e-2, worlds)
    tolerance = np.full(worlds, 1e-10)
    tolerance[7] = 1e3  # this world's error is below it: no step
    q0 = rng.normal(size=(worlds, nv))
    q, error = q0.copy(), np.empty(worlds)
    damped_axis_steps(pose, jac, target, axis, lambda2, tolerance, q, error)
    for k in range(worlds):
        rot, d = pose[k, :3, :3], target[k] - pose[k, :3, 3]
        e, a = rot.T @ d, rot.T @ axis[k]  # R^T d and R^T a (three products each, as the step sums them)
        err = np.array([e[0], e[1], e[2], -a[1], a[0]])
        assert error[k] == pytest.approx(np.linalg.norm(err), rel=1e-14)
        g, x, dq = np.zeros((5, 5)), np.zeros(5), np.zeros(nv)
        mujoco.mju_mulMatMatT(g, jac[k, :5], jac[k, :5])
        g += lambda2[k] * np.eye(5)
        mujoco.mju_cholFactor(g, mujoco.mjMINVAL)
        ours = np.empty(worlds)
        one = q0[k : k + 1].copy()
        damped_axis_steps(pose[k : k + 1], jac[k : k + 1], target[k : k + 1], axis[k : k + 1], lambda2[k : k + 1],
                          tolerance[k : k + 1], one, ours)  # fmt: skip
        assert np.array_equal(one[0], q[k])  # a world alone: the same bits as in the stack
        if k == 7:
            assert np.array_equal(q[k], q0[k])
            continue
        # the C routines on this world's own error as the step computed it
        err_c = _task_error_of(pose[k], target[k], axis[k])
        mujoco.mju_cholSolve(x, g, err_c)
        mujoco.mju_mulMatTVec(dq, jac[k, :5].copy(), x)
        assert np.array_equal(q[k], q0[k] + dq)


def _task_error_of(pose, target, axis):
    """The tool-axis task's error ``(e0, e1, e2, -d1, d0)`` in the order of the step's own sums."""
    r, (dx, dy, dz), (ax, ay, az) = pose[:3, :3].tolist(), (target - pose[:3, 3]).tolist(), axis.tolist()
    e = [r[0][i] * dx + r[1][i] * dy + r[2][i] * dz for i in range(3)]
    d = [r[0][i] * ax + r[1][i] * ay + r[2][i] * az for i in range(2)]
    return np.array([e[0], e[1], e[2], -d[1], d[0]])


@pytest.mark.parametrize("n", [1, 3, 4, 5, 7, 8, 9, 12, 13])
def test_the_compiled_cholesky_solve_is_mujocos_at_every_size(n):
    """``plants.ik_step.chol_factor`` + ``chol_solve`` bit for bit ``mju_cholFactor`` + ``mju_cholSolve``
    for every shape of MuJoCo 4.1.0's solve: rows of fewer than four, whole blocks of four and the rows
    past them (the IK solves 5 x 5; the sizes above reach the blocks' own update, from 8), a deficient
    diagonal too."""
    import mujoco

    from fuzzy_foaic.plants.ik_step import chol_factor, chol_solve

    rng = np.random.default_rng(100 + n)
    a = rng.normal(size=(40, n, n + 2))
    mat = a @ a.transpose(0, 2, 1) + 1e-3 * np.eye(n)
    mat[0] = 0.0  # every diagonal below mindiag: the factor's deficient branch
    vec = rng.normal(size=(40, n))
    mindiag = 1e-6
    for k in range(40):
        g, x = mat[k].copy(), np.zeros(n)
        mujoco.mju_cholFactor(g, mindiag)
        mujoco.mju_cholSolve(x, g, vec[k])
        ours, y = mat[k].copy(), np.zeros(n)
        chol_factor(ours, mindiag)
        chol_solve(y, ours, vec[k].copy())
        assert np.array_equal(np.tril(g), np.tril(ours)), k
        assert np.array_equal(x, y), k


class _BatchedPI:
    """A plug-in with both forms, one arithmetic: floats for one world, arrays for ``batch()``."""

    name = "batched-pi"

    def __init__(self, period_s, kp=2e-6, ki=2e-4, fail_after_s=0.0):
        self.period_s, self.kp, self.ki, self.fail_after_s = period_s, kp, ki, fail_after_s

    @classmethod
    def batch(cls, period_s, parameters):
        pick = lambda key, default: np.array([p.get(key, default) for p in parameters], dtype=float)  # noqa: E731
        return cls(period_s, pick("kp", 2e-6), pick("ki", 2e-4), float(max(p.get("fail_after_s", 0.0) for p in parameters)))

    def reset(self):
        self.k, self.integral = 0, 0.0 * self.kp

    def step(self, f_e, f_d):
        self.k += 1
        if self.fail_after_s and self.k * self.period_s > self.fail_after_s:
            raise RuntimeError("saturated")
        c = f_d - f_e
        self.integral = self.integral + c * self.period_s
        return self.kp * c + self.ki * self.integral

    def signals(self):
        return {"integral_n_s": self.integral}


def test_a_plug_in_s_own_batched_form_gives_its_single_runs(monkeypatch):
    module = type(sys)("ff_batched")
    module.BatchedPI = _BatchedPI
    monkeypatch.setitem(sys.modules, "ff_batched", module)
    base = _short("onedof-sine", 0.6)
    tuned = dataclasses.replace(base, strategy_tables={"ff_batched:BatchedPI": {"kp": 4e-6}})
    specs = [RunSpec("a", "ff_batched:BatchedPI", base), RunSpec("b", "ff_batched:BatchedPI", tuned),
             RunSpec("io-aic", "io-aic", base)]  # fmt: skip
    for spec, result in zip(specs, run_lockstep(specs)):
        assert_same(run(spec), result)
    assert run_lockstep(specs)[0].signal_names == ("integral_n_s",)
    failing = dataclasses.replace(base, strategy_tables={"ff_batched:BatchedPI": {"fail_after_s": 0.2}})
    results = run_lockstep([RunSpec("f", "ff_batched:BatchedPI", failing), RunSpec("io-aic", "io-aic", base)])
    assert results[0].stop_reason.startswith("strategy_error: RuntimeError: saturated at t = 0.2")
    assert_same(run(RunSpec("io-aic", "io-aic", base)), results[1])


def test_the_cpu_physics_provider_offers_the_whole_physics_interface():
    """``BatchPhysics`` is a ``Physics`` (every member of the interface), with and without the
    friction actuators, and its per-period fields have the interface's shapes: the surface
    ``solref`` (n, 2), the friction's gears (n, k, 3), dampers (n, k) and limits (n, k, 2) with
    k = 4 actuators, or none, and they hold the plants' own model values."""
    from fuzzy_foaic.plants import make_plant
    from fuzzy_foaic.plants.physics import BatchPhysics
    from fuzzy_foaic.plants.provider import Physics

    for name, k in (("onedof-constant", 0), ("puma560-constant", 4)):
        plants = [make_plant(_short(name, 0.2)) for _ in range(3)]
        physics = BatchPhysics(plants)
        assert isinstance(physics, Physics), name
        assert physics.time.shape == (3,) and physics.solref.shape == (3, 2)
        assert physics.gear.shape == (3, k, 3) and physics.bias.shape == (3, k) and physics.range.shape == (3, k, 2)
        m = plants[0].model
        assert np.array_equal(physics.solref[0], m.geom_solref[plants[0].surface.geom_id])
        assert np.array_equal(physics.bias[0], m.actuator_biasprm[m.nu - k :, 2])


def test_a_world_loaded_in_place_steps_as_its_own_mujoco_model():
    """A world that takes a new plant in place (the vector environment's next episode) may differ
    from the batch's model in a per-world field its first worlds shared (the joints' friction loss,
    a plant's own edit), or come from another compiled workpiece of the same structure. Stepped in
    the batch, it gives what ``mj_step`` on its own model and data gives, bit for bit."""
    import mujoco

    from fuzzy_foaic.plants import make_plant
    from fuzzy_foaic.plants.physics import BatchPhysics

    for name, change in (("onedof-constant", {"plant.coulomb_friction_scale": 0.5}),
                         ("puma560-cylinder-constant", {"surface.location_error_m": -0.003})):  # fmt: skip
        sc = _short(name, 0.2)
        physics = BatchPhysics([make_plant(sc), make_plant(sc)])
        other = sc
        for key, value in change.items():
            other = with_override(other, key, value)
        newcomer, alone = make_plant(other), make_plant(other)
        assert newcomer.structure == physics.plants[0].structure
        physics.load(0, newcomer)
        rows = np.array([0, 1])
        tau = np.tile(np.linspace(-5.0, 5.0, alone.model.nv), (2, 1))
        for _ in range(20):
            physics.step(rows, tau)
            alone.data.ctrl[: alone.model.nv] = tau[0]
            mujoco.mj_step(alone.model, alone.data, alone.substeps)
            assert np.array_equal(physics.qpos[0], alone.data.qpos)
            assert np.array_equal(physics.sensordata[0], alone.data.sensordata)
