"""Bring your own controller: the conformance check over every strategy, the example plug-in
installed and run in a bench (fork and spawn), ``module:attr`` from the README, parameter tables."""

import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import SAFETY_S

from fuzzy_foaic.bench.construct import build_strategy
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.cli import main
from fuzzy_foaic.control import param
from fuzzy_foaic.control.registry import StrategyError, builtin_names, resolve
from fuzzy_foaic.scenario import ScenarioError, load_scenario
from fuzzy_foaic.testing import ConformanceError, check_strategy

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "pi_force_control"
SHORT = ["--set", "timing.duration_s=1.0", "--set", "timing.contact_stage_s=0.5"]


def install_example(folder: Path) -> Path:
    """The example plug-in package really installed (pip, no network) into ``folder``/site, built
    from a copy in ``folder``/src: setuptools writes build/ and *.egg-info beside what it builds."""
    target, src = folder / "site", folder / "src" / "pi_force_control"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(src)],
        capture_output=True, text=True, timeout=SAFETY_S,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return target


def _example_files() -> list[Path]:
    return sorted(p.relative_to(EXAMPLE) for p in EXAMPLE.rglob("*") if "__pycache__" not in p.parts)


EXAMPLE_BEFORE: list[Path] = []


@pytest.fixture(scope="module")
def example_site(tmp_path_factory):
    """The example plug-in package installed into a folder of its own."""
    EXAMPLE_BEFORE[:] = _example_files()
    return install_example(tmp_path_factory.mktemp("plugin"))


def test_installing_the_example_leaves_its_folder_as_it_was(example_site):
    assert (example_site / "pi_force_control" / "__init__.py").is_file()
    assert _example_files() == EXAMPLE_BEFORE, "the install wrote into examples/pi_force_control/ (build/, egg-info)"


