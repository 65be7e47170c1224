"""What a controller's author trips over: a NaN offset blamed on the strategy, the
conformance check that fails broken controllers, parameter ranges whatever the base class,
signals in the recordings, the plug-in's version in the records, the README's own example."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzy_foaic.bench.batch import run_lockstep
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
SHORT = {"timing.duration_s": 0.6, "timing.contact_stage_s": 0.3}


def _module(monkeypatch, name: str, **attrs) -> None:
    """A module ``name`` holding ``attrs`` (importable as ``name:attr`` for this test)."""
    module = type(sys)(name)
    for key, value in attrs.items():
        setattr(module, key, value)
    monkeypatch.setitem(sys.modules, name, module)


class _NaNAfter:
    """An integral force law whose offset turns NaN from its 51st step (t = 50 T = 0.2 s)."""

    def __init__(self, period_s):
        self.period_s = period_s

    def reset(self):
        self.k, self.u = 0, 0.0

    def step(self, f_e, f_d):
        self.k += 1
        self.u += 2e-6 * (f_d - f_e)
        return float("nan") if self.k > 50 else self.u


# ----------------------------------------------------------------------------- 4: a NaN offset


def test_a_nan_offset_is_the_strategys_error_in_both_engines(monkeypatch):
    _module(monkeypatch, "ff_nan", NaNAfter=_NaNAfter)
    sc = load_scenario(SCENARIOS / "onedof-constant.toml", SHORT)
    spec = RunSpec("nan", "ff_nan:NaNAfter", sc)
    single = run(spec)
    assert single.stop_reason == "strategy_error: step() returned nan at t = 0.200 s"
    assert len(single.traces["t"]) == 50 and np.all(np.isfinite(single.traces["u"]))
    other = RunSpec("io-ic", "io-ic", sc)
    batch = run_lockstep([spec, other])
    assert batch[0].stop_reason == single.stop_reason
    assert np.array_equal(batch[0].traces["u"], single.traces["u"])
    assert batch[1].stop_reason is None and batch[1].metrics["stable"]


# ----------------------------------------------------------------------------- 3: the conformance check


class _WrongSign:
    """Integral force law with the sign flipped: pulls away when the force is too low."""

    def __init__(self, period_s, gain_m_per_n=2e-5):
        self.gain = gain_m_per_n

    def reset(self):
        self.u = 0.0

    def step(self, f_e, f_d):
        self.u -= self.gain * (f_d - f_e)
        return self.u


class _GainFirst:
    """Takes its gain first: called as Factory(period_s, ...) it gets T = 0.004 as its gain."""

    def __init__(self, gain_m_per_n=2e-5, period_s=0.004):
        self.gain = gain_m_per_n

    def reset(self):
        self.u = 0.0

    def step(self, f_e, f_d):
        self.u += self.gain * (f_d - f_e)
        return self.u


class _ArraySignals(_WrongSign):
    def step(self, f_e, f_d):
        self.u += self.gain * (f_d - f_e)
        return self.u

    def signals(self):
        return {"u_m": np.array([self.u, self.u])}


class _SignalsArray(_ArraySignals):
    def signals(self):
        return np.array([self.u])


class _IntOut(_ArraySignals):
    def step(self, f_e, f_d):
        return "0.0"

    def signals(self):
        return {}


@pytest.mark.parametrize(
    "factory, words",
    [
        (_WrongSign, r"closed loop on onedof-constant .* not stable: contact_lost"),
        (_GainFirst, r"first parameter is 'gain_m_per_n', expected period_s"),
        (_ArraySignals, r"signals\(\)\['u_m'\] gave ndarray"),
        (_SignalsArray, r"signals\(\) returned ndarray .*; expected a mapping of names to numbers"),
        (_IntOut, r"step\(\) returned str '0.0' at step 0"),
    ],
)
def test_the_check_fails_loudly_on_broken_controllers(factory, words):
    from fuzzy_foaic.testing import ConformanceError, check_strategy

    with pytest.raises(ConformanceError, match=words):
        check_strategy(factory, steps=50, closed_loop_s=1.0)
    report = check_strategy(factory, steps=50, closed_loop_s=1.0, raise_on_failure=False)
    assert not report.ok and len(report.failures) >= 1


def test_the_check_takes_a_name_or_module_attr_and_has_a_command(monkeypatch, capsys):
    from fuzzy_foaic.cli import main
    from fuzzy_foaic.testing import check_strategy

    report = check_strategy("io-ic", steps=50, closed_loop_s=0.6)
    assert report.ok and report.closed_loop_stable and "sigma" in report.signal_names
    _module(monkeypatch, "ff_wrong", WrongSign=_WrongSign, ArraySignals=_ArraySignals)
    assert check_strategy("ff_wrong:ArraySignals", raise_on_failure=False).failures[0].startswith("signals()")
    assert main(["check", "ff_wrong:WrongSign"]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("FAIL WrongSign: closed loop on onedof-constant")
    assert main(["check", "io-ic", "--set", "kii=1"]) == 1
    assert "kii: unknown key" in capsys.readouterr().out
    assert main(["check", "nope-not-a-strategy"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: strategy = 'nope-not-a-strategy'")


# ----------------------------------------------------------------------------- 1: signals in the recording


class _Integrator:
    """Integral force control with a signal of its own name (not one of the built-ins')."""

    def __init__(self, period_s, gain_m_per_n=2e-5):
        self.gain = gain_m_per_n

    def reset(self):
        self.u, self.n = 0.0, 0

    def step(self, f_e, f_d):
        self.u += self.gain * (f_d - f_e)
        self.n += 1
        return self.u

    def signals(self):
        return {"offset_mm": 1e3 * self.u, "steps_taken": float(self.n)}


def test_every_signal_of_a_plugin_is_recorded_and_read_back(monkeypatch, tmp_path):
    from rerun.chunk import RrdReader

    from fuzzy_foaic.cli import main
    from fuzzy_foaic.viz import load

    _module(monkeypatch, "ff_integrator", Integrator=_Integrator)
    rrd = tmp_path / "run.rrd"
    args = ["run", "onedof-constant", "--strategy", "ff_integrator:Integrator", "--strategy", "io-ic"]
    sets = ["--set", "timing.duration_s=0.6", "--set", "timing.contact_stage_s=0.3"]
    assert main([*args, *sets, "--out", str(tmp_path / "o"), "--rerun", str(rrd)]) == 0
    runs = load(rrd)
    mine = runs["Integrator"]
    assert len(mine["t"]) == 151  # t = 0, 4 ms, ..., 0.6 s
    np.testing.assert_array_equal(mine["steps_taken"], np.arange(1, 152))
    np.testing.assert_allclose(mine["offset_mm"], 1e3 * mine["u"], rtol=1e-12, atol=1e-15)
    assert {"sigma", "rho"} <= set(runs["io-ic"]) and "offset_mm" not in runs["io-ic"]
    assert RrdReader(rrd).blueprints()


# ----------------------------------------------------------------------------- 2: Params ranges, whatever the base


def _plain_params_law():
    """A plug-in whose ``Params`` is a plain frozen dataclass of ``param()`` fields (no ``Validated``)."""
    from dataclasses import dataclass

    from fuzzy_foaic.control import param

    @dataclass(frozen=True)
    class LawParams:
        ki: float = param(2e-3, unit="m/(N s)", low=0.0, high=1.0, low_open=False, doc="integral gain")
        tau_s: float = param(0.02, unit="s", low=0.0, doc="derivative filter time constant")
        mode: str = param("pi", choices=("pi", "i"), doc="which terms")

    class Law(_Integrator):
        Params = LawParams

        def __init__(self, period_s, ki=1.0, tau_s=0.5, mode="i"):  # Params' defaults win
            super().__init__(period_s, 2e-5)
            self.ki, self.tau_s = ki, tau_s

    return Law


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("tau_s", "0", "error: strategy.Law.tau_s = 0.0 is out of range: allowed (0, inf)"),
        ("ki", "-1", "error: strategy.Law.ki = -1.0 is out of range: allowed [0, 1)"),
        ("mode", '"pid"', "error: strategy.Law.mode"),
    ],
)
def test_declared_ranges_hold_without_validated(monkeypatch, tmp_path, capsys, key, value, words):
    from fuzzy_foaic.cli import main

    _module(monkeypatch, "ff_plain", Law=_plain_params_law())
    args = ["run", "onedof-constant", "--strategy", "ff_plain:Law", "--out", str(tmp_path / "o")]
    assert main([*args, "--set", f"strategy.Law.{key}={value}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(words) and "\n" not in err
    assert not (tmp_path / "o").exists()


def test_params_defaults_win_over_init_and_a_non_dataclass_params_is_refused(monkeypatch):
    from fuzzy_foaic.bench.construct import strategy_kwargs
    from fuzzy_foaic.control.registry import StrategyError

    law = _plain_params_law()
    _module(monkeypatch, "ff_plain", Law=law, Bad=type("Bad", (_Integrator,), {"Params": dict}))
    sc = load_scenario(SCENARIOS / "onedof-constant.toml", SHORT)
    _, _, kwargs, _ = strategy_kwargs("ff_plain:Law", sc)
    assert kwargs == {"ki": 2e-3, "tau_s": 0.02, "mode": "pi"}
    with pytest.raises(StrategyError, match=r"its Params is not a dataclass; write @dataclass\(frozen=True\)"):
        strategy_kwargs("ff_plain:Bad", sc)


# ----------------------------------------------------------------------------- 5: a chattering run


class _Chatter:
    """Presses 5 mm in for 60 ms, then pulls 10 mm out for 60 ms, over and over: every break
    (about 60 ms) is far below plant.contact_lost_tolerance_s (0.25 s), about half the time off."""

    def __init__(self, period_s):
        self.half = round(0.06 / period_s)

    def reset(self):
        self.k = 0

    def step(self, f_e, f_d):
        self.k += 1
        return 0.005 if (self.k // self.half) % 2 == 0 else -0.01


def test_a_chattering_run_stops_as_contact_lost_in_both_engines(monkeypatch):
    from fuzzy_foaic.bench.results import LOST_MARK, metrics_table

    _module(monkeypatch, "ff_chatter", Chatter=_Chatter)
    timing = {"timing.duration_s": 1.5, "timing.contact_stage_s": 0.5}
    off = run(RunSpec("off", "ff_chatter:Chatter", load_scenario(SCENARIOS / "onedof-constant.toml", {**timing, "plant.contact_lost_max_fraction": 1.0})))
    # without the bound: "stable", yet out of contact for a large share of the 1 s tracking stage
    assert off.stop_reason is None and off.metrics["stable"]
    assert off.metrics["contact_lost_s"] > 0.3
    sc = load_scenario(SCENARIOS / "onedof-constant.toml", timing)
    assert sc.plant.contact_lost_max_fraction == 0.1
    spec = RunSpec("chatter", "ff_chatter:Chatter", sc)
    single = run(spec)
    assert single.metrics["stable"] is False
    assert single.stop_reason.startswith("contact_lost: out of contact 0.104 s of the 1 s tracking stage")
    assert "plant.contact_lost_max_fraction = 0.1" in single.stop_reason
    # it stops at the period where the losses first pass 0.1 s: 26 periods of 4 ms
    t, f_e = single.traces["t"], single.traces["f_e"]
    assert np.count_nonzero((t >= 0.5) & (f_e <= 0.0)) == 26  # the stopping period is recorded
    batch = run_lockstep([spec, RunSpec("io-ic", "io-ic", sc)])
    assert batch[0].stop_reason == single.stop_reason
    assert np.array_equal(batch[0].traces["f_e"], single.traces["f_e"], equal_nan=True)
    assert batch[1].stop_reason is None
    table = metrics_table([("off", off.metrics), ("io-ic", batch[1].metrics)])
    assert f"| off {LOST_MARK} |" in table and "| io-ic |" in table and "lost contact in the tracking stage" in table


# ----------------------------------------------------------------------------- 6: settling needs a dwell


def test_settling_needs_half_a_second_in_the_band():
    from fuzzy_foaic.bench.metrics import SETTLING_DWELL_S, compute_metrics

    assert SETTLING_DWELL_S == 0.5
    t = np.arange(0.0, 5.0 + 1e-9, 0.004)  # 5 s, the last sample at 5.0 s
    f_d = np.full_like(t, 10.0)
    late = np.where(t < 4.988, 5.0, 10.0)  # enters the band 12 ms before the end
    assert compute_metrics(t, late, f_d, 1.0, True, 1.0, 5.0)["settling_time_s"] is None
    at = np.where(t < 4.5, 5.0, 10.0)  # in the band from 4.5 s: exactly the dwell
    assert compute_metrics(t, at, f_d, 1.0, True, 1.0, 5.0)["settling_time_s"] == pytest.approx(4.5)
    just = np.where(t < 4.504, 5.0, 10.0)  # one period short of it
    assert compute_metrics(t, just, f_d, 1.0, True, 1.0, 5.0)["settling_time_s"] is None
    short = t[t <= 0.3]  # a 0.3 s run in the band throughout: shorter than the dwell, not decidable
    assert compute_metrics(short, f_d[: len(short)], f_d[: len(short)], 0.1, True, 1.0, 0.3)["settling_time_s"] is None


def test_a_run_entering_the_band_in_its_last_samples_has_not_settled_in_both_engines():
    # onedof-constant, Fuzzy-FO-AIC, a 0.6 s run: it reaches the band for good before its end
    # (the same run 1.5 s long shows it) but not 0.5 s before it
    sc = load_scenario(SCENARIOS / "onedof-constant.toml", {"timing.duration_s": 0.6, "timing.contact_stage_s": 0.25})
    long = load_scenario(SCENARIOS / "onedof-constant.toml", {"timing.duration_s": 1.5, "timing.contact_stage_s": 0.25})
    settled = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", long)).metrics["settling_time_s"]
    assert settled is not None and 0.1 < settled < 0.6 - 0.004  # in the band before 0.6 s...
    spec = RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", sc)
    single = run(spec)
    assert single.metrics["stable"] and single.metrics["settling_time_s"] is None  # ...but not 0.5 s before the end
    assert run_lockstep([spec])[0].metrics["settling_time_s"] is None


# ----------------------------------------------------------------------------- 7: an incomplete bench


def test_an_incomplete_benchs_table_and_csv_say_so(tmp_path):
    import csv

    from fuzzy_foaic.bench.metrics import METRIC_NAMES
    from fuzzy_foaic.bench.results import write_results

    metrics = {m: None for m in METRIC_NAMES} | {"stable": True, "rms_error_n": 1.0}
    record = {"plant": "onedof", "scenario": "onedof-constant", "strategy": "io-ic", "label": "io-ic", "metrics": metrics}
    write_results(tmp_path, [record], {"complete": False, "planned_runs": 4, "stopped_by": "SIGINT"})
    note = "INCOMPLETE: 1 of 4 planned runs finished (complete: false; stopped by SIGINT)"
    assert (tmp_path / "table.md").read_text().splitlines()[0] == f"**{note}**"
    lines = (tmp_path / "results.csv").read_text().splitlines()
    assert lines[0] == f"# {note}"
    rows = list(csv.DictReader(line for line in lines if not line.startswith("#")))
    assert [r["strategy"] for r in rows] == ["io-ic"]
    write_results(tmp_path, [record], {"complete": True, "planned_runs": 1})
    assert "INCOMPLETE" not in (tmp_path / "table.md").read_text() + (tmp_path / "results.csv").read_text()


# ----------------------------------------------------------------------------- 8: extends a shipped name


def test_a_user_scenario_extends_a_shipped_one_by_name(tmp_path):
    from fuzzy_foaic.bench.lookup import resolve_scenario
    from fuzzy_foaic.scenario import ScenarioError

    mine = tmp_path / "mine.toml"
    mine.write_text('[scenario]\nname = "mine"\nextends = "puma560-sine"\n\n[timing]\nduration_s = 2.0\n')
    sc, shipped = load_scenario(mine), load_scenario(resolve_scenario("puma560-sine"))
    assert sc.name == "mine" and sc.timing.duration_s == 2.0
    assert sc.plant == shipped.plant and sc.force == shipped.force
    assert sc.surface == shipped.surface
    # with its .toml too; and a file of that path beside it still wins
    mine.write_text('[scenario]\nname = "mine"\nextends = "puma560-sine.toml"\n')
    assert load_scenario(mine).plant == shipped.plant
    (tmp_path / "puma560-sine.toml").write_text('[scenario]\nname = "local"\nextends = "onedof-sine"\n')
    assert load_scenario(mine).plant.model == "onedof"
    (tmp_path / "bad.toml").write_text('[scenario]\nname = "bad"\nextends = "puma560-sinus"\n')
    with pytest.raises(ScenarioError, match=r"extends = .puma560-sinus.: no such file beside it, nor a shipped scenario"):
        load_scenario(tmp_path / "bad.toml")


# ----------------------------------------------------------------------------- 9: the plug-in's version


def test_every_strategys_origin_and_version_is_in_the_records(monkeypatch, tmp_path):
    import hashlib
    import importlib.metadata
    import json

    from fuzzy_foaic.cli import main

    (tmp_path / "ff_script_law.py").write_text(
        "class Law:\n    def __init__(self, period_s):\n        pass\n    def reset(self):\n        pass\n"
        "    def step(self, f_e, f_d):\n        return 0.0\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "o"
    args = ["bench", "onedof-constant", "--strategy", "ff_script_law:Law", "--strategy", "io-ic", "--out", str(out)]
    assert main([*args, "--set", "timing.duration_s=0.3", "--set", "timing.contact_stage_s=0.2"]) in (0, 1)
    doc = json.loads((out / "results.json").read_text())
    runs = {r["strategy_spec"]: r for r in doc["runs"]}
    digest = hashlib.sha256((tmp_path / "ff_script_law.py").read_bytes()).hexdigest()
    script = runs["ff_script_law:Law"]["strategy_source"]
    assert script["source"] == "module:attr" and script["module"] == "ff_script_law" and script["sha256"] == digest
    assert runs["io-ic"]["strategy_source"] == {
        "source": "builtin", "distribution": "fuzzy_foaic", "version": importlib.metadata.version("fuzzy_foaic")
    }  # fmt: skip
    assert doc["metadata"]["strategies"]["ff_script_law:Law"] == script
    # a module that an installed distribution holds: its name and version
    from fuzzy_foaic.control.registry import provenance

    _module(monkeypatch, "numpy_law", Law=_Integrator)
    monkeypatch.setattr(_Integrator, "__module__", "numpy.testing")
    found = provenance("numpy_law:Law")
    assert found["distribution"] == "numpy" and found["version"] == importlib.metadata.version("numpy")


# ----------------------------------------------------------------------------- 10: gym offset mode checks plug-in keys


def _installed_plugin(monkeypatch, tmp_path) -> None:
    """A plug-in "ffpi" installed as a distribution (its dist-info and entry point on the path)."""
    site = tmp_path / "site"
    (site / "ff_installed").mkdir(parents=True)
    (site / "ff_installed" / "__init__.py").write_text(
        "from dataclasses import dataclass\nfrom fuzzy_foaic.control import param\n\n"
        "@dataclass(frozen=True)\nclass P:\n    ki: float = param(2e-3, low=0.0)\n\n"
        "class Law:\n    name = 'ffpi'\n    Params = P\n"
        "    def __init__(self, period_s, ki=2e-3):\n        self.ki, self.T = ki, period_s\n"
        "    def reset(self):\n        self.u = 0.0\n"
        "    def step(self, f_e, f_d):\n        self.u += self.ki * self.T * (f_d - f_e)\n        return self.u\n"
    )
    info = site / "ff_installed-0.3.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ff-installed\nVersion: 0.3\n")
    (info / "entry_points.txt").write_text("[fuzzy_foaic.strategies]\nffpi = ff_installed:Law\n")
    monkeypatch.syspath_prepend(str(site))


def test_gym_offset_mode_validates_a_plugins_keys_as_a_run_does(monkeypatch, tmp_path):
    from fuzzy_foaic.bench.construct import strategy_kwargs
    from fuzzy_foaic.gym import PolishingEnv
    from fuzzy_foaic.scenario import ScenarioError

    _installed_plugin(monkeypatch, tmp_path)
    bad = {**SHORT, "strategy.ffpi.kii": 1.0}
    sc = load_scenario(SCENARIOS / "onedof-constant.toml", bad)
    with pytest.raises(ScenarioError, match=r"strategy\.ffpi\.kii: unknown key; allowed: ki") as run_error:
        strategy_kwargs("ffpi", sc)  # what a run of it says
    for mode in ("offset", "residual"):
        with pytest.raises(ScenarioError) as gym_error:
            PolishingEnv("onedof-constant", action_mode=mode, base="io-ic", overrides=bad)
        assert str(gym_error.value) == str(run_error.value)
    with pytest.raises(ScenarioError, match=r"strategy\.ffpi\.ki = -1.0 is out of range"):
        PolishingEnv("onedof-constant", action_mode="offset", overrides={**SHORT, "strategy.ffpi.ki": -1.0})
    env = PolishingEnv("onedof-constant", action_mode="offset", overrides={**SHORT, "strategy.ffpi.ki": 1e-3})
    env.reset(seed=0)


# ----------------------------------------------------------------------------- acceptance: the README's plug-in


def test_the_readmes_controller_passes_the_check_and_records_its_signal(monkeypatch, tmp_path, capsys):
    """Built from the README's own text: its fenced example, checked, benched with --rerun, its
    signal read back from the recording; its parameter range enforced as the README says."""
    import re

    from fuzzy_foaic.cli import main
    from fuzzy_foaic.testing import check_strategy
    from fuzzy_foaic.viz import load

    section = (ROOT / "README.md").read_text().split("## Add your controller", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    (tmp_path / "mymodule.py").write_text(code)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "mymodule", raising=False)
    try:
        report = check_strategy("mymodule:MyController")
        assert report.ok and report.closed_loop_stable and report.signal_names == ("offset_mm",)
        sets = ["--set", "timing.duration_s=0.8", "--set", "timing.contact_stage_s=0.4"]
        args = ["bench", "onedof-constant", "--strategy", "mymodule:MyController", "--strategy", "io-ic"]
        assert main([*args, *sets, "--out", "out", "--rerun", "recordings"]) == 0
        runs = load(tmp_path / "recordings" / "onedof-constant.rrd")
        mine = runs["my-integral"]
        np.testing.assert_allclose(mine["offset_mm"], 1e3 * mine["u"], rtol=1e-12, atol=1e-15)
        assert np.max(np.abs(mine["offset_mm"])) > 0.1  # pressed in by millimetres, not an empty signal
        capsys.readouterr()
        # the error the README quotes, word for word
        quoted = re.search(r"`(error: strategy\.my-integral\.gain_m_per_n = [^`]*)`", section).group(1)
        assert main(["run", "onedof-constant", "--strategy", "mymodule:MyController", *sets,
                     "--set", "strategy.my-integral.gain_m_per_n=-1", "--out", "out2"]) == 2  # fmt: skip
        assert capsys.readouterr().err.strip() == quoted
        assert main(["check", "mymodule:MyController"]) == 0
    finally:
        sys.modules.pop("mymodule", None)


# ----------------------------------------------------------------------------- 11: small things


def test_list_keeps_its_columns_aligned_for_long_names(monkeypatch, capsys):
    from fuzzy_foaic.cli import main
    from fuzzy_foaic.control.registry import _REGISTRY

    law = type("LongLaw", (_Integrator,), {"name": "a-very-long-strategy-name-indeed", "title": "A very long title here"})
    monkeypatch.setitem(_REGISTRY, law.name, law)
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = lines[1 : lines.index("scenarios:")]
    starts = {(ln.index(ln.split()[1]), ln.index(ln.split(maxsplit=2)[2])) for ln in rows if ln.split()[0] != law.name}
    mine = next(ln for ln in rows if ln.split()[0] == law.name)
    assert mine.index("A very long") == next(iter(starts))[0] and len(starts) == 1  # one title column for all
    scenarios = lines[lines.index("scenarios:") + 1 : lines.index("scenarios:") + 5]
    assert len({ln.index(ln.split()[1]) for ln in scenarios}) == 1


@pytest.mark.parametrize(
    "args, hint",
    [
        (["--set", "timing.duratoin_s=1"], "; did you mean duration_s?"),
        (["--set", "plant.contact_lost_max_fractoin=0.2"], "; did you mean contact_lost_max_fraction?"),
        (["--set", "strategy.impedance.mas=1"], "; did you mean mass?"),
        (["--strategy", "fuzy-fo-aic"], "; did you mean fuzzy-fo-aic?"),
    ],
)
def test_misspelled_keys_and_strategies_get_a_did_you_mean(tmp_path, capsys, args, hint):
    from fuzzy_foaic.cli import main

    assert main(["run", "onedof-constant", *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and err.endswith(hint) and "\n" not in err


def test_the_tuning_says_one_training_scenario_and_warns_when_tpe_never_runs(tmp_path, capsys):
    from fuzzy_foaic.cli import main
    from fuzzy_foaic.tune.compare import startup_warning

    assert startup_warning(11, 10) is None
    for name, folder in (("tr", "train"), ("te", "test")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / f"{name}.toml").write_text(
            f'[scenario]\nname = "{name}"\nextends = "onedof-constant"\n'
            "[timing]\nduration_s = 0.6\ncontact_stage_s = 0.3\n"
        )
    out = tmp_path / "o"
    code = main(["tune", "--strategy", "io-ic", "--train", str(tmp_path / "train" / "tr.toml"), "--test",
                 str(tmp_path / "test" / "te.toml"), "--budget", "2", "--jobs", "1", "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    assert "warning: --budget 2 is not above --startup-trials 10: every trial is a random start-up trial" in err
    text = (out / "comparison.md").read_text()
    assert "averaged over the 1 training scenario;" in text and "TPE never runs" in text
