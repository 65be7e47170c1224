"""The warp backend (MuJoCo Warp, float32, on Warp's CPU device) against the mujoco backend (C MuJoCo, float64).

The two backends simulate the same worlds with the same strategies, sensors and checks; only the
physics, the inner loop's dynamics and the IK's kinematics move to the device, in float32. The
tolerances are ``docs/warp.md``'s, derived there:

- stop reasons equal, the contact time within one control period;
- each force metric within ``max(1e-2 N, 3 S)`` and each percentage metric within
  ``max(0.1 point, 3 S)``, where ``S`` is how far the same metric of the same world moves on the
  mujoco backend itself under a perturbation of float32's size: sensor noise of 2e-3 N standard
  deviation (MuJoCo Warp's contact force against C MuJoCo's on one state), the largest over 3 seeds.
  The fuzzy laws amplify a small perturbation (their rate input), the others do not: ``S`` is
  measured per world, not assumed.

The kinematics and dynamics are checked against Pinocchio, the controller's model of the mujoco
backend, at float32's resolution.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from fuzzy_foaic.bench.batch import run_lockstep
from fuzzy_foaic.bench.runner import plan
from fuzzy_foaic.plants.factory import make_plant
from fuzzy_foaic.plants.warp import WarpPhysics
from fuzzy_foaic.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SHORT = {"timing.duration_s": 0.5, "timing.contact_stage_s": 0.25, "timing.physics_dt_s": 0.004}
"""Short runs, one physics step a period: the CPU device steps slowly (``docs/warp.md``)."""
FORCE_TOL_N = 1e-2
PCT_TOL = 0.1
FLOAT32_FORCE_N = 2e-3
"""The sensor noise [N] standing for float32's perturbation of the contact force (``docs/warp.md``)."""
SEEDS = 3
MARGIN = 3.0
FORCE_METRICS = ("peak_force_n", "rms_error_n", "max_abs_error_n")
PCT_METRICS = ("overshoot_pct", "overshoot_settled_pct", "rms_error_pct", "max_error_pct")
CASES = {
    "puma560-sine": False, "ur5-cylinder-sine": False, "panda-constant": False,  # each plant, each workpiece
    "puma560-cylinder-constant": True, "ur5-constant": True, "panda-cylinder-sine": True,
}  # fmt: skip
"""The scenarios (every plant on the wall and on the cylinder): ``True`` marks ``slow`` (``make test-all``)."""


def _specs(name: str, **extra):
    return plan([load_scenario(SCENARIOS / f"{name}.toml", {**SHORT, **extra})], None)  # the six strategies


def _sensitivity(name: str, ref, extra: dict) -> list[dict[str, float]]:
    """Per world, how far each metric moves on the mujoco backend under float32-sized sensor noise."""
    out = [dict.fromkeys(FORCE_METRICS + PCT_METRICS, 0.0) for _ in ref]
    for seed in range(SEEDS):
        noise = {"sensor.noise_std_n": FLOAT32_FORCE_N, "scenario.seed": seed}
        noisy = run_lockstep(_specs(name, **extra, **noise), traces=False)
        for i, (a, b) in enumerate(zip(ref, noisy)):
            for m in out[i]:
                if a.metrics[m] is not None and b.metrics[m] is not None:
                    out[i][m] = max(out[i][m], abs(a.metrics[m] - b.metrics[m]))
    return out


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if slow else n for n, slow in CASES.items()]
)
def test_warp_metrics_agree_with_mujoco(name):
    _assert_agree(name, {})


OPTIONS = {
    "lowpass-guard": ("ur5-cylinder-sine", {"sensor.lowpass": "first-order", "sensor.filter_coefficient": 0.2,
                                            "plant.force_guard_n": 15.0}, False),
    "tilted": ("puma560-sine", {"surface.tilt_error_deg": 3.0}, True),
    "freeform": ("puma560-freeform-sine", {}, True),
    "feedforward-delay": ("puma560-constant", {"plant.force_feedforward": True, "sensor.delay_samples": 1}, True),
}  # fmt: skip
"""The polishing options on the device (``docs/polishing.md``): the sensor stages and the guard (host
code on device readings), a tilted wall and the freeform patch (their geometry per world through the
plant's mirrored data), the ``J^T f`` feed-forward; ``True`` marks ``slow``."""


