"""Studies on Ray: a real local Ray instance (started once for the module), results bit for bit
those of the local process pool; the CLI joins an existing instance with --address."""

import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from conftest import SAFETY_S

ray = pytest.importorskip("ray")

from fuzzy_foaic.study import load_study, run_study  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "onedof-constant.toml"


@pytest.fixture(scope="module")
def ray_instance():
    ctx = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ctx
    finally:
        ray.shutdown()


def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(
        f'[scenario]\nextends = "{BASE}"\nname = "tiny"\n[timing]\nduration_s = 0.6\ncontact_stage_s = 0.3\n'
        '[study]\nsamples = 4\nseed = 5\nsampler = "sobol"\nstrategies = ["io-aic", "fuzzy-fo-aic"]\n'
        '[study.vary]\n"surface.location_error_m" = { uniform = [-0.004, -0.001] }\n'
        '"sensor.noise_std_n" = { uniform = [0.0, 0.3] }\n"plant.force_feedforward" = { choice = [false, true] }\n'
    )
    return path


def test_ray_gives_the_local_results_bit_for_bit(tmp_path, ray_instance):
    """Ray's tasks run their batches in lockstep (the default engine); the local pool here runs one
    run after the other (``engine="run"``): the same file, byte for byte."""
    study = load_study(tiny(tmp_path))
    local, on_ray = tmp_path / "local", tmp_path / "ray"
    local.mkdir()
    on_ray.mkdir()
    _, t_local = run_study(study, local, executor="local", jobs=2, engine="run")
    plan, t_ray = run_study(study, on_ray, executor="ray", jobs=2)
    assert plan.ran == 8 and t_ray.num_rows == 8
    assert t_ray.equals(t_local)
    assert (local / "study.parquet").read_bytes() == (on_ray / "study.parquet").read_bytes()
    assert ray.is_initialized()  # an instance it did not start is left running


def test_cli_joins_an_existing_instance_with_address(tmp_path, ray_instance):
    out = tmp_path / "cli"
    address = ray_instance.address_info["gcs_address"]
    cmd = [sys.executable, "-m", "fuzzy_foaic", "study", str(tiny(tmp_path)), "--executor", "ray",
           "--address", address, "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=SAFETY_S)
    assert proc.returncode == 0, proc.stderr
    assert pq.read_table(out / "study.parquet").num_rows == 8
    assert (out / "summary.md").is_file()
    # it joined this instance (an unreachable --address is an error, see below) and left it running
    assert ray.cluster_resources().get("CPU") == 2
    assert ray.get(ray.remote(lambda: 1).remote()) == 1


def test_unreachable_address_is_one_error_line(tmp_path):
    cmd = [sys.executable, "-m", "fuzzy_foaic", "study", str(tiny(tmp_path)), "--executor", "ray",
           "--address", "ray://127.0.0.1:1", "--connect-timeout", "1", "--out", str(tmp_path / "x")]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=SAFETY_S)
    lines = proc.stderr.strip().splitlines()
    # issue 28: the bounded wait for the cluster comes before Ray's own (exit 2: a bad --address)
    assert proc.returncode == 2 and lines == ["error: --address ray://127.0.0.1:1: no Ray cluster answered within 1 s"]
    assert "Traceback" not in proc.stderr


def test_a_sample_that_clashes_in_a_ray_task_is_its_one_line_error(tmp_path, ray_instance):
    """The task builds its samples' scenarios: a clash between two keys (each valid alone) reaches the
    driver as the same :class:`ScenarioError` line as on the local pool, not Ray's traceback."""
    from fuzzy_foaic.scenario import ScenarioError

    path = tmp_path / "clash.toml"
    path.write_text(
        f'[scenario]\nextends = "{BASE}"\nname = "clash"\n[timing]\nduration_s = 0.5\ncontact_stage_s = 0.3\n'
        "[plant]\nmax_excursion_m = 0.04\n"
        '[study]\nsamples = 16\nseed = 0\nsampler = "random"\nstrategies = ["io-aic", "fuzzy-fo-aic"]\n'
        '[study.vary]\n"surface.location_error_m" = { uniform = [-0.03, -0.001] }\n'
        '"plant.start_offset_m" = { uniform = [0.0, 0.03] }\n'
    )
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(ScenarioError) as info:
        run_study(load_study(path), out, executor="ray", jobs=2)
    assert str(info.value).startswith("study sample 4: plant.max_excursion_m = 0.04: the tip starts")
    # the batches that finished before the failing one was seen are kept (which ones is Ray's
    # scheduling: a later sample's batch may finish first); the failing sample has no row
    table = pq.read_table(out / "study.parquet")
    assert 4 not in table.column("sample").to_pylist()
    assert table.column("stable").null_count == 0
