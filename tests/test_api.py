"""The Python API (fuzzy_foaic.run and the rest): inputs as names, paths, classes and NumPy
scalars, one-line errors naming the argument, result objects, and the docs/python.md walkthrough."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import SAFETY_S

import fuzzy_foaic as ff
from fuzzy_foaic.bench.loop import run as run_engine
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SHORT = {"timing.duration_s": 0.3, "timing.contact_stage_s": 0.1}


class Gain:
    """A proportional force law (a class of the test module: found again as module:attr)."""

    name = "gain"

    def __init__(self, period_s, kp=2e-5):
        self.kp = kp

    def reset(self):
        pass

    def step(self, f_e, f_d):
        return self.kp * (f_d - f_e)


def test_every_public_name_is_there_and_documented():
    for name in ff.__all__:
        obj = getattr(ff, name)
        assert name == "__version__" or (getattr(obj, "__doc__", None) or "").strip(), name
    assert {"run", "run_many", "run_study", "run_tuning", "run_evaluation", "RunResult"} <= set(ff.__all__)
    assert "[N]" in ff.RunResult.__doc__ or "[N]" in ff.RunResult.f_e.__doc__


def test_a_run_equals_the_engines_run_of_the_same_scenario():
    r = ff.run("onedof-sine", "io-aic", SHORT)
    sc = load_scenario(ROOT / "scenarios" / "onedof-sine.toml", SHORT)
    ref = run_engine(RunSpec("io-aic", "io-aic", sc))
    assert np.array_equal(r.f_e, ref.traces["f_e"]) and r.t.shape == (sc.timing.steps + 1,)
    assert np.array_equal(r["force_error"], ref.traces["f_d"] - ref.traces["f_e"])
    assert r.metrics["rms_error_n"] == ref.metrics["rms_error_n"] and r.stable
    assert r.to_pandas()["f_e"].to_numpy().tolist() == ref.traces["f_e"].tolist()


def test_shipped_names_paths_and_numpy_scalars_are_taken(tmp_path):
    by_name = ff.run("onedof-sine", "io-ic", duration_s=np.float64(0.3), contact_stage_s=0.1, seed=np.int64(3))
    by_path = ff.run(Path(ROOT / "scenarios" / "onedof-sine.toml"), "io-ic", SHORT, seed=3)
    assert np.array_equal(by_name.f_e, by_path.f_e) and by_name.scenario.seed == 3
    out = tmp_path / "new" / "folder"
    runs = ff.run_many(str(ROOT / "scenarios" / "onedof-sine.toml"), [Gain, "io-ic"], SHORT, out=os.fspath(out))
    assert (out / "results.json").is_file() and [r.label for r in runs] == ["gain", "io-ic"]
    assert runs["gain"].record["strategy_source"]["file"] == __file__
    assert list(runs.to_pandas()["label"]) == ["gain", "io-ic"]
    assert ff.load_scenario("onedof-alpha").sweep is not None


def test_errors_name_the_argument_in_one_line(tmp_path):
    cases = [
        (lambda: ff.run("onedof-sin", "io-ic"), r"^scenario: onedof-sin: .*did you mean onedof-sine"),
        (lambda: ff.run("onedof-sine", Gain(0.004)), r"^strategy = .*an instance of Gain; pass the class itself"),
        (lambda: ff.run("onedof-sine", "io-ic", seed=-1), r"^seed = -1: expected a whole number"),
        (lambda: ff.run("onedof-sine", "nope:Thing"), r"^strategy = nope:Thing: cannot import nope"),
        (lambda: ff.run("onedof-sine", "io-ic", magnitude_n=5000.0), r"^values: .*force_limit_n"),
        (lambda: ff.run("onedof-sine", "io-ic", stiffness=1.0), r"^stiffness=1.0: not one scenario key"),
        (lambda: ff.run_many("onedof-sine", "io-ic", jobs=0), r"^jobs = 0"),
        (lambda: ff.run_study("onedof-paper-choices", "io-ic", samples=1), r"^samples = 1 is out of range"),
    ]
    (tmp_path / "file").write_text("")
    cases.append((lambda: ff.run("onedof-sine", "io-ic", SHORT, out=tmp_path / "file"), r"^out = .*a file, where a folder"))
    for call, pattern in cases:
        with pytest.raises(ValueError) as err:
            call()
        assert re.search(pattern, str(err.value)) and "\n" not in str(err.value), str(err.value)
        assert "--" not in str(err.value), str(err.value)


def test_a_spawned_script_without_the_main_guard_is_refused_naming_it(tmp_path):
    script = tmp_path / "unguarded.py"
    script.write_text("import fuzzy_foaic as ff\n"
                      "ff.run_many('onedof-sine', 'io-ic', {'timing.duration_s': 0.2, 'timing.contact_stage_s': 0.1},"
                      " seeds=[0, 1], jobs=2)\n")
    env = {**os.environ, "FUZZY_FOAIC_START_METHOD": "spawn", "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=SAFETY_S, env=env)
    assert proc.returncode != 0 and 'if __name__ == "__main__":' in proc.stderr.splitlines()[-1], proc.stderr


def test_the_walkthrough_runs_and_draws_its_figure(tmp_path, monkeypatch):
    text = (ROOT / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    import matplotlib

    matplotlib.use("Agg")
    namespace: dict = {"__name__": "__main__"}
    try:
        for block in blocks:
            exec(compile(block, str(ROOT / "docs" / "python.md"), "exec"), namespace)
    finally:
        from fuzzy_foaic.control import registry

        registry._REGISTRY.pop("pi-force", None)
    assert (tmp_path / "forces.png").stat().st_size > 1000
    assert (tmp_path / "results" / "python" / "results.json").is_file()


def test_many_runs_in_lockstep_and_on_workers_equal_one_after_the_other():
    one = ff.run_many("onedof-sine", ["io-aic", "fo-aic"], SHORT, seeds=[0, np.int32(1)])
    batch = ff.run_many("onedof-sine", ["io-aic", "fo-aic"], SHORT, seeds=[0, 1], engine="batch", jobs=2)
    assert [r.label for r in one] == [r.label for r in batch] and len(one) == 4
    for a, b in zip(one, batch):
        assert a.scenario.seed == b.scenario.seed
        assert np.allclose(a.f_e, b.f_e, rtol=0, atol=1e-9)  # docs/batch.md: equal up to the last bits


def test_a_shipped_study_by_name_into_a_table(tmp_path):
    study = ff.run_study("puma560-uncertainty", "io-aic", {"timing.duration_s": 0.2, "timing.contact_stage_s": 0.1},
                         samples=2, out=tmp_path / "study")
    df = study.to_pandas()
    assert len(df) == 2 and set(df["strategy"]) == {"io-aic"} and (tmp_path / "study" / "study.parquet").is_file()
    assert study.summary and study.plot("rms_error_pct").axes


def test_a_tuning_returns_its_best_parameters_and_trials(tmp_path):
    out = tmp_path / "tuning" / "io-ic"
    tuning = ff.run_tuning("io-ic", "onedof-constant", ["onedof-sine"], budget=2, values=SHORT, out=out)
    trials = tuning.to_pandas()
    assert list(trials["number"]) == [0, 1] and (out / "io-ic.toml").is_file()
    best = trials.loc[trials["objective"].idxmin()]
    assert tuning.best["io-ic"]["impedance.stiffness"] == best["impedance.stiffness"]
    with pytest.raises(ValueError, match=r"^budget = 0: expected a whole number"):
        ff.run_tuning("io-ic", "onedof-constant", "onedof-sine", budget=0)


def test_a_strategys_own_parameters_by_params():
    r = ff.run("onedof-sine", Gain, SHORT, params={"kp": 1e-5})
    assert r.parameters == {"kp": 1e-5} and r.scenario.overrides["strategy.gain.kp"] == 1e-5
    alpha = ff.run("onedof-sine", "fo-aic", SHORT, params={"fractional": {"alpha": 1.5}})
    assert alpha.parameters["fractional"]["alpha"] == 1.5
    with pytest.raises(ValueError, match=r"^strategy.fo-aic.fractional.alpha = 5.0 is out of range"):
        ff.run("onedof-sine", "fo-aic", SHORT, params={"fractional": {"alpha": 5.0}})


def test_an_evaluation_names_what_is_missing(tmp_path):
    with pytest.raises(ValueError, match=r"^strategy = None: give a strategy to evaluate, or builtins=True"):
        ff.run_evaluation(out=tmp_path)
    with pytest.raises(ValueError, match=r"^strategy = 'io-ic': a built-in; .* builtins=True"):
        ff.run_evaluation("io-ic", protocol="smoke", out=tmp_path)


@pytest.mark.slow
def test_an_evaluation_of_a_class_beside_the_builtins(tmp_path, monkeypatch):
    """The smoke protocol (tiny; its numbers say nothing of a controller): the built-ins' results
    once, then the example plug-in's class against them, into a folder created on the way."""
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "pi_force_control"))
    from pi_force_control import PIForceControl

    out = tmp_path / "evaluate" / "smoke"
    builtins = ff.run_evaluation(builtins=True, protocol="smoke", out=out)
    assert set(builtins.scorecard["strategies"]) == set(ff.api.calls.builtin_names())
    card = ff.run_evaluation(PIForceControl, protocol="smoke", out=out)
    assert card.scorecard["evaluated"] == ["pi"] and "pi" in card.sentences and (out / "scorecard.json").is_file()


def test_an_evaluation_passes_every_option_the_evaluate_command_reads(tmp_path, monkeypatch):
    """``run_evaluation`` hands the command what its parser would: every option the ``evaluate``
    command's parser gives (a new one the call forgot raised inside the command before)."""
    import fuzzy_foaic.evaluate.cli as evaluate_cli
    from fuzzy_foaic.cli import build_parser

    handed = {}

    class Handed(Exception):
        pass

    def command(args):
        handed.update(vars(args))
        raise Handed

    monkeypatch.setattr(evaluate_cli, "evaluate_command", command)
    with pytest.raises(Handed):
        ff.run_evaluation(builtins=True, protocol="smoke", out=tmp_path / "e")
    parsed = vars(build_parser().parse_args(["evaluate", "--builtins", "--out", str(tmp_path / "e")]))
    missing = set(parsed) - set(handed) - {"command", "func", "debug"}  # the last: the top-level parser's
    assert not missing, f"options of `fuzzy-foaic evaluate` that run_evaluation does not pass: {sorted(missing)}"
    assert handed["backend"] == parsed["backend"] == "mujoco" and handed["device"] is parsed["device"] is None