@pytest.mark.parametrize(
    "case", [pytest.param(c, marks=pytest.mark.slow) if slow else c for c, (_, _, slow) in OPTIONS.items()]
)
def test_warp_metrics_agree_with_mujoco_under_the_polishing_options(case):
    name, extra, _ = OPTIONS[case]
    _assert_agree(name, extra)


def _assert_agree(name: str, extra: dict) -> None:
    specs = _specs(name, **extra)
    assert len(specs) == 6
    ref = run_lockstep(specs, traces=False)
    dev = run_lockstep(specs, traces=False, backend="warp:cpu")
    sensitivity = _sensitivity(name, ref, extra)
    period = specs[0].scenario.timing.period_s
    for a, b, s in zip(ref, dev, sensitivity):
        label = a.spec.label
        assert b.stop_reason == a.stop_reason, label
        assert a.traces["f_e"].shape == b.traces["f_e"].shape, label
        for metric, floor in [(m, FORCE_TOL_N) for m in FORCE_METRICS] + [(m, PCT_TOL) for m in PCT_METRICS]:
            x, y = a.metrics[metric], b.metrics[metric]
            assert (x is None) == (y is None), (label, metric)
            if x is not None:
                assert abs(x - y) <= max(floor, MARGIN * s[metric]), (label, metric, x, y, s[metric])
        ca, cb = a.metrics["contact_time_s"], b.metrics["contact_time_s"]
        assert (ca is None) == (cb is None) and (ca is None or abs(ca - cb) <= period + 1e-12), label


def _physics(name: str, scales: list[float]) -> WarpPhysics:
    plants = [make_plant(load_scenario(SCENARIOS / f"{name}.toml", {"plant.model_mass_scale": s})) for s in scales]
    return WarpPhysics(plants, "cpu")


@pytest.mark.parametrize("name", ["puma560-constant", "panda-constant"])
def test_warp_kinematics_and_dynamics_match_pinocchio(name):
    """The IK frame's placement and LOCAL Jacobian, and ``M(q) a + C(q, v) v + g(q)`` on the scaled
    controller model, from MuJoCo Warp, against Pinocchio's (float64) at random states: within
    float32's resolution (1e-5 m, 1e-5 per Jacobian entry, 1e-5 of the torque's scale)."""
    physics = _physics(name, [1.0, 0.9, 1.15])
    rng = np.random.default_rng(7)
    n, nv = len(physics.plants), physics.nv
    # one random state for every world: their torques then differ by their mass scales only
    q = np.tile(physics.plants[0].data.qpos + 0.2 * rng.standard_normal(nv), (n, 1))
    v = np.tile(rng.standard_normal(nv), (n, 1))
    a = np.tile(rng.standard_normal(nv), (n, 1))
    listed = list(range(n))
    pose, jac = physics.frame_kinematics(listed, q)
    physics.host["qpos"][:] = q
    physics.host["qvel"][:] = v
    tau = physics.inverse_dynamics(listed, a)
    for j, p in enumerate(physics.plants):
        model, data, fid = p._ik.model, p._ik.data, p._ik.frame_id
        pin.computeJointJacobians(model, data, q[j])
        ref_pose = pin.updateFramePlacement(model, data, fid).homogeneous
        ref_jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        assert np.max(np.abs(pose[j] - ref_pose)) <= 1e-5
        assert np.max(np.abs(jac[j] - ref_jac)) <= 1e-5
        ref_tau = pin.rnea(p.pin_model, p.pin_data, q[j], v[j], a[j])
        assert np.max(np.abs(tau[j] - ref_tau)) <= 1e-5 * max(1.0, np.max(np.abs(ref_tau)))
    # the masses are per world on the device: 15 % heavier, 15 % more rigid-body torque (the motors'
    # armature, in Pinocchio's rnea too, is not scaled)
    rigid = tau - physics.plants[0].model.dof_armature * a
    assert np.max(np.abs(rigid[2] - 1.15 * rigid[0])) <= 1e-4 * max(1.0, np.max(np.abs(rigid[0])))


