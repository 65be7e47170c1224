"""The installable package: the wheel holds the models and scenarios and runs from anywhere;
the control layer imports no simulator."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import SAFETY_S

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory):
    """The built wheel, unpacked alone into a folder (the checkout is not on the path)."""
    out = tmp_path_factory.mktemp("wheel")
    # build from a copy: setuptools' build/ folder must not linger in the checkout (stale files)
    src = out / "src"
    top = {".venv", ".git", "build", "results", "recordings", "report", "test-artifacts"}  # the checkout's own

    def ignore(folder, names):  # those names at the top only: fuzzy_foaic/report/ is part of the package
        here = {n for n in names if n == "__pycache__" or n.endswith(".egg-info")}
        return here | (top & set(names) if Path(folder) == ROOT else set())

    shutil.copytree(ROOT, src, symlinks=True, ignore=ignore)
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w", str(out), str(src)],
        capture_output=True, text=True, timeout=SAFETY_S,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    (wheel,) = out.glob("fuzzy_foaic-*.whl")
    site = out / "site"
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        zf.extractall(site)
    return wheel, names, site


def test_wheel_holds_models_scenarios_and_lock(wheel_site):
    _, names, _ = wheel_site
    for model in (ROOT / "models").glob("*.xml"):
        assert f"fuzzy_foaic/models/{model.name}" in names
    for sc in (ROOT / "scenarios").rglob("*.toml"):
        assert f"fuzzy_foaic/scenarios/{sc.relative_to(ROOT / 'scenarios').as_posix()}" in names
    assert "fuzzy_foaic/requirements.lock" in names
    assert "fuzzy_foaic/control/interface.py" in names


def _from_wheel(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(
        [sys.executable, "-m", "fuzzy_foaic", *args], capture_output=True, text=True, timeout=SAFETY_S, cwd=cwd, env=env
    )


def test_wheel_lists_and_runs_from_another_directory(wheel_site, tmp_path):
    _, _, site = wheel_site
    where = subprocess.run(
        [sys.executable, "-c", "import fuzzy_foaic; print(fuzzy_foaic.__file__)"],
        capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(site)},
    )  # fmt: skip
    assert Path(where.stdout.strip()).is_relative_to(site), "the wheel's copy must be the one imported"
    listed = _from_wheel(site, tmp_path, "list")
    assert listed.returncode == 0, listed.stderr
    for sc in (ROOT / "scenarios").rglob("*.toml"):
        assert sc.relative_to(ROOT / "scenarios").as_posix() in listed.stdout
    ran = _from_wheel(
        site, tmp_path, "run", "onedof-constant", "--strategy", "io-ic", "--set", "timing.duration_s=0.5",
        "--set", "timing.contact_stage_s=0.25", "--out", "out",
    )  # fmt: skip
    assert ran.returncode == 0, ran.stderr
    assert (tmp_path / "out" / "results.json").is_file()


def test_control_layer_imports_no_simulator():
    code = (
        "import sys, fuzzy_foaic.control, fuzzy_foaic.control.registry, fuzzy_foaic.control.builtin_laws;"
        "bad = [m for m in ('mujoco', 'pinocchio', 'rerun') if m in sys.modules];"
        "print(','.join(bad)); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=SAFETY_S)
    assert proc.returncode == 0, f"fuzzy_foaic.control imported {proc.stdout.strip()}"


def test_the_code_digest_of_the_wheel_is_the_checkouts(wheel_site, tmp_path):
    """The protocol identity's code digest reads the package's sources, not git: a wheel of the same
    code gives the same digest (``fuzzy-foaic evaluate`` results agree between the two)."""
    from fuzzy_foaic.evaluate.protocol import code_digest

    _, _, site = wheel_site
    proc = subprocess.run(
        [sys.executable, "-c", "from fuzzy_foaic.evaluate.protocol import code_digest; print(code_digest()['sha256'])"],
        capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(site)}, timeout=SAFETY_S,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == code_digest()["sha256"]
