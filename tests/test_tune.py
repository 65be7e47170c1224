"""Equal-budget tuning: the objective expression, seeded reproducibility, resume after SIGINT,
the equal budget, tuned no worse than default (trial 0 is the default), the failure penalty on a
space that diverges by the Jury criterion, and the written files loaded back by ``bench``."""

import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import SAFETY_S

from fuzzy_foaic.cli import main
from fuzzy_foaic.control import Validated, param
from fuzzy_foaic.scenario import ScenarioError
from fuzzy_foaic.tune.objective import PENALTY, parse_objective
from fuzzy_foaic.tune.pipeline import run_tuning
from fuzzy_foaic.tune.sets import load_set, make_target
from fuzzy_foaic.tune.tuner import Settings

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "scenarios" / "onedof-constant.toml"


def _scenario(folder: Path, name: str, extra: str = "", duration: float = 1.0, contact: float = 0.5) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(
        f'[scenario]\nextends = "{BASE}"\nname = "{name}"\n'
        f"[timing]\nduration_s = {duration}\ncontact_stage_s = {contact}\n{extra}\n"
    )
    return path


def _sets(tmp_path: Path, duration: float = 1.0, contact: float = 0.5) -> tuple[list[str], list[str]]:
    train = [
        _scenario(tmp_path / "train", "tr-const", duration=duration, contact=contact),
        _scenario(tmp_path / "train", "tr-sine", '[force]\nprofile = "sine"\n', duration, contact),
    ]
    test = [_scenario(tmp_path / "test", "te-stiff", "[surface]\nstiffness_n_per_m = 8000.0\n", duration, contact)]
    return [str(p) for p in train], [str(p) for p in test]


def _settings(budget: int = 6, seed: int = 0, objective: str = "rms_error_pct + 0.5 * overshoot_pct") -> Settings:
    return Settings(parse_objective(objective), budget, seed, batch_size=2, startup_trials=2)


def _trials(doc: dict, name: str) -> list[tuple]:
    return [(t["number"], t["params"], t["objective"]) for t in doc["strategies"][name]["trials"]]


# ----------------------------------------------------------------------------- objective


def test_objective_is_the_documented_expression_on_averaged_metrics():
    obj = parse_objective("rms_error_pct + 0.5 * overshoot_pct - (max_error_pct / 4)")
    assert obj.names == ("rms_error_pct", "overshoot_pct", "max_error_pct")
    runs = [
        {"rms_error_pct": 2.0, "overshoot_pct": 10.0, "max_error_pct": 8.0, "failed": False},
        {"rms_error_pct": 4.0, "overshoot_pct": 30.0, "max_error_pct": 0.0, "failed": False},
    ]
    value, means = obj.of_runs(runs)
    assert value == pytest.approx(3.0 + 0.5 * 20.0 - 4.0 / 4)  # on the means: 3, 20, 4
    assert means["overshoot_pct"] == pytest.approx(20.0)
    assert obj.of_runs([*runs, {**runs[0], "failed": True}])[0] == PENALTY
    assert obj.of_runs([{**runs[0], "max_error_pct": None}])[0] == PENALTY  # a used metric is missing
    assert parse_objective("rms_error_pct / (overshoot_pct - 10)").of_runs(runs[:1])[0] == PENALTY  # 1/0


@pytest.mark.parametrize("text", ["__import__('os').system('true')", "rms_error_pct ** 2", "foo + 1",
                                  "rms_error_pct +", "rms_error_pct if True else 1", "2 * 3", "", "stable",
                                  "rms_error_pct / 0", "rms_error_pct / (2 - 2.0)", "rms_error_n / (1 / 0)",
                                  "rms_error_n / (1e308 * 10 - 1e308 * 10)"])
def test_bad_objective_is_one_error_naming_the_option(text):
    with pytest.raises(ScenarioError, match="^--objective"):
        parse_objective(text)