def test_the_device_physics_provider_offers_the_whole_physics_interface():
    """``WarpPhysics`` is a ``Physics`` (every member of the interface), and the per-period fields
    the group writes (the surface ``solref``, the friction's gears, dampers and limits) are the rows
    of the device model's host copy that each step uploads, with the interface's shapes."""
    from fuzzy_foaic.plants.provider import Physics

    physics = _physics("puma560-constant", [1.0, 0.9])
    assert isinstance(physics, Physics)
    host, geom, rows = physics.truth.host, physics.plants[0].surface.geom_id, physics.plants[0].tip_friction.rows
    assert physics.solref.shape == (2, 2) and physics.gear.shape == (2, 4, 3)
    assert physics.bias.shape == (2, 4) and physics.range.shape == (2, 4, 2)
    physics.solref[1, 0] = -123.0
    physics.bias[1, 2] = -7.0
    physics.range[1, 3] = (-2.0, 2.0)
    assert host["geom_solref"][1, geom, 0] == -123.0 and host["actuator_biasprm"][1, rows, 2][2] == -7.0
    assert list(host["actuator_forcerange"][1, rows][3]) == [-2.0, 2.0]
    assert host["geom_solref"][0, geom, 0] != -123.0  # the other world's own


STUDY_ARGS = (
    "study", "puma560-uncertainty", "--samples", "2", "--strategy", "fo-aic", "--strategy", "fuzzy-fo-aic", "--jobs", "1",
    "--set", "timing.duration_s=0.5", "--set", "timing.contact_stage_s=0.25", "--set", "timing.physics_dt_s=0.004",
)  # fmt: skip


def test_a_warp_study_twice_gives_the_same_table_and_is_never_mixed_with_a_mujoco_one(tmp_path, capsys):
    import pyarrow.parquet as pq
    from conftest import cli, one_error_line

    tables = []
    for k in range(2):
        out = tmp_path / f"warp{k}"
        code, err = cli(capsys, *STUDY_ARGS, "--backend", "warp", "--device", "cpu", "--out", str(out))
        assert code == 0, err
        tables.append(pq.read_table(out / "study.parquet"))
    assert tables[0].num_rows == 4 and tables[0].equals(tables[1])
    mujoco = tmp_path / "mujoco"
    assert cli(capsys, *STUDY_ARGS, "--out", str(mujoco))[0] == 0
    assert not pq.read_table(mujoco / "study.parquet").equals(tables[0])  # float32 physics: other last digits
    # a resumed table must come from the same backend
    code, err = cli(capsys, *STUDY_ARGS, "--backend", "warp", "--device", "cpu", "--out", str(mujoco), "--resume")
    assert code == 2 and "--resume" in one_error_line(err)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (("--device", "cpu"), "--device cpu: only with --backend warp"),
        (("--backend", "warp", "--device", "cpu", "--engine", "run"), "--backend warp: only with --engine batch"),
        (("--backend", "warp", "--device", "cuda"), "--device cuda: no CUDA device is present"),
        (("--graph", "off"), "--graph off: only with --backend warp"),
        (("--deterministic", "off"), "--deterministic off: only with --backend warp"),
    ],
)
def test_backend_options_refused_with_one_line(tmp_path, capsys, extra, needle):
    import warp as wp
    from conftest import cli, one_error_line

    if needle.startswith("--device cuda") and wp.get_cuda_device_count() > 0:
        pytest.skip("a CUDA device is present: --device cuda is allowed here")
    code, err = cli(capsys, *STUDY_ARGS, *extra, "--out", str(tmp_path / "s"))
    assert code == 2
    assert needle in one_error_line(err)
    assert not (tmp_path / "s" / "study.parquet").exists()


