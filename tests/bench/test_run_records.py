"""Complete run records: every resolved parameter, the overrides, the commit, the plan."""

import dataclasses
import json
import os
import subprocess
import sys
import typing
from pathlib import Path

from conftest import SAFETY_S

from fuzzy_foaic.control.builtin_laws import StrategyConfig
from fuzzy_foaic.scenario.schema import TABLES

ROOT = Path(__file__).resolve().parents[2]


def test_records_hold_every_resolved_parameter(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzy_foaic", "bench", "onedof-constant", "--strategy", "fuzzy-fo-aic",
         "--strategy", "io-ic", "--set", "timing.duration_s=0.5", "--set", "timing.contact_stage_s=0.25",
         "--set", "strategy.fuzzy.rate_range_n_per_s=200", "--jobs", "1", "--out", str(out)],
        capture_output=True, text=True, timeout=SAFETY_S, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    meta = doc["metadata"]
    assert meta["planned_runs"] == 2 and meta["complete"] is True
    assert meta["lock"]["pins"] and meta["lock"]["sha256"]
    if (ROOT / ".git").exists():
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
        assert meta["git"]["commit"] == head.strip()
    fuzzy, io_ic = doc["runs"]
    assert fuzzy["overrides"] == {
        "timing.duration_s": 0.5, "timing.contact_stage_s": 0.25, "strategy.fuzzy.rate_range_n_per_s": 200,
    }  # fmt: skip
    params = fuzzy["scenario_parameters"]
    for table, cls in TABLES.items():
        assert set(params[table]) == {f.name for f in dataclasses.fields(cls)}, table  # defaults included
    assert params["timing"]["duration_s"] == 0.5
    groups = fuzzy["strategy_parameters"]
    for name, group in typing.get_type_hints(StrategyConfig).items():
        assert set(groups[name]) == {g.name for g in dataclasses.fields(group)}, name
    assert groups["fuzzy"]["rate_range_n_per_s"] == 200.0
    assert groups["fractional"]["ioa_form"] == "effective"  # what ran, not "paper"
    assert io_ic["strategy_parameters"]["impedance"]["stiffness"] == 500.0


def test_git_revision_is_none_outside_a_checkout(tmp_path):
    code = "from fuzzy_foaic.bench.results import git_revision; print(git_revision())"
    env = {**os.environ, "GIT_DIR": str(tmp_path / "no-such-repo")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=SAFETY_S)
    assert proc.stdout.strip() == "None"


def test_a_run_refuses_what_the_plan_refuses():
    """A misspelled [strategy.<name>] table (set with with_override) and a RunSpec override its
    scenario does not hold are refused by run() and run_lockstep(), as plan() refuses them."""
    import pytest

    from fuzzy_foaic.bench.batch import run_lockstep
    from fuzzy_foaic.bench.loop import run
    from fuzzy_foaic.bench.records import RunSpec
    from fuzzy_foaic.scenario import ScenarioError, load_scenario, with_override

    sc = load_scenario(ROOT / "scenarios" / "onedof-sine.toml", {"timing.duration_s": 0.2, "timing.contact_stage_s": 0.1})
    typo = with_override(sc, "strategy.fuzzy-foaic.fractional.alpha", 1.5)
    for engine in (lambda spec: run(spec), lambda spec: run_lockstep([spec])):
        with pytest.raises(ScenarioError, match=r"strategy.fuzzy-foaic: no such strategy.*did you mean fuzzy-fo-aic\?"):
            engine(RunSpec("f", "fuzzy-fo-aic", typo))
        with pytest.raises(ScenarioError, match=r"RunSpec.overrides: bogus.key = 1.0 is not in the run's scenario"):
            engine(RunSpec("f", "fuzzy-fo-aic", sc, overrides=(("bogus.key", 1.0),)))
        runaway = dataclasses.replace(sc, force=dataclasses.replace(sc.force, magnitude_n=5000.0))
        with pytest.raises(ScenarioError, match=r"beyond plant.force_limit_n"):  # replace skipped the checks
            engine(RunSpec("f", "fuzzy-fo-aic", runaway))


