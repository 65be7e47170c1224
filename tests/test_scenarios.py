"""Scenario files: the shipped ones load, malformed ones give one clear line and exit code 2."""

import dataclasses
import json
from pathlib import Path

import pytest

from fuzzy_foaic.bench.construct import build_strategy
from fuzzy_foaic.bench.loop import expand_runs
from fuzzy_foaic.bench.runner import default_scenarios
from fuzzy_foaic.cli import main
from fuzzy_foaic.scenario import ScenarioError, load_scenario

ROOT = Path(__file__).resolve().parent.parent
BASE = (ROOT / "scenarios" / "onedof-constant.toml").read_text()


def test_shipped_scenarios_load():
    names = {load_scenario(p).name for p in default_scenarios()}
    assert {"onedof-constant", "onedof-slope", "onedof-sine"} <= names


def test_extends_overrides_only_what_it_names():
    base = load_scenario(ROOT / "scenarios/onedof-constant.toml")
    sine = load_scenario(ROOT / "scenarios/onedof-sine.toml")
    assert sine.force.profile == "sine" and base.force.profile == "constant"
    assert sine.strategy == base.strategy and sine.plant == base.plant and sine.timing == base.timing


def test_extends_names_a_shipped_scenario_and_refuses_a_study(tmp_path):
    mine = tmp_path / "mine.toml"  # no such file beside it: the shipped scenario of that name
    mine.write_text('[scenario]\nextends = "onedof-sine"\nname = "mine"\n[surface]\nstiffness_n_per_m = 8000.0\n')
    sine = load_scenario(ROOT / "scenarios/onedof-sine.toml")
    sc = load_scenario(mine)
    assert sc.force == sine.force and sc.surface.stiffness_n_per_m == 8000.0 and sc.plant == sine.plant
    on_study = tmp_path / "on-study.toml"  # a study is no scenario: its [study] comes along
    on_study.write_text('[scenario]\nextends = "onedof-paper-choices"\nname = "x"\n')
    with pytest.raises(ScenarioError, match=r"a study file \(it has a \[study\] table, or extends a study\): run it "
                                            r"with `fuzzy-foaic study "):
        load_scenario(on_study)


def test_paper_parameters_reach_the_strategy():
    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml")
    built = build_strategy("io-aic", sc).strategy
    imp = built.params.impedance
    assert (imp.mass, imp.damping, built.period_s) == (1.0, 44.0, 0.004)
    assert sc.plant.model_mass_scale == 0.8
    assert sc.surface.stiffness(1.0) == pytest.approx(4800.0)


def test_alpha_sweep_expands_to_the_papers_orders():
    sc = load_scenario(ROOT / "scenarios/sweeps/onedof-alpha.toml")
    runs = expand_runs(sc)
    assert [r.label for r in runs][0] == "io-aic"
    alphas = [r.scenario.strategy.fractional.alpha for r in runs[1:]]
    assert alphas == pytest.approx([1.9, 1.8, 1.7, 1.6, 1.5, 1.4, 1.3, 1.2, 1.1])
    assert all(r.strategy == "fo-aic" for r in runs[1:])


def _replace(old, new):
    assert old in BASE
    return BASE.replace(old, new)