def test_the_vector_environment_on_warp_follows_the_mujoco_one_through_its_autoreset():
    """Offsets chosen by the driver (no strategy to amplify a difference): the true force of every
    world and step within the force floor of the mujoco backend's, the episodes ending together,
    the second episode on the device through the restart of each world."""
    from fuzzy_foaic.gym import PolishingVectorEnv

    kwargs = {"scenario": "puma560-sine", "action_mode": "offset", "timing__duration_s": 0.2,
              "timing__contact_stage_s": 0.1, "timing__physics_dt_s": 0.004, "sensor__noise_std_n": 0.1}  # fmt: skip
    envs = [PolishingVectorEnv(2, backend=b, **kwargs) for b in ("mujoco", "warp:cpu")]
    rng = np.random.default_rng(5)
    for env in envs:
        env.reset(seed=4)
    ends = 0
    for _ in range(2 * 51 + 1):  # two episodes of at most 50 periods and the autoreset step between
        actions = rng.uniform(-1.0, 1.0, size=(2, *envs[0].single_action_space.shape)) * 0.2
        (_, _, te_a, tr_a, info_a), (_, _, te_b, tr_b, info_b) = (env.step(actions) for env in envs)
        assert np.array_equal(te_a, te_b) and np.array_equal(tr_a, tr_b)
        assert np.max(np.abs(info_a["f_e"] - info_b["f_e"])) <= FORCE_TOL_N
        ends += int(np.any(te_a | tr_a))
    assert ends >= 2  # a world restarted on the device and ran its next episode to its end


def test_a_device_study_forks_no_worker_and_its_table_on_two_jobs_is_that_of_one(tmp_path, capsys, monkeypatch):
    """One process drives the device: with ``--jobs 2`` no worker pool starts once Warp is
    initialised in the process (a CUDA context does not survive a fork), and the table is the one of
    ``--jobs 1``, byte for byte."""
    import pyarrow.parquet as pq
    from conftest import cli

    import fuzzy_foaic.bench.runner as runner
    from fuzzy_foaic.plants import warp

    started = []
    real = runner.worker_pool

    def spy(jobs):
        started.append(warp.initialised())
        return real(jobs)

    monkeypatch.setattr(runner, "worker_pool", spy)
    args = [a for a in STUDY_ARGS if a not in ("--jobs", "1")]
    args = [a.replace("duration_s=0.5", "duration_s=0.2").replace("stage_s=0.25", "stage_s=0.1") for a in args]
    tables = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        code, err = cli(capsys, *args, "--jobs", jobs, "--backend", "warp", "--device", "cpu", "--out", str(out))
        assert code == 0, err
        tables.append(pq.read_table(out / "study.parquet"))
    assert warp.initialised() and not any(started)
    assert tables[0].num_rows == 4 and tables[0].equals(tables[1])


def test_a_world_whose_device_buffers_overflow_stops_with_its_own_reason(monkeypatch):
    """No constraint row allotted to a world: the world that touches the surface overflows MuJoCo
    Warp's rows at its first contact (the mujoco backend's contact time, within two periods: float32)
    and stops as ``device_overflow``; the world that never touches ends as on the mujoco backend."""
    from fuzzy_foaic.plants import warp

    touching = next(s for s in _specs("puma560-sine") if s.strategy == "fo-aic")
    short = {"timing.duration_s": 0.1, "timing.contact_stage_s": 0.099}  # ends before its first touch
    apart = next(s for s in _specs("puma560-sine", **short) if s.strategy == "fuzzy-fo-aic")
    ref = run_lockstep([touching, apart], traces=False)
    assert ref[1].metrics["contact_time_s"] is None and ref[0].metrics["contact_time_s"] is not None
    monkeypatch.setattr(warp, "ROWS_PER_WORLD", 0)
    dev = run_lockstep([touching, apart], traces=False, backend="warp:cpu")
    reason = dev[0].stop_reason
    assert reason.startswith("device_overflow: ") and "constraint rows" in reason, reason
    t_stop = float(reason.rsplit("at t = ", 1)[1].split()[0])
    period = touching.scenario.timing.period_s
    assert 0.0 <= t_stop - ref[0].metrics["contact_time_s"] <= 2 * period + 1e-9, (t_stop, ref[0].metrics)
    assert dev[1].stop_reason == ref[1].stop_reason and not (dev[1].stop_reason or "").startswith("device_overflow")
    assert dev[1].traces["f_e"].shape == ref[1].traces["f_e"].shape  # to its end