def test_an_overridden_force_is_in_the_record_and_the_caption():
    from fuzzy_foaic.bench.loop import run
    from fuzzy_foaic.bench.records import RunSpec
    from fuzzy_foaic.bench.results import table_caption
    from fuzzy_foaic.bench.runner import record_of
    from fuzzy_foaic.scenario import load_scenario, with_override

    sc = load_scenario(ROOT / "scenarios" / "onedof-constant.toml", {"timing.duration_s": 0.2, "timing.contact_stage_s": 0.1})
    rec = record_of(run(RunSpec("io-ic", "io-ic", with_override(sc, "force.magnitude_n", 12.0))))
    assert rec["overrides"]["force.magnitude_n"] == 12.0
    caption = table_caption(rec)
    assert "f_d = 12 N" in caption and "10 N" not in caption


def test_a_planned_run_carries_its_validated_params_and_runs_as_one_resolved_in_the_run():
    """plan() validates each strategy's parameters once and the RunSpec carries them; a run built
    from them gives the numbers of one that resolves them from its scenario, and Params of another
    strategy's class are refused in one line."""
    import numpy as np
    import pytest

    from fuzzy_foaic.bench.construct import strategy_kwargs
    from fuzzy_foaic.bench.loop import run
    from fuzzy_foaic.bench.runner import plan
    from fuzzy_foaic.scenario import ScenarioError, load_scenario

    sc = load_scenario(ROOT / "scenarios" / "onedof-sine.toml", {"timing.duration_s": 0.2, "timing.contact_stage_s": 0.1,
                                                                  "strategy.fractional.alpha": 1.4})  # fmt: skip
    (planned,) = plan([sc], ["fuzzy-fo-aic"])
    assert isinstance(planned.params, StrategyConfig) and planned.params == strategy_kwargs("fuzzy-fo-aic", sc)[3]
    assert planned.params.fractional.alpha == 1.4
    a, b = run(planned), run(dataclasses.replace(planned, params=None))
    for name in a.traces:
        np.testing.assert_array_equal(a.traces[name], b.traces[name])
    assert a.strategy_parameters == b.strategy_parameters
    with pytest.raises(ScenarioError, match=r"RunSpec.params: a ImpedanceParams, not the Params of strategy"):
        run(dataclasses.replace(planned, params=planned.params.impedance))


def test_params_that_cannot_travel_to_a_worker_are_validated_again_in_the_run():
    """A plug-in whose Params class is defined inside a function cannot be pickled: its planned
    run carries none and validates its table where it runs, in a worker too."""
    from fuzzy_foaic.bench.runner import plan, run_many
    from fuzzy_foaic.control import param, registry
    from fuzzy_foaic.scenario import load_scenario, with_override

    def make():
        @dataclasses.dataclass(frozen=True)
        class Params:
            gain: float = param(2e-5, unit="m/(N s)", low=0.0)

        class LocalParams:
            name = "local-params"

            def __init__(self, period_s, gain=2e-5):
                self.gain, self.period_s, self.u = gain, period_s, 0.0

            def reset(self):
                self.u = 0.0

            def step(self, f_e, f_d):
                self.u += self.gain * (f_d - f_e) * self.period_s
                return self.u

        LocalParams.Params = Params
        return LocalParams

    registry.register(make())
    try:
        sc = load_scenario(ROOT / "scenarios" / "onedof-constant.toml",
                           {"timing.duration_s": 0.2, "timing.contact_stage_s": 0.1})  # fmt: skip
        sc = with_override(sc, "strategy.local-params.gain", 3e-5)
        local, io_ic = plan([sc], ["local-params", "io-ic"])
        assert local.params is None and io_ic.params is not None
        pooled, alone = run_many([local, io_ic], jobs=2), run_many([local, io_ic], jobs=1)
        assert pooled[0].strategy_parameters == alone[0].strategy_parameters == {"gain": 3e-5}
        assert pooled[0].metrics["rms_error_n"] == alone[0].metrics["rms_error_n"]
    finally:
        registry._REGISTRY.pop("local-params", None)
