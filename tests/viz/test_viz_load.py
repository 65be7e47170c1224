"""Reading recordings back (``fuzzy_foaic.viz.load``) and finding the viewer installed with the package."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import SAFETY_S

from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.viz import load
from fuzzy_foaic.viz.recording import SIGNALS, open_hint, viewer_available, viewer_command, write_recording


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    sc = load_scenario("scenarios/onedof-slope.toml", {"timing.duration_s": 1.2, "timing.contact_stage_s": 0.5})
    results = [run(RunSpec(n, n, sc), capture_scene=True) for n in ("io-ic", "fuzzy-fo-aic")]
    path = tmp_path_factory.mktemp("viz") / "slope.rrd"
    write_recording(path, results)
    return path, results


def test_load_returns_the_traces_of_the_recorded_runs(recorded):
    path, results = recorded
    runs = load(path)
    assert sorted(runs) == sorted(r.spec.label for r in results)
    for r in results:
        got = runs[r.spec.label]
        assert set(got) == {"t", *SIGNALS}
        np.testing.assert_allclose(got["t"], r.traces["t"], rtol=0, atol=1e-9)  # stored in ns
        for name in ("f_e", "f_obs", "f_d", "k_e", "sigma", "rho", "u", "x_c", "x"):
            np.testing.assert_array_equal(got[name], r.traces[name], err_msg=name)
        np.testing.assert_array_equal(got["force_error"], r.traces["f_d"] - r.traces["f_e"])


def test_load_of_a_missing_file_names_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.rrd"):
        load(tmp_path / "nothere.rrd")


def test_viewer_is_the_script_beside_the_interpreter():
    cmd = viewer_command()
    beside = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if beside.is_file():
        assert cmd == [str(beside)]
    else:
        assert cmd == [sys.executable, "-m", "rerun"]
    # it runs as given, without PATH (an empty PATH cannot find a `rerun`)
    proc = subprocess.run(cmd + ["--version"], capture_output=True, text=True, env={"PATH": ""}, timeout=SAFETY_S)
    assert proc.returncode == 0 and "rerun" in proc.stdout.lower()


def test_viewer_falls_back_to_the_module_when_no_script_is_beside(tmp_path):
    python = tmp_path / "bin" / "python"
    python.parent.mkdir()
    python.symlink_to(sys.executable)
    cmd = viewer_command(str(python))
    assert cmd == [str(python), "-m", "rerun"]
    proc = subprocess.run([sys.executable, *cmd[1:], "--version"], capture_output=True, text=True, env={"PATH": ""}, timeout=SAFETY_S)
    assert proc.returncode == 0 and "rerun" in proc.stdout.lower()


def test_open_hint_is_a_command_line_that_runs_as_written(tmp_path, monkeypatch):
    rrd = tmp_path / "a b.rrd"  # a space: the hint must quote it
    hint = open_hint(rrd)
    argv = shlex.split(hint)
    assert argv[-1] == str(rrd)
    assert Path(argv[0]).resolve() == Path(viewer_command()[0]).resolve()
    monkeypatch.chdir(Path(sys.executable).parent.parent.parent)  # the checkout: the hint becomes relative
    argv, full = shlex.split(open_hint("recordings/x.rrd")), viewer_command()
    assert argv[-1] == "recordings/x.rrd" and len(argv) == len(full) + 1 and argv[1:-1] == full[1:]
    assert Path(argv[0]).resolve() == Path(full[0]).resolve()
    if len(full) == 1 and Path(full[0]).is_relative_to(Path.cwd()):
        assert not os.path.isabs(argv[0])  # shown relative (.venv/bin/rerun), still a path, not a PATH look-up
        assert os.sep in argv[0]


def test_no_display_means_no_viewer(monkeypatch):
    if os.name != "posix" or sys.platform == "darwin":
        pytest.skip("the display check is for X11/Wayland")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert viewer_available() is False
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setenv("PATH", "")  # the viewer is found beside the interpreter, not on PATH
    assert viewer_available() is True