def test_a_failed_graph_capture_steps_on_without_a_graph_after_one_warning_line(monkeypatch, capsys):
    """The capture forced on the CPU device and made to fail as CUDA fails on an allocation inside a
    conditional body: one warning line with the reason, then eager steps, the same numbers as
    without a graph."""
    import warp as wp

    from fuzzy_foaic.bench.batch import Lockstep

    specs = _specs("puma560-sine", **{"timing.duration_s": 0.1, "timing.contact_stage_s": 0.05})[3:5]
    eager = run_lockstep(specs, traces=False, backend="warp:cpu")
    batch = Lockstep(specs, traces=False, backend="warp:cpu")
    physics = batch.plants.groups[0].physics
    physics.graph = True  # as on CUDA: captured at the second period

    def fail(*args, **kwargs):
        raise RuntimeError("Conditional body graph contains an unsupported operation (memory allocation)")

    monkeypatch.setattr(wp, "capture_begin", fail)
    capsys.readouterr()
    fallen = batch.run()
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("warning: --backend warp: CUDA graph capture failed"), lines
    assert "memory allocation" in lines[0] and "without a graph" in lines[0]
    assert not physics.graph
    for a, b in zip(eager, fallen):
        assert a.stop_reason == b.stop_reason and np.array_equal(a.traces["f_e"], b.traces["f_e"])


def test_the_determinism_and_graph_settings_reach_the_device_group(monkeypatch):
    import mujoco_warp as mjw

    from fuzzy_foaic.plants import warp

    assert _physics("puma560-constant", [1.0]).truth.device_model.opt.deterministic == int(mjw.DeterminismType.ALL)
    monkeypatch.setenv(warp.DETERMINISTIC_ENV, "off")
    physics = _physics("puma560-constant", [1.0])
    assert physics.truth.device_model.opt.deterministic == int(mjw.DeterminismType.NONE)
    assert not physics.graph  # no graph on the CPU device


def test_no_cuda_device_is_refused_with_warps_own_reason(tmp_path, capsys):
    """Warp's native library says why it found no CUDA device (a fresh process shows it); the
    one-line error carries it instead of swallowing it."""
    import subprocess
    import sys

    from conftest import cli, one_error_line

    probe = "import warp; warp.config.quiet = True; warp.init(); print('cuda devices:', warp.get_cuda_device_count())"
    said = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    if "cuda devices: 0" not in said.stdout.splitlines():
        pytest.skip("a CUDA device is present here")
    reason = next((line.strip() for line in said.stderr.splitlines() if line.strip()), "")
    if not reason:
        pytest.skip("Warp gives no reason on this machine")
    code, err = cli(capsys, *STUDY_ARGS, "--backend", "warp", "--device", "cuda", "--out", str(tmp_path / "s"))
    assert code == 2 and reason in one_error_line(err)


def test_the_host_syncs_per_period_are_those_docs_warp_md_counts(monkeypatch):
    """Every read of a device array (``.numpy()``) and every upload (``.assign()``) of one period,
    counted on the PUMA 560 wall (the friction model on, whose reads come with the state's): three
    reads and three uploads, before the first touch and in contact alike (``docs/warp.md``)."""
    import warp as wp

    from fuzzy_foaic.bench.batch import Lockstep

    counts = {"read": 0, "upload": 0}
    numpy, assign = wp.array.numpy, wp.array.assign

    def counted(kind, method):
        def call(self, *args, **kwargs):
            counts[kind] += 1
            return method(self, *args, **kwargs)

        return call

    specs = _specs("puma560-sine")[3:5]  # FO-IC and FO-AIC: the first to touch
    batch = Lockstep(specs, traces=False, backend="warp:cpu")
    monkeypatch.setattr(wp.array, "numpy", counted("read", numpy))
    monkeypatch.setattr(wp.array, "assign", counted("upload", assign))
    measured = []
    for periods in (3, 8, 9, 5):  # warm-up, before the first touch (periods 3-10), on to contact, in contact (20-24)
        counts.update(read=0, upload=0)
        batch.run(max_periods=periods)
        measured.append((counts["read"] / periods, counts["upload"] / periods))
    touch = [r.metrics["contact_time_s"] for r in run_lockstep(specs, traces=False)]  # the float64 engine's
    period = specs[0].scenario.timing.period_s
    assert 11 * period < min(touch) and max(touch) < 20 * period, touch
    assert measured[1] == (3, 3) and measured[3] == (3, 3), measured