def test_bad_objective_on_the_command_line(tmp_path, capsys):
    train, test = _sets(tmp_path)
    code = main(["tune", "--strategy", "io-ic", "--train", *train, "--test", *test, "--budget", "2",
                 "--objective", "rms_error_pct ** 2", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --objective")
    assert not (tmp_path / "o" / "optuna.log").exists()


# ----------------------------------------------------------------------------- spaces and budget


def test_spaces_are_the_declared_ranges_of_the_groups_each_law_uses(tmp_path):
    train, _ = _sets(tmp_path)
    cases = load_set(train, "--train", ["io-ic", "fuzzy-fo-aic"])
    ic = make_target("io-ic", cases)
    fo = make_target("fuzzy-fo-aic", cases)
    assert {d.key for d in ic.dims} == {"impedance.mass", "impedance.damping", "impedance.stiffness", "pre_pid.kp"}
    assert {d.key for d in fo.dims} == {"impedance.mass", "impedance.damping", "fractional.alpha",
                                        "fuzzy.error_range_n", "fuzzy.rate_range_n_per_s", "pre_pid.kp"}
    mass = next(d for d in ic.dims if d.key == "impedance.mass")
    assert (mass.low, mass.high, mass.log) == (0.1, 100.0, True)
    assert ic.defaults == {"impedance.mass": 1.0, "impedance.damping": 44.0, "impedance.stiffness": 500.0,
                           "pre_pid.kp": 1.0}  # onedof-constant.toml's values
    assert ic.defaults_agree


def test_a_study_file_gives_one_scenario_per_sample(tmp_path):
    path = tmp_path / "set.toml"
    path.write_text(
        f'[scenario]\nextends = "{BASE}"\nname = "st"\n[timing]\nduration_s = 1.0\ncontact_stage_s = 0.5\n'
        '[study]\nsamples = 3\nseed = 1\nsampler = "random"\n[study.vary]\n'
        '"surface.stiffness_n_per_m" = { uniform = [3000.0, 6000.0] }\n'
    )
    from fuzzy_foaic.study.sampler import sample_values
    from fuzzy_foaic.study.spec import load_study

    cases = load_set([str(path)], "--train", ["io-ic"])
    expected = [v["surface.stiffness_n_per_m"] for v in sample_values(load_study(path, strategies=["io-ic"]))]
    assert [c.label for c in cases] == ["st[0]", "st[1]", "st[2]"]
    assert [c.scenario.surface.stiffness_n_per_m for c in cases] == expected
    assert all(3000.0 <= k <= 6000.0 for k in expected) and len(set(expected)) == 3
    sweep = _scenario(tmp_path, "sw", '[sweep]\nstrategy = "fo-aic"\nparameter = "strategy.fractional.alpha"\n'
                      "values = [1.5, 1.7]\n")
    with pytest.raises(ScenarioError, match="sweep"):
        load_set([str(sweep)], "--train", ["io-ic"])


def test_a_misspelled_strategy_table_in_a_tuning_set_is_refused(tmp_path):
    """As in a bench: a table naming no strategy or group would silently do nothing."""
    typo = _scenario(tmp_path, "typo", "[strategy.fuzy]\nerror_range_n = 5.0\n")
    with pytest.raises(ScenarioError, match=r"^strategy.fuzy: no such strategy"):
        load_set([str(typo)], "--train", ["io-ic"])
    ok = _scenario(tmp_path, "ok", "[strategy.fuzzy]\nerror_range_n = 5.0\n")  # a shared group
    assert [c.label for c in load_set([str(ok)], "--train", ["io-ic"])] == ["ok"]


def test_equal_budget_default_first_and_tuned_no_worse(tmp_path):
    train, test = _sets(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    res = run_tuning(["io-ic", "fuzzy-fo-aic"], train, test, _settings(budget=5), out)
    doc = json.loads((out / "tuning.json").read_text())
    for name in ("io-ic", "fuzzy-fo-aic"):
        s = doc["strategies"][name]
        assert [t["number"] for t in s["trials"]] == [0, 1, 2, 3, 4]  # exactly N, both strategies
        first = s["trials"][0]
        assert first["default"] and first["params"] == s["defaults"]
        assert s["best"]["objective"] <= first["objective"]  # guaranteed: trial 0 is the default
        assert s["best"]["objective"] == min(t["objective"] for t in s["trials"])
        for t in s["trials"]:
            assert len(t["runs"]) == 2
            if t["objective"] < PENALTY:  # the objective is the expression on the averaged metrics
                m = [r for r in t["runs"]]
                rms = sum(r["rms_error_pct"] for r in m) / 2
                over = sum(r["overshoot_pct"] for r in m) / 2
                assert t["objective"] == pytest.approx(rms + 0.5 * over, rel=1e-12)
        fragment = tomllib.loads(res.fragments[name].read_text())
        flat = {f"{g}.{k}": v for g, table in fragment["strategy"][name].items() for k, v in table.items()}
        assert flat == s["best"]["params"]
    assert (out / "comparison.md").is_file() and (out / "convergence.png").stat().st_size > 0
    assert (out / "test_paired.png").stat().st_size > 0
    text = (out / "comparison.md").read_text()
    assert "## Ranking on the test set, before and after tuning" in text and "te-stiff" in text


def test_a_rerun_adds_no_trial_and_a_larger_budget_tops_up(tmp_path):
    train, test = _sets(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    first = run_tuning(["io-ic"], train, test, _settings(budget=4), out).doc
    again = run_tuning(["io-ic"], train, test, _settings(budget=4), out).doc
    assert _trials(again, "io-ic") == _trials(first, "io-ic")
    more = run_tuning(["io-ic"], train, test, _settings(budget=6), out).doc
    direct_dir = tmp_path / "direct"
    direct_dir.mkdir()
    direct = run_tuning(["io-ic"], train, test, _settings(budget=6), direct_dir).doc
    assert _trials(more, "io-ic") == _trials(direct, "io-ic")  # 4 is a multiple of the batch size 2
    with pytest.raises(ScenarioError, match="--budget 3"):
        run_tuning(["io-ic"], train, test, _settings(budget=3), out)
    from fuzzy_foaic.bench.results import OutputError

    with pytest.raises(OutputError, match="objective"):
        run_tuning(["io-ic"], train, test, _settings(budget=6, objective="rms_error_pct"), out)


def test_a_refused_tuning_prints_its_error_alone(tmp_path, capsys):
    train, test = _sets(tmp_path, duration=0.4, contact=0.2)
    args = ["tune", "--strategy", "io-ic", "--train", train[0], "--test", *test, "--batch", "2", "--jobs", "1",
            "--out", str(tmp_path / "out")]  # fmt: skip
    assert main([*args, "--budget", "2"]) == 0
    assert "warning: --budget 2 is not above --startup-trials 10" in capsys.readouterr().err  # it runs, TPE never does
    assert main([*args, "--budget", "1"]) == 2  # the folder holds 2 trials: refused, with no warning before
    assert capsys.readouterr().err.strip().splitlines() == [
        f"error: --budget 1: {tmp_path / 'out'} already holds 2 trials of io-ic; give --budget >= 2, or another --out"
    ]


def test_a_tuning_set_s_files_extend_shipped_scenarios_and_studies_by_name(tmp_path):
    scenario = tmp_path / "mine.toml"
    scenario.write_text('[scenario]\nextends = "onedof-sine"\nname = "mine"\n[timing]\nduration_s = 0.8\ncontact_stage_s = 0.4\n')
    study = tmp_path / "my-study.toml"  # a shipped study by name: its [study] and [study.vary] inherited
    study.write_text('[scenario]\nextends = "onedof-paper-choices"\nname = "my-study"\n[study]\nsamples = 2\nsampler = "random"\n')
    cases = load_set([str(scenario), str(study)], "--train", ["io-ic"])
    assert cases[0].label == "mine" and cases[0].scenario.force.profile == "sine"
    assert cases[0].scenario.timing.duration_s == 0.8
    assert [c.label for c in cases[1:]] == ["my-study[0]", "my-study[1]"]


# ----------------------------------------------------------------------------- reproducibility


def test_seeded_tuning_gives_the_same_trials_on_one_or_two_processes(tmp_path):
    train, test = _sets(tmp_path)
    docs = []
    for i, jobs in enumerate((1, 2)):
        out = tmp_path / f"out{i}"
        out.mkdir()
        docs.append(run_tuning(["fo-aic"], train, test, _settings(budget=6), out, jobs=jobs).doc)
    assert _trials(docs[0], "fo-aic") == _trials(docs[1], "fo-aic")  # params and objectives, exactly
    other = tmp_path / "seed1"
    other.mkdir()
    d1 = run_tuning(["fo-aic"], train, test, _settings(budget=6, seed=1), other).doc
    p0 = [t[1] for t in _trials(docs[0], "fo-aic")]
    p1 = [t[1] for t in _trials(d1, "fo-aic")]
    assert p0[0] == p1[0]  # trial 0: the defaults, whatever the seed
    assert all(a != b for a, b in zip(p0[1:], p1[1:]))  # continuous draws: equal only by chance


def _processes_naming(path: Path, within_s: float) -> list[int]:
    """Processes whose command line names ``path`` (polled until none is left, up to ``within_s``)."""
    deadline = time.monotonic() + within_s
    while True:
        found = []
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    if str(path).encode() in (entry / "cmdline").read_bytes():
                        found.append(int(entry.name))
                except OSError:
                    pass
        if not found or time.monotonic() > deadline:
            return found
        time.sleep(0.1)


def test_resume_after_sigint_gives_the_trials_of_an_uninterrupted_run(tmp_path):
    # the signal is sent as soon as the first batch is told (tuning.json), 5 batches before the end
    train, test = _sets(tmp_path)
    budget = 12
    out = tmp_path / "out"
    args = ["tune", "--strategy", "io-aic", "--train", *train, "--test", *test, "--budget", str(budget),
            "--batch", "2", "--startup-trials", "2", "--jobs", "2", "--out", str(out)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "fuzzy_foaic", *args], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + SAFETY_S
        while not (out / "tuning.json").exists():  # written after the first batch is told
            if proc.poll() is not None:
                pytest.fail(f"tune ended (status {proc.returncode}) before its first batch: {proc.communicate()[1]}")
            assert time.monotonic() < deadline
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=SAFETY_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("interrupted:")
    if Path("/proc").is_dir():
        assert _processes_naming(out, within_s=SAFETY_S) == []  # the pool's workers ended with it
    partial = json.loads((out / "tuning.json").read_text())
    told = partial["strategies"]["io-aic"]["trials_done"]
    assert 2 <= told < budget  # interrupted mid-tuning
    assert not (out / "comparison.md").exists()

    settings = Settings(parse_objective("rms_error_pct + 0.5 * overshoot_pct"), budget, 0, 2, 2)
    resumed = run_tuning(["io-aic"], train, test, settings, out, jobs=2).doc  # the same trials
    reference_dir = tmp_path / "reference"
    reference_dir.mkdir()
    reference = run_tuning(["io-aic"], train, test, settings, reference_dir, jobs=2).doc
    # exactly N trials, and trial by trial the same parameters and objective values
    assert [t[0] for t in _trials(resumed, "io-aic")] == list(range(budget))
    assert _trials(resumed, "io-aic") == _trials(reference, "io-aic")


def test_ray_executor_gives_the_trials_of_the_local_pool(tmp_path):
    pytest.importorskip("ray")
    train, test = _sets(tmp_path)
    docs = []
    for executor in ("local", "ray"):
        out = tmp_path / executor
        out.mkdir()
        docs.append(run_tuning(["io-ic"], train, test, _settings(budget=4), out, executor=executor, jobs=2).doc)
    assert _trials(docs[0], "io-ic") == _trials(docs[1], "io-ic")
    assert docs[0]["test"]["runs"] == docs[1]["test"]["runs"]


# ----------------------------------------------------------------------------- penalty


@dataclass(frozen=True)
class IntegralParams(Validated):
    gain: float = param(10.0, unit="m/(N s)", low=0.0, high=1e3, search=(5.0, 50.0, "log"), doc="integral gain g")


class DivergingIntegral:
    """Integral force control ``u_k = u_{k-1} + g T (f_d - f_e)``. On a spring ``k_e`` the loop is
    ``c_k = (1 - g T k_e) c_{k-1}`` (ideal position loop), stable only for ``g T k_e < 2`` (Jury). Over
    the whole search range (g >= 5 m/(N s), the default 10 included) and the 1-DOF surface's
    stiffness range [3200, 4800] N/m, ``g T k_e >= 5 * 0.004 * 3200 = 64``: every run diverges."""

    name = "diverging-integral"
    Params = IntegralParams

    def __init__(self, period_s: float, gain: float = 10.0) -> None:
        self.period_s, self.gain = period_s, gain
        self.reset()

    def reset(self) -> None:
        self.u = 0.0

    def step(self, f_e: float, f_d: float) -> float:
        self.u += self.gain * self.period_s * (f_d - f_e)
        return self.u


def test_failed_trials_get_the_penalty(tmp_path):
    train, test = _sets(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    spec = f"{__name__}:DivergingIntegral"
    res = run_tuning([spec], train, test, _settings(budget=4), out)
    s = res.doc["strategies"]["diverging-integral"]
    assert [t["number"] for t in s["trials"]] == [0, 1, 2, 3]
    assert s["trials"][0]["params"] == {"gain": 10.0}
    for t in s["trials"]:
        assert 5.0 <= t["params"]["gain"] <= 50.0
        assert t["objective"] == PENALTY and t["failed_runs"] == 2
        assert all(r["failed"] and (not r["stable"] or r["contact_lost"]) for r in t["runs"])
    assert s["best"]["number"] == 0  # all tied: the lowest number
    assert tomllib.loads(res.fragments["diverging-integral"].read_text()) == {
        "strategy": {"diverging-integral": {"gain": 10.0}}
    }
    test_runs = res.doc["test"]["runs"]["diverging-integral"]["te-stiff"]
    assert test_runs["default"]["objective"] == test_runs["tuned"]["objective"] == PENALTY
    assert "| diverging-integral | 4 | penalty | penalty | 0 | 4 |" in res.comparison.read_text()


# ----------------------------------------------------------------------------- bench --params


def test_written_files_load_in_bench(tmp_path, capsys):
    train, test = _sets(tmp_path)
    out = tmp_path / "out"
    code = main(["tune", "--strategy", "io-ic", "--train", *train, "--test", *test, "--budget", "4",
                 "--batch", "2", "--startup-trials", "2", "--jobs", "1", "--out", str(out)])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    wrote = next(ln for ln in printed.out.splitlines() if ln.startswith("wrote "))
    for name in ("optuna.log", "convergence.png", "test_paired.png", "comparison.md", "io-ic.toml"):
        assert str(out / name) in wrote, name
    assert "warning" not in printed.err  # a budget of 4 is above 2 start-up trials
    assert "averaged over the 2 training scenarios" in (out / "comparison.md").read_text()
    doc = json.loads((out / "tuning.json").read_text())
    assert doc["meta"]["strategies"]["io-ic"]["source"] == "builtin"  # where each strategy came from
    tuned = doc["strategies"]["io-ic"]["best"]["params"]
    bench_out = tmp_path / "bench"
    code = main(["bench", test[0], "--strategy", "io-ic", "--params", str(out / "io-ic.toml"), "--jobs", "1",
                 "--out", str(bench_out)])
    assert code == 0, capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[timing]\nduration_s = 1.0\n")
    for path in (bad, tmp_path / "missing.toml"):
        with pytest.raises(SystemExit) as exc:
            main(["bench", test[0], "--params", str(path), "--out", str(tmp_path / "never")])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: argument --params") and str(path) in err[0]
    assert not (tmp_path / "never").exists()
    rec = json.loads((bench_out / "results.json").read_text())
    rec = rec["runs"][0] if isinstance(rec, dict) and "runs" in rec else rec[0]
    used = rec["strategy_parameters"]
    assert {f"{g}.{k}": used[g][k] for g, k in (key.split(".") for key in tuned)} == tuned
    # the same run as the tuning's tuned run on that test scenario: the same metrics
    expected = doc["test"]["runs"]["io-ic"]["te-stiff"]["tuned"]
    for m in ("rms_error_pct", "overshoot_pct", "max_error_pct"):
        assert rec["metrics"][m] == expected[m]
    assert math.isfinite(expected["objective"])
