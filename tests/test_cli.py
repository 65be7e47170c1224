"""The command line as a new user meets it: scenario spellings, usage errors, pipes, help."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import SAFETY_S

from fuzzy_foaic.bench.runner import resolve_scenario, scenario_names
from fuzzy_foaic.cli import main
from fuzzy_foaic.scenario import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
SHORT = ["--set", "timing.duration_s=0.8", "--set", "timing.contact_stage_s=0.4"]


@pytest.mark.parametrize(
    "spelling, file",
    [
        ("onedof-constant", "onedof-constant.toml"),
        ("onedof-constant.toml", "onedof-constant.toml"),
        ("scenarios/onedof-constant.toml", "onedof-constant.toml"),
        ("./scenarios/onedof-constant", "onedof-constant.toml"),
        ("sweeps/onedof-alpha.toml", "sweeps/onedof-alpha.toml"),
        ("sweeps/onedof-alpha", "sweeps/onedof-alpha.toml"),
        ("onedof-alpha", "sweeps/onedof-alpha.toml"),
    ],
)
def test_every_spelling_list_prints_is_accepted_from_any_folder(spelling, file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the checkout: the names resolve in the package's scenarios
    path = resolve_scenario(spelling)
    assert path.is_file() and path.as_posix().endswith(f"scenarios/{file}")


def test_list_names_run_as_printed(tmp_path, capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    section = lines[lines.index("scenarios:") + 1 :]
    section = section[: next((i for i, ln in enumerate(section) if not ln.startswith(" ")), len(section))]
    printed = [ln.split()[0] for ln in section]
    assert printed and set(printed) == set(scenario_names())
    out = tmp_path / "o"
    assert main(["run", printed[0], "--strategy", "io-ic", "--out", str(out), *SHORT]) == 0
    assert json.loads((out / "results.json").read_text())["runs"][0]["scenario"] == Path(printed[0]).stem


@pytest.mark.parametrize("name", ["onedof-paper-choices", "studies/onedof-paper-choices.toml", "own"])
def test_run_on_a_study_file_says_to_use_study(tmp_path, capsys, name):
    if name == "own":  # a file of one's own that extends a shipped study by name
        name = str(tmp_path / "mine.toml")
        Path(name).write_text('[scenario]\nextends = "onedof-paper-choices"\nname = "mine"\n')
    assert main(["run", name, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(f"run it with `fuzzy-foaic study {name}`"), err
    assert not (tmp_path / "o").exists()


def test_a_path_to_a_file_of_ones_own_is_taken_as_is(tmp_path):
    mine = tmp_path / "onedof-constant.toml"  # same name as a shipped one: the path wins
    mine.write_text((ROOT / "scenarios/onedof-constant.toml").read_text())
    assert resolve_scenario(str(mine)) == mine


def test_a_misspelled_name_suggests_the_close_ones(tmp_path, capsys):
    code = main(["run", "onedof-constnt", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error: onedof-constnt: scenario file not found") and "\n" not in err
    assert "did you mean onedof-constant" in err
    with pytest.raises(ScenarioError, match="did you mean sweeps/onedof-alpha"):
        resolve_scenario("onedof-alpa")
    with pytest.raises(ScenarioError) as info:
        resolve_scenario("zzzz-qqqq")
    assert "did you mean" not in str(info.value)
    assert not (tmp_path / "o").exists()


def test_list_into_a_closed_pipe_ends_quietly():
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzy_foaic", "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # the reader is gone before the first line (`| head -0`)
    err = proc.stderr.read().decode()
    proc.wait(timeout=SAFETY_S)
    assert "Traceback" not in err and "BrokenPipeError" not in err and err == ""
    assert proc.returncode == 141  # 128 + SIGPIPE, as Unix tools end


def test_list_into_head_gives_its_first_line():
    proc = subprocess.run(
        f"{sys.executable} -m fuzzy_foaic list | head -1", shell=True, capture_output=True, text=True, timeout=SAFETY_S
    )
    assert proc.stdout == "strategies:\n" and proc.stderr == ""


@pytest.mark.parametrize(
    "argv, where",
    [
        (["bench", "--jobs", "0"], "--jobs"),
        (["bench", "--jobs", "many"], "--jobs"),
        (["run"], "scenario"),
        (["frobnicate"], "frobnicate"),
        (["bench", "--colour"], "--colour"),
    ],
)
def test_usage_errors_are_one_error_line(argv, where, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert info.value.code == 2 and captured.out == ""
    assert err.startswith("error: ") and "\n" not in err and "usage:" not in err and where in err


def test_run_help_says_every_strategy_runs_unless_one_is_named(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert info.value.code == 0
    assert "every strategy" in text and "unless --strategy" in text
    assert "results/run-<scenario name>" in text


def test_the_table_caption_follows_the_overrides(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["bench", "sweeps/onedof-alpha", "--strategy", "io-aic", "--jobs", "1", "--out", str(out), *SHORT]
    assert main([*args, "--set", "force.profile=sine"]) == 0
    text = capsys.readouterr().out
    caption = text.split("### onedof-alpha-sweep\n\n", 1)[1].splitlines()[0]
    assert "constant force" not in caption
    assert "force.profile=sine" in caption and "f_d = 10 N, then 10 + 3 sin(2 pi 0.5 (t - 0.4)) N" in caption
    assert caption in (out / "table.md").read_text()
    # without overrides the file's description is the caption
    assert main(["bench", "sweeps/onedof-alpha", "--strategy", "io-aic", "--jobs", "1", "--out", str(out)]) == 0
    assert "constant force" in capsys.readouterr().out


def test_the_recording_hint_is_a_command_that_opens_it(tmp_path, capsys):
    from fuzzy_foaic.viz.recording import open_hint

    rrd = tmp_path / "r.rrd"
    assert main(["run", "onedof-constant", "--strategy", "io-ic", "--rerun", str(rrd), "--out", str(tmp_path / "o"), *SHORT]) == 0
    assert f"wrote {rrd} (open it with: {open_hint(rrd)})" in capsys.readouterr().out
    assert rrd.is_file()