MALFORMED = {
    "unknown key": (_replace("seed = 0", "seed = 0\ncolour = 'red'"), "scenario.colour"),
    "unknown table": (BASE + "\n[controller]\ngain = 1\n", "controller"),
    "wrong type": (_replace("duration_s = 5.0", 'duration_s = "five"'), "timing.duration_s"),
    "out of range": (_replace("mass = 1.0 ", "mass = -1.0 "), "strategy.impedance.mass"),
    "alpha out of (1, 2)": (_replace("alpha = 1.7", "alpha = 2.3"), "strategy.fractional.alpha"),
    "stiffness amplitude above k0": (
        _replace("stiffness_amplitude_n_per_m = 800.0", "stiffness_amplitude_n_per_m = 5000.0"),
        "surface.stiffness_amplitude_n_per_m",
    ),
    "physics step does not divide T": (_replace("physics_dt_s = 0.001", "physics_dt_s = 0.0015"), "physics_dt_s"),
    "contact stage beyond the run": (_replace("contact_stage_s = 1.0", "contact_stage_s = 6.0"), "timing.contact_stage_s"),
    "unknown force profile": (_replace('profile = "constant"', 'profile = "square"'), "force.profile"),
    "unknown plant": (_replace('model = "onedof"', 'model = "ur10"'), "plant.model"),
    "period in the strategy": (_replace("mass = 1.0 ", "period_s = 0.004\nmass = 1.0 "), "strategy.impedance.period_s"),
    "bad inference": (_replace('inference = "mamdani"', 'inference = "sugeno"'), "strategy.fuzzy.inference"),
    "not TOML": ("[timing\nperiod_s = 0.004\n", "not valid TOML"),
    "integer where a name is due": (_replace('name = "onedof-constant"', "name = 3"), "scenario.name"),
    "location error inside the surface": (
        _replace("location_error_m = -0.002", "location_error_m = 0.001"),
        "surface.location_error_m",
    ),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_scenarios_fail_with_one_line_and_no_output(case, tmp_path, capsys):
    text, key = MALFORMED[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    code = main(["bench", str(path), "--out", str(out), "--jobs", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("error: ") and "\n" not in err
    assert key in err
    assert not out.exists()


def test_missing_scenario_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "not found" in capsys.readouterr().err


def test_extends_cycle_is_caught(tmp_path):
    (tmp_path / "a.toml").write_text('[scenario]\nextends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('[scenario]\nextends = "a.toml"\n')
    with pytest.raises(ScenarioError, match="cycle"):
        load_scenario(tmp_path / "a.toml")


def test_unknown_strategy_lists_the_known_ones(tmp_path, capsys):
    code = main(["run", "onedof-constant", "--strategy", "pid", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "fuzzy-fo-aic" in err


def test_bad_set_override_names_the_key(tmp_path, capsys):
    code = main(["run", "onedof-constant", "--set", "plant.kp=-5", "--out", str(tmp_path / "o")])
    assert code == 2 and "plant.kp" in capsys.readouterr().err


def test_unwritable_output_is_refused_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["run", "onedof-constant", "--out", str(blocker / "sub"), "--set", "timing.duration_s=1.2"])
    err = capsys.readouterr().err
    assert code == 2 and "--out" in err and "\n" not in err.strip()


def test_list_shows_strategies_and_scenarios(capsys):
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    assert "fuzzy-fo-aic" in text and "onedof-sine" in text and "sweeps/onedof-alpha.toml" in text


def test_results_json_is_written(tmp_path):
    out = tmp_path / "o"
    assert main(["run", "onedof-sine", "--strategy", "io-ic", "--out", str(out), "--set", "timing.duration_s=1.2"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert [r["label"] for r in doc["runs"]] == ["io-ic"]
    assert doc["metadata"]["packages"]["mujoco"]
    assert doc["metadata"]["lock"]["pins"]


SCENARIOS = ROOT / "scenarios"


def test_surface_friction_on_the_1dof_is_refused_not_ignored():
    """The slider has no tangential motion: a surface friction there would do nothing (a study
    varying it would report a sensitivity of zero)."""
    with pytest.raises(ScenarioError, match=r"^surface.friction = 0.3: the 1-DOF slider .*allowed: 0$"):
        load_scenario(SCENARIOS / "onedof-constant.toml", {"surface.friction": 0.3})
    assert load_scenario(SCENARIOS / "puma560-constant.toml", {"surface.friction": 0.3}).surface.friction == 0.3


def test_an_empty_file_is_refused_and_a_byte_order_mark_is_read(tmp_path):
    for text in ("", "# only a comment\n"):
        empty = tmp_path / "empty.toml"
        empty.write_text(text)
        with pytest.raises(ScenarioError, match="an empty scenario file"):
            load_scenario(empty)
    marked = tmp_path / "marked.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + (SCENARIOS / "onedof-constant.toml").read_bytes())
    utf16 = tmp_path / "utf16.toml"
    utf16.write_text((SCENARIOS / "onedof-constant.toml").read_text(), encoding="utf-16")
    with pytest.raises(ScenarioError, match="UTF-16 text .*save it as UTF-8"):
        load_scenario(utf16)
    a, b = load_scenario(marked), load_scenario(SCENARIOS / "onedof-constant.toml")
    assert (a.name, a.timing, a.force, a.surface, a.plant) == (b.name, b.timing, b.force, b.surface, b.plant)


def test_a_normal_estimate_where_the_normal_is_known_is_refused_not_ignored():
    """The flat untilted wall (and the 1-DOF) keeps the MJCF box and its known normal: an estimate
    there would silently do nothing."""
    for name in ("puma560-constant", "onedof-constant"):
        with pytest.raises(ScenarioError, match=r"^surface.normal_estimate = 'force': .*allowed here: 'nominal'$"):
            load_scenario(SCENARIOS / f"{name}.toml", {"surface.normal_estimate": "force"})
    tilted = {"surface.normal_estimate": "force_compensated", "surface.tilt_error_deg": 5.0}
    assert load_scenario(SCENARIOS / "puma560-constant.toml", tilted).surface.normal_estimate == "force_compensated"


# ----------------------------------------------------------------------------- changing a scenario in Python


def _short_sine():
    return load_scenario(ROOT / "scenarios" / "onedof-sine.toml")


def test_with_values_validates_across_tables_and_records_the_keys():
    sc = _short_sine()
    changed = sc.with_values({"force.magnitude_n": 12.0, "timing.duration_s": 2.0})
    assert changed.force.magnitude_n == 12.0 and changed.timing.duration_s == 2.0
    assert changed.overrides == {"force.magnitude_n": 12.0, "timing.duration_s": 2.0}
    assert changed.checked
    with pytest.raises(ScenarioError, match=r"force_limit_n"):  # the cross-table check, as loading does
        sc.with_values({"force.magnitude_n": 5000.0})
    with pytest.raises(ScenarioError, match=r"force\.magnitud: unknown key.*did you mean magnitude_n"):
        sc.with_values({"force.magnitud": 1.0})


def test_with_override_after_dataclasses_replace_keeps_the_replaced_values():
    """A scenario changed with dataclasses.replace is not the loader's: the next change starts
    from its tables (not from a raw out of step with them), and its cross-table checks run."""
    from fuzzy_foaic.scenario import validate_scenario, with_override

    sc = _short_sine()
    replaced = dataclasses.replace(sc, timing=dataclasses.replace(sc.timing, duration_s=2.0))
    assert not replaced.checked
    again = with_override(replaced, "timing.contact_stage_s", 0.8)
    assert (again.timing.duration_s, again.timing.contact_stage_s) == (2.0, 0.8)
    runaway = dataclasses.replace(sc, force=dataclasses.replace(sc.force, magnitude_n=5000.0))
    with pytest.raises(ScenarioError, match=r"5003 N, beyond plant.force_limit_n"):
        validate_scenario(runaway)
    with pytest.raises(ScenarioError, match=r"5003 N"):
        runaway.with_values({"timing.duration_s": 2.0})


def test_with_override_records_its_key():
    from fuzzy_foaic.scenario import with_override

    sc = with_override(_short_sine(), "force.magnitude_n", 12.0)
    assert sc.overrides == {"force.magnitude_n": 12.0}
    assert with_override(_short_sine(), "force.magnitude_n", 12.0, record=False).overrides == {}


def test_numpy_scalars_are_taken_as_numbers():
    import numpy as np

    from fuzzy_foaic.scenario import with_override

    sc = _short_sine().with_values({"scenario.seed": np.int64(7), "force.magnitude_n": np.float32(12.0),
                                     "sensor.noise_std_n": np.float64(0.1)})
    assert sc.seed == 7 and type(sc.seed) is int and sc.force.magnitude_n == 12.0
    assert with_override(sc, "scenario.seed", np.uint32(9)).seed == 9


def test_scenario_parameters_round_trip_through_scenario_from_dict():
    from fuzzy_foaic.scenario import scenario_from_dict, scenario_parameters, scenario_tables

    for name in ("onedof-sine", "puma560-freeform-sine", "sweeps/onedof-alpha"):
        sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
        for form in (scenario_parameters(sc), scenario_tables(sc)):
            again = scenario_from_dict(json.loads(json.dumps(form)), sc.source)
            assert again == sc and again.strategy_tables == sc.strategy_tables