def _cli(*args, cwd=None, extra_path=None, start_method=None, timeout=SAFETY_S):
    env = dict(os.environ)
    if extra_path:
        env["PYTHONPATH"] = os.pathsep.join([str(extra_path), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    if start_method:
        env["FUZZY_FOAIC_START_METHOD"] = start_method
    return subprocess.run(
        [sys.executable, "-m", "fuzzy_foaic", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env
    )


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_passes_the_conformance_check(name):
    report = check_strategy(resolve(name).factory)
    assert report.closed_loop_stable, report.closed_loop_stop_reason
    assert report.side_by_side == 3  # three instances of other parameters side by side, each as alone
    assert "sigma" in report.signal_names and "rho" in report.signal_names


def test_the_example_passes_the_conformance_check():
    sys.path.insert(0, str(EXAMPLE))
    try:
        from pi_force_control import PIForceControl
    finally:
        sys.path.remove(str(EXAMPLE))
    report = check_strategy(PIForceControl)
    assert report.closed_loop_stable and report.signal_names == ("integral_n_s",)
    assert report.ok and report.side_by_side == 3
    # integral action: the tracking error on the spring is far below the impedance law's k_d offset (2 N)
    assert report.closed_loop_rms_error_n < 0.5


class _Stateful:
    """Breaks the interface: reset() forgets to clear the integral."""

    def __init__(self, period_s):
        self.period_s, self.acc = period_s, 0.0

    def reset(self):
        pass

    def step(self, f_e, f_d):
        self.acc += (f_d - f_e) * 1e-6
        return self.acc


class _NaN:
    def __init__(self, period_s):
        pass

    def reset(self):
        pass

    def step(self, f_e, f_d):
        return float("nan") if f_e > 40.0 else 0.0


@pytest.mark.parametrize("factory, words", [(_Stateful, "state survives reset"), (_NaN, "step\\(\\) returned nan")])
def test_the_conformance_check_catches_broken_strategies(factory, words):
    with pytest.raises(ConformanceError, match=words):
        check_strategy(factory)


@dataclass(frozen=True)
class _PIParams:
    kp: float = param(2e-5, unit="m/N", low=0.0, high=1e-2, low_open=False, search=(1e-6, 1e-3, "log"))
    ki: float = param(2e-3, unit="m/(N s)", low=0.0, high=1.0, low_open=False, search=(1e-4, 1e-1, "log"))


class _PI:
    """A PI force law with both forms, one arithmetic: floats for one world, arrays for ``batch()``."""

    Params = _PIParams

    def __init__(self, period_s, kp=2e-5, ki=2e-3):
        self.period_s, self.kp, self.ki = period_s, kp, ki

    @classmethod
    def batch(cls, period_s, parameters):
        return cls(period_s, *(np.array([p[k] for p in parameters]) for k in ("kp", "ki")))

    def reset(self):
        self.integral = 0.0 * self.kp

    def step(self, f_e, f_d):
        c = f_d - f_e
        self.integral = self.integral + c * self.period_s
        return self.kp * c + self.ki * self.integral

    def signals(self):
        return {"integral_n_s": self.integral}


class _SharedPI(_PI):
    """The trap: its integrator is a class attribute, one for every instance (every world of a batch)."""

    batch = None
    integral = 0.0

    def reset(self):
        _SharedPI.integral = 0.0

    def step(self, f_e, f_d):
        c = f_d - f_e
        _SharedPI.integral += c * self.period_s
        return self.kp * c + self.ki * _SharedPI.integral


class _LastGain(_PI):
    """Its gain is a class attribute set by the constructor: the last instance built wins."""

    batch = None

    def __init__(self, period_s, kp=2e-5, ki=2e-3):
        super().__init__(period_s, kp, ki)
        type(self).kp = kp
        del self.kp


class _ColumnPI(_PI):
    """The trap: its batched form gives a column of shape (n, 1)."""

    @classmethod
    def batch(cls, period_s, parameters):
        inner = _PI.batch(period_s, parameters)
        column = type("Column", (), {"reset": inner.reset, "signals": inner.signals,
                                     "step": lambda self, f_e, f_d: inner.step(f_e, f_d)[:, None]})
        return column()


class _OneGainPI(_PI):
    """Its batched form takes the first world's gains for every world."""

    @classmethod
    def batch(cls, period_s, parameters):
        return _PI.batch(period_s, [parameters[0]] * len(parameters))


class _ArrayOut(_PI):
    batch = None

    def step(self, f_e, f_d):
        u = super().step(f_e, f_d)
        return np.array([u, u])


def test_the_check_passes_a_law_with_its_state_on_the_instance_and_a_batch_of_the_scalar_numbers():
    report = check_strategy(_PI, steps=100, closed_loop_s=0.6)
    assert report.ok and report.side_by_side == 3 and report.batch_checked
    assert report.signal_names == ("integral_n_s",)


@pytest.mark.parametrize("factory", [_SharedPI, _LastGain])
def test_the_check_fails_state_shared_between_instances_in_one_line(monkeypatch, capsys, factory):
    # correct alone (open loop, reset, closed loop); wrong beside another instance, as in a batch
    report = check_strategy(factory, steps=100, closed_loop_s=0.6, raise_on_failure=False)
    assert report.closed_loop_stable
    assert len(report.failures) == 1 and report.failures[0].startswith("side by side: instance ")
    assert "share state" in report.failures[0]
    monkeypatch.setitem(sys.modules, "ff_trap", type(sys)("ff_trap"))
    sys.modules["ff_trap"].Trap = factory
    assert main(["check", "ff_trap:Trap"]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("FAIL Trap: side by side:"), out


def test_the_check_fails_a_batched_form_of_the_wrong_shape_in_one_line(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ff_trap", type(sys)("ff_trap"))
    sys.modules["ff_trap"].Column = _ColumnPI
    assert main(["check", "ff_trap:Column"]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1, out
    assert "batch(period_s, parameters) of 3 instances: step() returned ndarray float64 of shape (3, 1)" in out[0]
    assert "expected a float array of shape (3,)" in out[0]


def test_the_check_fails_a_batched_form_that_gives_other_numbers_than_the_scalar_form():
    report = check_strategy(_OneGainPI, steps=50, closed_loop_s=0.6, raise_on_failure=False)
    assert len(report.failures) == 1 and "instance 2 (kp = " in report.failures[0]
    assert report.failures[0].endswith("the batched form must give the scalar form's numbers")


def test_the_check_says_what_a_step_that_returns_an_array_returned(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ff_trap", type(sys)("ff_trap"))
    sys.modules["ff_trap"].ArrayOut = _ArrayOut
    assert main(["check", "ff_trap:ArrayOut"]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "raised" not in out[0], out
    assert out[0].startswith("FAIL ArrayOut: step() returned an array (float64 of shape (2,)")
    assert "expected one float, the offset u [m]" in out[0]


class _Named(_PI):
    batch = None


def _clash_module(monkeypatch):
    module = type(sys)("ff_names")
    module.Clash = type("Clash", (_Named,), {"name": "io-ic"})  # a built-in's name
    module.Twin = type("Twin", (_Named,), {"name": "twin"})
    module.Twin2 = type("Twin2", (_Named,), {"name": "twin"})
    monkeypatch.setitem(sys.modules, "ff_names", module)


_COMMANDS = {
    "run": lambda out, specs: ["run", "onedof-constant", *(a for s in specs for a in ("--strategy", s)), "--out", out],
    "bench": lambda out, specs: ["bench", "onedof-constant", *(a for s in specs for a in ("--strategy", s)),
                                 "--out", out],
    "study": lambda out, specs: ["study", "onedof-paper-choices", "--samples", "2",
                                 *(a for s in specs for a in ("--strategy", s)), "--out", out],
    "tune": lambda out, specs: ["tune", "--train", "onedof-constant", "--test", "onedof-sine", "--budget", "2",
                                *(a for s in specs for a in ("--strategy", s)), "--out", out],
    "evaluate": lambda out, specs: ["evaluate", *specs, "--protocol", "smoke", "--out", out],
}


@pytest.mark.parametrize("command", list(_COMMANDS))
@pytest.mark.parametrize(
    "specs, words",
    [
        (["ff_names:Clash", "io-ic"], r"the built-in io-ic and ff_names:Clash \(\S+test_plugins.py\) are both named 'io-ic'"),
        (["ff_names:Clash"], r"the built-in io-ic and ff_names:Clash \(\S+\) are both named 'io-ic'"),
        (["ff_names:Twin", "ff_names:Twin2"], r"ff_names:Twin \(\S+\) and ff_names:Twin2 \(\S+\) are both named 'twin'"),
    ],
)
def test_one_name_is_one_controller_in_every_command(monkeypatch, capsys, tmp_path, command, specs, words):
    _clash_module(monkeypatch)
    out = tmp_path / "out"
    assert main(_COMMANDS[command](str(out), specs)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(words, err[0]), err  # the two sources: the file of each plug-in
    assert "one name is one controller" in err[0]
    assert not any(out.glob("*.json")) and not any(out.glob("*.parquet"))  # refused before any run


def test_installed_plugin_is_listed_by_name(example_site):
    proc = _cli("list", extra_path=example_site)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^\s+pi\s+PI force\s+entry-point pi-force-control", proc.stdout, re.M), proc.stdout


@pytest.mark.parametrize("start_method", ["fork", "spawn"])
def test_plugin_runs_in_a_bench_next_to_the_builtins(example_site, tmp_path, start_method):
    out = tmp_path / "out"
    proc = _cli(
        "bench", "onedof-constant", "puma560-constant", "--strategy", "pi", "--strategy", "io-ic",
        "--jobs", "2", "--out", str(out), extra_path=example_site, start_method=start_method,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "results.json").read_text())
    runs = {(r["scenario"], r["strategy"]): r for r in doc["runs"]}
    assert set(runs) == {(s, n) for s in ("onedof-constant", "puma560-constant") for n in ("pi", "io-ic")}
    pi = runs[("onedof-constant", "pi")]
    assert pi["strategy_parameters"] == {"kp": 2e-5, "ki": 2e-3}
    assert pi["signals"] == ["integral_n_s"] and pi["metrics"]["stable"]
    assert pi["strategy_source"] == {"source": "entry-point", "distribution": "pi-force-control", "version": "0.1.0"}
    # io-ic keeps a k_d offset; the PI's integral removes it (both on the same 1-DOF task)
    assert pi["metrics"]["rms_error_n"] < runs[("onedof-constant", "io-ic")]["metrics"]["rms_error_n"]
    assert "| pi |" in proc.stdout and "| io-ic |" in proc.stdout
    assert doc["metadata"]["planned_runs"] == 4 and doc["metadata"]["complete"] is True


def _readme_plugin() -> str:
    """The controller of the README's "Add your controller" section, as written there."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Add your controller", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_a_controller_written_from_the_readme_runs_as_module_attr(tmp_path):
    code = _readme_plugin()
    assert len(code.strip().splitlines()) <= 40, "the README's plug-in stays short enough to read at once"
    (tmp_path / "mymodule.py").write_text(code)
    proc = _cli(
        "bench", "onedof-constant", "--strategy", "mymodule:MyController", "--strategy", "io-ic", *SHORT,
        "--out", "out", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    labels = [r["label"] for r in json.loads((tmp_path / "out" / "results.json").read_text())["runs"]]
    assert labels == ["my-integral", "io-ic"]


def test_plugin_parameters_are_validated_with_one_line_errors(example_site, tmp_path):
    bad = _cli("run", "onedof-constant", "--strategy", "pi", "--set", "strategy.pi.kp=-1.0", "--out", str(tmp_path),
               extra_path=example_site)  # fmt: skip
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "error: strategy.pi.kp = -1.0 is out of range: allowed [0, 0.01)",
    ]
    unknown = _cli("run", "onedof-constant", "--strategy", "pi", "--set", "strategy.pi.kq=1.0", "--out", str(tmp_path),
                   extra_path=example_site)  # fmt: skip
    assert unknown.returncode == 2 and "strategy.pi.kq: unknown key; allowed: kp, ki" in unknown.stderr


def test_per_strategy_table_overrides_the_shared_group_for_that_strategy_only():
    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", {"strategy.fo-aic.fractional.alpha": 1.3})
    assert build_strategy("fo-aic", sc).parameters["fractional"]["alpha"] == 1.3
    assert build_strategy("fuzzy-fo-aic", sc).parameters["fractional"]["alpha"] == sc.strategy.fractional.alpha
    # the IOA form actually used is recorded, not "paper"
    assert build_strategy("fuzzy-fo-aic", sc).parameters["fractional"]["ioa_form"] == "effective"
    assert build_strategy("fo-aic", sc).parameters["fractional"]["ioa_form"] == "parallel"
    with pytest.raises(ScenarioError, match=r"^strategy\.fo-aic\.fractional\.alpha = 2\.5 is out of range"):
        build_strategy("fo-aic", load_scenario(ROOT / "scenarios/onedof-constant.toml",
                                               {"strategy.fo-aic.fractional.alpha": 2.5}))  # fmt: skip


def test_unknown_strategy_names_say_what_is_known():
    with pytest.raises(StrategyError, match="choose one of io-ic, io-aic"):
        resolve("pid")
    with pytest.raises(StrategyError, match="cannot import no_such_module: ModuleNotFoundError"):
        resolve("no_such_module:X")


def test_a_run_records_the_strategys_signals_as_traces():
    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", {"timing.duration_s": 0.4, "timing.contact_stage_s": 0.2})
    result = run(RunSpec("fuzzy-fo-aic", "fuzzy-fo-aic", sc))
    assert result.signal_names == ("sigma", "rho")
    assert len(result.traces["sigma"]) == len(result.traces["t"])
    assert result.traces["rho"][0] == 0.0  # the adaptive term starts at rest


# ----------------------------------------------------------------------------- a plug-in that fails

EVIL = '''
class Raises:
    """step() raises at its 104th call (t = 103 T = 0.412 s)."""
    def __init__(self, period_s):
        self.n = 0
    def reset(self):
        self.n = 0
    def step(self, f_e, f_d):
        self.n += 1
        if self.n > 103:
            raise RuntimeError("boom\\n  second line")
        return 0.001

class CtorRaises:
    def __init__(self, period_s):
        raise ValueError("bad constructor")
    def reset(self):
        pass
    def step(self, f_e, f_d):
        return 0.0

class Quiet:
    """The interface's shape: a 1 mm offset, no state."""
    def __init__(self, period_s):
        pass
    def reset(self):
        pass
    def step(self, f_e, f_d):
        return 0.001

class ReturnsString(Quiet):
    def step(self, f_e, f_d):
        return "0.001"

class BadSignals(Quiet):
    def signals(self):
        return {"gain": None}

class ShadowsTrace(Quiet):
    """A signal named like a loop trace (it would overwrite the recorded offset)."""
    def signals(self):
        return {"u": 1.0}

class Interrupts(Quiet):
    def step(self, f_e, f_d):
        raise KeyboardInterrupt
'''
EVIL_SHORT = {"timing.duration_s": 0.6, "timing.contact_stage_s": 0.3, "plant.contact_lost_max_fraction": 1.0}
"""Short runs; Raises holds the tool 1 mm short of the surface until it raises at 0.412 s, so the
contact-loss share bound (0.1 of the 0.3 s stage: 0.33 s) is off to let it get there."""


@pytest.fixture
def evil(tmp_path, monkeypatch):
    """A folder holding the module ``ff_evil`` (on ``sys.path`` for this test)."""
    (tmp_path / "ff_evil.py").write_text(EVIL)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("ff_evil", None)
    yield tmp_path
    sys.modules.pop("ff_evil", None)


@pytest.mark.parametrize(
    "attr, reason",
    [
        ("Raises", "strategy_error: RuntimeError: boom second line at t = 0.412 s"),
        ("CtorRaises", "strategy_error: ValueError: bad constructor in the constructor, before t = 0"),
        ("ReturnsString", "strategy_error: step() returned str '0.001', expected a number (the offset u [m]) "
                          "at t = 0.000 s"),
        ("BadSignals", "strategy_error: signals()['gain'] = NoneType None, expected a number at t = 0.000 s"),
        ("ShadowsTrace", "strategy_error: signals(): name 'u' is empty, not a string, or taken by the loop's own "
                         "traces at t = 0.000 s"),
    ],
)  # fmt: skip
def test_a_failing_plugin_is_a_failed_run_and_the_bench_keeps_the_others(evil, tmp_path, attr, reason):
    from fuzzy_foaic.bench.runner import plan, run_bench

    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", EVIL_SHORT)
    (tmp_path / "out").mkdir()
    records = run_bench(plan([sc], [f"ff_evil:{attr}", "io-ic"]), tmp_path / "out", jobs=1)
    failed, kept = records
    assert failed["label"] == attr and failed["stop_reason"] == reason
    assert failed["metrics"]["stable"] is False
    assert kept["label"] == "io-ic" and kept["metrics"]["stable"] is True and kept["stop_reason"] is None
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert [r["label"] for r in doc["runs"]] == [attr, "io-ic"] and doc["metadata"]["complete"] is True


def test_a_plugin_failing_in_step_keeps_its_traces_up_to_the_period_before(evil):
    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", EVIL_SHORT)
    result = run(RunSpec("Raises", "ff_evil:Raises", sc))
    assert result.stop_reason.split(":")[0] == "strategy_error"
    assert len(result.traces["t"]) == 103 and result.traces["t"][-1] == pytest.approx(0.408)
    # the metrics cover the samples reached: u = 1 mm stays 1 mm short of the surface, f_d = 10 N
    assert result.metrics["contact_time_s"] is None and result.metrics["rms_error_n"] == pytest.approx(10.0)


def test_a_plugins_keyboard_interrupt_is_never_swallowed(evil):
    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", EVIL_SHORT)
    with pytest.raises(KeyboardInterrupt):
        run(RunSpec("Interrupts", "ff_evil:Interrupts", sc))


def test_a_failing_plugin_is_a_failed_study_row_and_a_penalised_trial(evil):
    from fuzzy_foaic.study.execute import run_row
    from fuzzy_foaic.study.plan import Row
    from fuzzy_foaic.tune.objective import DEFAULT_OBJECTIVE, PENALTY, parse_objective

    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", EVIL_SHORT)
    bad = run_row(Row(0, "CtorRaises", "ff_evil:CtorRaises", sc))
    good = run_row(Row(0, "io-ic", "io-ic", sc))
    assert bad["failed"] and not bad["stable"] and bad["stop_reason"].startswith("strategy_error: ValueError")
    assert not good["failed"]
    objective = parse_objective(DEFAULT_OBJECTIVE)
    assert objective.of_runs([bad])[0] == PENALTY and objective.of_runs([good])[0] < PENALTY


@pytest.mark.parametrize("command, jobs", [("run", []), ("bench", ["--jobs", "2"])])
def test_cli_keeps_both_runs_when_a_plugin_raises(evil, command, jobs):
    proc = _cli(
        command, "onedof-constant", "--strategy", "ff_evil:Raises", "--strategy", "io-ic", *SHORT, *jobs,
        "--out", "out", cwd=evil,
    )  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Raises: strategy_error: RuntimeError: boom second line at t = 0.412 s" in lines[0]
    runs = {r["label"]: r for r in json.loads((evil / "out" / "results.json").read_text())["runs"]}
    assert set(runs) == {"Raises", "io-ic"}
    assert runs["io-ic"]["metrics"]["stable"] and not runs["Raises"]["metrics"]["stable"]


# ----------------------------------------------------------------------------- misspelled tables


def test_cli_refuses_a_misspelled_strategy_table_before_any_run(tmp_path):
    (tmp_path / "typo.toml").write_text(
        f'[scenario]\nextends = "{(ROOT / "scenarios/onedof-constant.toml").as_posix()}"\nname = "typo"\n\n'
        "[strategy.fuzy]\nerror_range_n = 5.0\n"
    )
    proc = _cli("run", "typo.toml", "--strategy", "io-ic", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: strategy.fuzy: no such strategy (available: io-ic, io-aic")
    assert "or a group: impedance" in lines[0] and "did you mean fuzzy?" in lines[0]
    assert not (tmp_path / "out" / "results.json").exists()


def test_plan_refuses_tables_of_no_strategy_and_validates_every_builtin_table(evil):
    from fuzzy_foaic.bench.runner import plan

    base = ROOT / "scenarios/onedof-constant.toml"

    def planned(overrides, strategies=("io-ic",)):
        return plan([load_scenario(base, {**EVIL_SHORT, **overrides})], list(strategies))

    with pytest.raises(ScenarioError, match=r"^strategy\.nonexist: no such strategy \(available: io-ic"):
        planned({"strategy.nonexist.k": 1})
    with pytest.raises(ScenarioError, match=r"^strategy\.fuzzy-fo-aik: .*did you mean fuzzy-fo-aic\?$"):
        planned({"strategy.fuzzy-fo-aik.k_d": 1.0})
    # a built-in's table is validated even when that built-in does not run
    with pytest.raises(ScenarioError, match=r"^strategy\.fuzzy-fo-aic\.bogus: unknown key"):
        planned({"strategy.fuzzy-fo-aic.bogus": 5})
    # a plug-in's table is the plug-in's when it runs, refused when it does not (it is no strategy
    # then), unless keyed by its module:attr spec (not imported to check)
    with pytest.raises(ScenarioError, match=r'^strategy\.Raises: no such strategy .*\[strategy\."module:attr"\]$'):
        planned({"strategy.Raises.k": 1})
    assert [s.label for s in planned({"strategy.ff_evil:Raises.k": 1})] == ["io-ic"]
    # a factory without Params must take its table's keys: refused before any run, not in it
    with pytest.raises(ScenarioError, match=r"^strategy\.Raises: the factory does not take these parameters"):
        planned({"strategy.Raises.k": 1}, ["ff_evil:Raises"])
    # valid: a shared group, a built-in's valid table that does not run, and the running strategies' own
    specs = planned({"strategy.fuzzy.error_range_n": 5.0, "strategy.fo-aic.fractional.alpha": 1.3,
                     "strategy.io-ic.impedance.mass": 2.0})  # fmt: skip
    assert [s.label for s in specs] == ["io-ic"]


def test_a_builtin_strategys_bug_is_a_traceback_not_a_failed_run(monkeypatch):
    """Only a plug-in's exception is its run's failure: one from a built-in is this package's bug."""
    from fuzzy_foaic.bench.construct import build_strategy

    sc = load_scenario(ROOT / "scenarios/onedof-constant.toml", EVIL_SHORT)
    cls = type(build_strategy("io-ic", sc).strategy)

    def broken(self, f_e, f_d):
        raise RuntimeError("a bug")

    monkeypatch.setattr(cls, "step", broken)
    with pytest.raises(RuntimeError, match="a bug"):
        run(RunSpec("io-ic", "io-ic", sc))


# ----------------------------------------------------------------------------- register() from a script or notebook


def _controller_class(gain: float = 2e-5):
    class Reregistered:
        name = "reregistered"

        def __init__(self, period_s, gain=gain):
            self.gain = gain

        def reset(self):
            pass

        def step(self, f_e, f_d):
            return self.gain * (f_d - f_e)

    return Reregistered


def test_register_again_is_a_no_op_and_a_different_class_is_refused_with_both_sources():
    from fuzzy_foaic.control import registry

    first = _controller_class()
    try:
        assert registry.register(first) is first
        assert registry.register(first) is first  # the same class again (a cell run twice)
        assert registry.register(_controller_class()) is not None  # the same code defined again
        other = type("Reregistered", (), {"name": "reregistered", "step": lambda s, f_e, f_d: 0.0,
                                           "reset": lambda s: None, "__init__": lambda s, period_s: None})
        with pytest.raises(StrategyError, match=r"registered already, from .*test_plugins.*; this one is from "):
            registry.register(other)
        registry.register(other, replace=True)
        assert resolve("reregistered").factory is other
        with pytest.raises(StrategyError, match=r"a built-in's"):
            registry.register(first, name="io-ic")
    finally:
        registry._REGISTRY.pop("reregistered", None)


def test_register_refuses_an_instance_in_one_line():
    from fuzzy_foaic.control import registry

    with pytest.raises(StrategyError, match=r"an instance of Reregistered; pass the class itself") as err:
        registry.register(_controller_class()(0.004))
    assert "\n" not in str(err.value)


def test_a_registered_class_is_recorded_with_its_file_and_sha256():
    import hashlib

    from fuzzy_foaic.bench.runner import record_of
    from fuzzy_foaic.control import registry

    cls = _controller_class()
    try:
        registry.register(cls)
        sc = load_scenario(ROOT / "scenarios" / "onedof-constant.toml",
                           {"timing.duration_s": 0.2, "timing.contact_stage_s": 0.1})
        source = record_of(run(RunSpec("reregistered", "reregistered", sc)))["strategy_source"]
    finally:
        registry._REGISTRY.pop("reregistered", None)
    assert source["source"] == "registered" and source["file"] == __file__
    assert source["sha256"] == hashlib.sha256(Path(__file__).read_bytes()).hexdigest()
