"""Studies: the sampler, the statistics against hand-computed cases and closed forms, Sobol indices
on the Ishigami function (analytic indices), resume after an interrupt, and the J^T f plant option."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import SAFETY_S

from fuzzy_foaic.cli import main
from fuzzy_foaic.plants import make_plant
from fuzzy_foaic.scenario import ScenarioError, load_scenario, with_override
from fuzzy_foaic.study import load_study, make_plan, run_study, write_summary
from fuzzy_foaic.study.plan import built
from fuzzy_foaic.study.sampler import run_seed, sample_values, unit_samples
from fuzzy_foaic.study.sensitivity import sobol_indices
from fuzzy_foaic.study.spec import Distribution
from fuzzy_foaic.study.stats import (
    Z95,
    aggregate,
    bootstrap_ci,
    failure_rate,
    iqm,
    performance_profile,
    probability_first,
    wilson_interval,
    win_rates,
)

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "onedof-constant.toml"


def study_file(tmp_path: Path, vary: str, study: str = 'samples = 4\nseed = 3\nsampler = "sobol"', extra: str = "",
               duration: float = 0.5, name: str = "tiny.toml") -> Path:  # fmt: skip
    path = tmp_path / name
    path.write_text(
        f'[scenario]\nextends = "{BASE}"\nname = "tiny"\n[timing]\nduration_s = {duration}\ncontact_stage_s = 0.3\n'
        f'{extra}\n[study]\n{study}\nstrategies = ["io-aic", "fuzzy-fo-aic"]\n[study.vary]\n{vary}\n'
    )
    return path


VARY = """\
"surface.location_error_m" = { uniform = [-0.004, -0.001] }
"surface.stiffness_n_per_m" = { loguniform = [2000.0, 8000.0] }
"plant.model_mass_scale" = { normal = [0.9, 0.05], bounds = [0.75, 1.0] }
"force.profile" = { choice = ["constant", "sine"] }
"""


# ----------------------------------------------------------------------------- sampler


def test_sampler_is_reproducible_in_bounds_and_follows_the_distributions(tmp_path):
    path = study_file(tmp_path, VARY, 'samples = 256\nseed = 7\nsampler = "sobol"')
    study = load_study(path)
    a, b = sample_values(study), sample_values(study)
    assert a == b  # same seed, same samples
    other = study_file(tmp_path, VARY, 'samples = 256\nseed = 8\nsampler = "sobol"', name="other.toml")
    assert sample_values(load_study(other)) != a  # another seed, other samples
    loc = np.array([v["surface.location_error_m"] for v in a])
    k = np.array([v["surface.stiffness_n_per_m"] for v in a])
    mass = np.array([v["plant.model_mass_scale"] for v in a])
    prof = [v["force.profile"] for v in a]
    assert loc.min() >= -0.004 and loc.max() <= -0.001
    assert k.min() >= 2000.0 and k.max() <= 8000.0
    assert mass.min() >= 0.75 and mass.max() <= 1.0
    n = len(a)
    # uniform: mean (a + b) / 2 and loguniform: mean of log k = (log a + log b) / 2, each within
    # 4 standard errors of a random sample (a scrambled Sobol sample does much better)
    assert abs(loc.mean() + 0.0025) < 4 * 0.003 / math.sqrt(12 * n)
    assert abs(np.log(k).mean() - 0.5 * math.log(2000 * 8000)) < 4 * math.log(4) / math.sqrt(12 * n)
    # choice: both values, equally often within 4 binomial standard errors
    assert abs(prof.count("sine") / n - 0.5) < 4 * 0.5 / math.sqrt(n)
    # normal truncated at [-3, +2] std: mean mu + sd (phi(-3) - phi(2)) / (Phi(2) - Phi(-3))
    from scipy.stats import norm

    alpha, beta = -3.0, 2.0
    mean = 0.9 + 0.05 * (norm.pdf(alpha) - norm.pdf(beta)) / (norm.cdf(beta) - norm.cdf(alpha))
    assert abs(mass.mean() - mean) < 4 * 0.05 / math.sqrt(n)


def test_latin_hypercube_puts_one_point_in_each_stratum():
    u = unit_samples(32, 3, "lhs", seed=1)
    for j in range(3):
        assert sorted(np.floor(u[:, j] * 32).astype(int)) == list(range(32))
    assert np.array_equal(u, unit_samples(32, 3, "lhs", seed=1))
    assert unit_samples(16, 2, "saltelli", 0).shape == (16 * (2 + 2), 2)


def test_distribution_inverse_cdfs():
    assert Distribution("k", "uniform", (1.0, 3.0)).value(0.25) == pytest.approx(1.5)
    assert Distribution("k", "loguniform", (10.0, 1000.0)).value(0.5) == pytest.approx(100.0)
    assert Distribution("k", "normal", (2.0, 0.5)).value(0.975) == pytest.approx(2.0 + 0.5 * Z95)
    c = Distribution("k", "choice", ("a", "b", "c"))
    assert [c.value(u) for u in (0.0, 0.34, 0.67, 0.999)] == ["a", "b", "c", "c"]


def test_every_strategy_sees_the_same_samples_and_seeds(tmp_path):
    study = load_study(study_file(tmp_path, VARY, 'samples = 8\nseed = 2\nsampler = "random"'))
    plan = make_plan(study)
    assert all(r.scenario is None for r in plan.rows())  # built where they run, from the drawn samples
    rows = built(plan.bind(plan.rows()))
    assert len(rows) == 8 * 2
    for i in range(8):
        pair = [r for r in rows if r.sample == i]
        assert [r.strategy for r in pair] == ["io-aic", "fuzzy-fo-aic"]
        assert pair[0].scenario is pair[1].scenario  # one scenario per sample and batch
        sc = pair[0].scenario
        assert sc.seed == run_seed(2, i)
        s = plan.samples[i]
        assert sc.surface.location_error_m == s.values["surface.location_error_m"]
        assert sc.force.profile == s.values["force.profile"]
        assert sc.plant.model_mass_scale == s.values["plant.model_mass_scale"]
    assert len({s.seed for s in plan.samples}) == 8  # noise differs between samples


def test_a_study_row_carries_the_params_validated_when_its_sample_was_built(tmp_path):
    """built() validates each sample's strategies once and the rows carry the Params, which their
    runs use without validating again; a batch of one strategy's rows validates that one only."""
    from fuzzy_foaic.bench.construct import strategy_kwargs
    from fuzzy_foaic.study.plan import by_strategy

    study = load_study(study_file(tmp_path, VARY, 'samples = 4\nseed = 2\nsampler = "random"'))
    plan = make_plan(study)
    rows = built(plan.bind(plan.rows()))
    for r in rows:
        assert r.params is not None and r.params == strategy_kwargs(r.spec, r.scenario)[3]
    one = [r for r in by_strategy(plan.rows()) if r.strategy == "fuzzy-fo-aic"]
    draw = plan.bind(one)[0].draw
    assert list(draw.build(("fuzzy-fo-aic",))[1]) == ["fuzzy-fo-aic"]
    assert [r.params for r in built(plan.bind(one))] == [r.params for r in rows if r.strategy == "fuzzy-fo-aic"]


@pytest.mark.parametrize(
    "vary, study, needle",
    [
        ('"surface.colour" = { uniform = [0.0, 1.0] }', None, "surface.colour"),
        ('"surface.location_error_m" = { uniform = [-0.004, 0.001] }', None, "surface.location_error_m = 0.001"),
        ('"sensor.noise_std_n" = { gaussian = [0.0, 1.0] }', None, "uniform, loguniform, normal, choice"),
        ('"force.profile" = { choice = ["constant", "zigzag"] }', None, "force.profile = 'zigzag'"),
        ('"sensor.noise_std_n" = { uniform = [0.3, 0.1] }', None, "lo < hi"),
        ('"scenario.seed" = { choice = [1, 2] }', None, "scenario.*"),
        ('"sensor.noise_std_n" = { uniform = [0.0, 0.3] }', 'samples = 100\nsampler = "sobol"', "power of 2"),
        ('"sensor.noise_std_n" = { uniform = [0.0, 0.3] }', 'samples = 8\nsampler = "halton"', "study.sampler"),
        ('"plant.model_mass_scale" = { normal = [0.5, 1.0] }', 'samples = 64\nsampler = "sobol"', "study sample"),
    ],
)
def test_bad_study_files_give_one_line_naming_the_key(tmp_path, capsys, vary, study, needle):
    path = study_file(tmp_path, vary, study or 'samples = 4\nsampler = "sobol"')
    with pytest.raises(ScenarioError, match=None) as info:
        plan = make_plan(load_study(path))
        assert plan  # the sample-time errors come from make_plan
    assert needle in str(info.value) and "\n" not in str(info.value)
    code = main(["study", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: ") and needle in err[0]


COMBINED = '"surface.location_error_m" = { uniform = [-0.03, -0.001] }\n"plant.start_offset_m" = { uniform = [0.0, 0.03] }'
"""Each key valid alone over its range at plant.max_excursion_m = 0.04; together, the tip can start beyond it."""


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_sample_whose_keys_clash_stops_the_study_when_its_batch_runs(tmp_path, capsys, jobs):
    """A sample's scenario is built (and checked) when its batch runs, not at planning: a clash between
    two keys that each pass alone is one error line naming the sample and the field, the run stops,
    and the table keeps only whole rows of the samples before it (written atomically, as after an
    interrupt)."""
    path = study_file(tmp_path, COMBINED, 'samples = 16\nseed = 0\nsampler = "random"', extra="[plant]\nmax_excursion_m = 0.04")
    study = load_study(path)
    starts = [-s["surface.location_error_m"] + s["plant.start_offset_m"] for s in sample_values(study)]
    bad = [i for i, x in enumerate(starts) if x >= 0.04]
    assert bad == [4]  # sample 0 and the keys' extremes alone are fine: planning passes
    plan = make_plan(study)
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(ScenarioError) as info:
        run_study(study, out, jobs=jobs)
    message = str(info.value)
    assert message.startswith("study sample 4: plant.max_excursion_m = 0.04: the tip starts") and "\n" not in message
    table = pq.read_table(out / "study.parquet")
    assert table.num_rows < len(plan.rows()) and all(s < 4 for s in table.column("sample").to_pylist())
    assert json.loads(table.schema.metadata[b"fuzzy_foaic.study"])["fingerprint"] == plan.fingerprint
    code = main(["study", str(path), "--out", str(tmp_path / "cli"), "--jobs", str(jobs)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: study sample 4: plant.max_excursion_m")


def test_an_unbounded_normal_is_refused_at_planning_by_its_drawn_extremes(tmp_path):
    """Each varied key's smallest and largest drawn value is checked alone before any run (the ends of
    a normal's range are not its probes): the sample that draws it is named."""
    path = study_file(tmp_path, '"plant.model_mass_scale" = { normal = [0.5, 1.0] }', 'samples = 64\nsampler = "sobol"')
    study = load_study(path)
    lowest = int(np.argmin([s["plant.model_mass_scale"] for s in sample_values(study)]))
    with pytest.raises(ScenarioError, match=rf"^study sample {lowest}: plant.model_mass_scale = -") as info:
        make_plan(study)
    assert str(info.value).endswith("is out of range: allowed (0, 10) (the smallest plant.model_mass_scale drawn, normal(0.5, 1))")
    assert not list(tmp_path.glob("**/study.parquet"))


# ----------------------------------------------------------------------------- statistics


def test_wilson_interval_is_the_score_test_inversion():
    for k, n in ((0, 10), (3, 10), (10, 10), (17, 40), (2.5, 7)):
        lo, hi = wilson_interval(k, n)
        p_hat = k / n
        # the bounds are the roots of (p_hat - p)^2 = z^2 p (1 - p) / n (Wilson 1927)
        for p in (lo, hi):
            if 0.0 < p < 1.0:
                assert (p_hat - p) ** 2 == pytest.approx(Z95**2 * p * (1 - p) / n, rel=1e-9)
        assert lo <= p_hat <= hi
    assert wilson_interval(0, 10) == pytest.approx((0.0, Z95**2 / (10 + Z95**2)))  # closed form at k = 0
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_iqm_percentiles_and_failures_by_hand():
    x = [8.0, 1.0, 7.0, 3.0, 100.0, 4.0, 6.0, 5.0]  # sorted: 1 3 4 5 6 7 8 100; drop 2 each end
    assert iqm(x) == pytest.approx((4 + 5 + 6 + 7) / 4)
    assert iqm(list(range(10))) == pytest.approx(np.mean([2, 3, 4, 5, 6, 7]))  # floor(10/4) = 2 each end
    a = aggregate([1.0, None, 2.0, 3.0, 4.0, float("nan")])
    assert a["n"] == 4 and a["median"] == 2.5
    assert a["p05"] == pytest.approx(1.0 + 0.05 * 3) and a["p95"] == pytest.approx(1.0 + 0.95 * 3)
    f = failure_rate([True, False, False, True, False])
    assert (f["failed"], f["n"], f["rate"]) == (2, 5, 0.4)
    assert f["ci"] == pytest.approx(list(wilson_interval(2, 5)))


def test_bootstrap_interval_matches_normal_theory():
    rng = np.random.default_rng(5)
    x = rng.normal(3.0, 2.0, 400)
    lo, hi = bootstrap_ci(x, statistic=lambda v, axis=-1: np.mean(v, axis=axis), seed=1)
    se = np.std(x, ddof=1) / math.sqrt(x.size)
    assert (lo + hi) / 2 == pytest.approx(x.mean(), abs=0.1 * se * 2 * Z95)
    assert hi - lo == pytest.approx(2 * Z95 * se, rel=0.1)
    assert bootstrap_ci(x, seed=1) == bootstrap_ci(x, seed=1)  # seeded
    assert bootstrap_ci([2.0, 2.0, 2.0]) == (2.0, 2.0)


def test_ranking_win_rates_and_profiles_by_hand():
    inf = math.inf
    costs = np.array(
        [
            [1.0, 2.0, 3.0],  # A first
            [2.0, 1.0, 1.0],  # B and C tie for first
            [inf, 5.0, 4.0],  # C first (A failed)
            [1.0, 1.0, 1.0],  # three-way tie
        ]
    )
    first = probability_first(costs)
    assert [f["p"] for f in first] == pytest.approx([(1 + 1 / 3) / 4, (0.5 + 1 / 3) / 4, (0.5 + 1 + 1 / 3) / 4])
    w = win_rates(costs)
    # A vs B: wins on row 0, loses rows 1 and 2, ties row 3
    assert w[0][1]["rate"] == pytest.approx(1.5 / 4) and w[1][0]["rate"] == pytest.approx(2.5 / 4)
    assert w[0][1]["ci"] == pytest.approx(list(wilson_interval(1.5, 4)))
    assert w[0][0] is None
    prof = performance_profile([1.0, 2.0, None, 4.0], [0.5, 1.0, 3.0, 10.0])
    assert prof.tolist() == [0.0, 0.25, 0.5, 0.75]  # the missing value never counts


def test_sobol_indices_of_the_ishigami_function():
    """Ishigami f = sin x1 + a sin^2 x2 + b x3^4 sin x1 on [-pi, pi]^3 (Ishigami & Homma 1990):
    V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2, V1 = (1 + b pi^4/5)^2 / 2, V2 = a^2/8,
    V13 = 8 b^2 pi^8 / 225; S1 = (V1, V2, 0) / V, ST = (V1 + V13, V2, V13) / V."""
    a, b, n = 7.0, 0.1, 1024
    keys = ("x1", "x2", "x3")
    dists = [Distribution(k, "uniform", (-math.pi, math.pi)) for k in keys]
    u = unit_samples(n, 3, "saltelli", seed=4)
    x = np.array([[d.value(v) for d, v in zip(dists, row)] for row in u])
    y = np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])
    v = a * a / 8 + b * math.pi**4 / 5 + b * b * math.pi**8 / 18 + 0.5
    v1, v2, v13 = 0.5 * (1 + b * math.pi**4 / 5) ** 2, a * a / 8, 8 * b * b * math.pi**8 / 225
    s1, st = (v1 / v, v2 / v, 0.0), ((v1 + v13) / v, v2 / v, v13 / v)
    idx = sobol_indices(keys, y.tolist(), seed=0)
    tol = 2.0 / math.sqrt(n)  # Monte Carlo error of the estimators ~ 1/sqrt(N)
    for k, e1, et in zip(keys, s1, st):
        assert idx[k]["S1"] == pytest.approx(e1, abs=tol)
        assert idx[k]["ST"] == pytest.approx(et, abs=tol)
    assert sobol_indices(keys, [1.0] * y.size) is None  # no variance: undefined
    assert sobol_indices(keys, [None, *y[1:].tolist()]) is None


def test_sobol_intervals_are_the_same_for_the_same_seed_zero_included():
    """The bootstrap intervals are seeded: seed 0 (SALib's "unseeded" for an int) repeats, and
    another seed gives other resamples (so the check can tell)."""
    keys = ("x1", "x2")
    u = unit_samples(64, 2, "saltelli", seed=1)
    y = (u[:, 0] + 0.3 * u[:, 1] ** 2).tolist()
    first, again, other = (sobol_indices(keys, y, seed=s) for s in (0, 0, 5))
    assert first == again
    assert first["x1"]["S1"] == other["x1"]["S1"]  # the estimate does not depend on the seed
    assert first["x1"]["ST_conf"] != other["x1"]["ST_conf"]


# ----------------------------------------------------------------------------- running


def _parent(proc_dir: Path) -> int | None:
    try:
        return int((proc_dir / "stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None


def _table_bytes(path: Path) -> bytes:
    return (path / "study.parquet").read_bytes()


def test_study_cli_writes_the_table_summary_and_figures(tmp_path, capsys):
    path = study_file(tmp_path, VARY)
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out), "--jobs", "2"]) == 0
    for name in ("study.parquet", "summary.md", "summary.json", "profiles.png", "rank_first.png"):
        assert (out / name).stat().st_size > 0
    printed = capsys.readouterr().out.splitlines()
    # the digest's headers are whole metric names, P(first) explained; the wrote line names the figures
    assert any(ln.strip().startswith("P(first) <metric>: the share of samples") for ln in printed)
    header = next(ln for ln in printed if ln.strip().startswith("strategy"))
    assert "P(first) overshoot_pct" in header and "P(first) settling_time_s" in header
    wrote = next(ln for ln in printed if ln.startswith("wrote "))
    assert str(out / "profiles.png") in wrote and str(out / "rank_first.png") in wrote
    table = pq.read_table(out / "study.parquet").to_pylist()
    assert len(table) == 8 and [r["strategy"] for r in table[:2]] == ["io-aic", "fuzzy-fo-aic"]
    summary = json.loads((out / "summary.json").read_text())
    for s in ("io-aic", "fuzzy-fo-aic"):
        mine = [r for r in table if r["strategy"] == s]
        assert summary["failures"][s]["failed"] == sum(r["failed"] for r in mine)
        assert summary["metrics"]["overshoot_pct"][s]["median"] == pytest.approx(
            np.median([r["overshoot_pct"] for r in mine])
        )
    # jobs = 1 gives the same table, byte for byte
    assert main(["study", str(path), "--out", str(tmp_path / "one"), "--jobs", "1"]) == 0
    assert _table_bytes(out) == _table_bytes(tmp_path / "one")
    # re-running the same study with --resume runs nothing and keeps the table
    study = load_study(path)
    plan, _ = run_study(study, out, resume=True)
    assert plan.ran == 0 and _table_bytes(out) == _table_bytes(tmp_path / "one")
    # another study in the same folder cannot be resumed
    other = load_study(path, samples=8)
    with pytest.raises(OSError, match="another study"):
        run_study(other, out, resume=True)
    capsys.readouterr()


def test_saltelli_study_gives_sobol_indices(tmp_path):
    vary = '"surface.location_error_m" = { uniform = [-0.004, -0.001] }\n"sensor.noise_std_n" = { uniform = [0.0, 0.2] }'
    study = load_study(study_file(tmp_path, vary, 'samples = 4\nseed = 0\nsampler = "saltelli"'))
    out = tmp_path / "s"
    out.mkdir()
    plan, table = run_study(study, out, jobs=2)
    assert table.num_rows == 4 * (2 + 2) * 2
    summary = write_summary(out, plan, table)
    idx = summary["sobol"]["overshoot_pct"]["io-aic"]
    assert set(idx) == {"surface.location_error_m", "sensor.noise_std_n"}
    # intervals over the independent A and B rows only (2 N of the N (D + 2))
    assert summary["independent_samples"] == 8 and summary["failures"]["io-aic"]["n"] == 8
    u = np.array([[s.values[k] for k in study.keys] for s in plan.samples])
    block = u[: 2 + 2]
    assert not np.any(block[0] == block[-1])  # A and B differ in every key
    assert [int(np.sum(r == block[0])) for r in block[1:-1]] == [1, 1]  # each A_B^(i) keeps D - 1 of A's
    assert (out / "sobol.png").is_file()


@pytest.mark.parametrize("jobs", [pytest.param(1, marks=pytest.mark.slow), 2])  # the pool's case in the default run
def test_resume_after_sigint_gives_the_uninterrupted_table(tmp_path, jobs):
    vary = '"surface.location_error_m" = { uniform = [-0.004, -0.001] }\n"sensor.noise_std_n" = { uniform = [0.0, 0.2] }'
    path = study_file(tmp_path, vary, 'samples = 16\nseed = 1\nsampler = "sobol"', duration=2.0)
    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "fuzzy_foaic", "study", str(path), "--out", str(out), "--jobs", str(jobs)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    table = out / "study.parquet"
    rows = 0
    deadline = time.monotonic() + SAFETY_S
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            rows = pq.read_metadata(table).num_rows if table.is_file() else 0
        except OSError:
            rows = 0
        if rows >= 1:
            break
        time.sleep(0.01)
    workers = [int(p.name) for p in Path("/proc").glob("[0-9]*") if _parent(p) == proc.pid]
    assert len(workers) == (jobs if jobs > 1 else 0)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=SAFETY_S)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    kept = pq.read_table(table).num_rows
    assert 1 <= kept < 32
    last = err.strip().splitlines()[-1]
    assert last.startswith("interrupted (SIGINT): ") and f"keeps the {kept} of 32 runs" in last and "--resume" in last
    deadline = time.monotonic() + SAFETY_S
    while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.05)
    assert not [w for w in workers if Path(f"/proc/{w}").exists()]  # no worker left behind
    study = load_study(path)
    plan, _ = run_study(study, out, resume=True)
    assert plan.ran == 32 - kept
    ref = tmp_path / "reference"
    ref.mkdir()
    run_study(study, ref, jobs=1)
    assert _table_bytes(out) == _table_bytes(ref)


# ----------------------------------------------------------------------------- plant option


@pytest.mark.parametrize("name", ["onedof-constant", "puma560-constant"])
def test_force_feedforward_adds_jacobian_transpose_of_the_sensed_force(name):
    """At rest in contact (the tip 2.5 mm into the surface), the commanded torque with
    ``plant.force_feedforward`` exceeds the one without by ``J^T n f_s``: on the 1-DOF ``J = 1``
    (the joint is the tip's x), on the PUMA ``J`` from MuJoCo's own ``mj_jacSite``."""
    base = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    plants = [make_plant(with_override(base, "plant.force_feedforward", on)) for on in (False, True)]
    torques, forces = [], []
    for p in plants:
        q = p.initial_qpos(0.0025)
        p.data.qpos[:] = q
        p.data.qvel[:] = 0.0
        mujoco.mj_forward(p.model, p.data)
        forces.append(p.observed_force())
        p.command(0.0025)
        torques.append(p.joint_torque.copy())
    assert forces[0] == forces[1] and forces[0] > 1.0  # pressing
    jacp = np.zeros((3, plants[1].model.nv))
    mujoco.mj_jacSite(plants[1].model, plants[1].data, jacp, None, plants[1].model.site("tool_tip").id)
    expected = jacp.T @ (plants[1].normal * forces[1])
    if name.startswith("onedof"):
        assert expected == pytest.approx([forces[1]], rel=1e-12)
    scale = max(1.0, float(np.max(np.abs(torques[0]))))
    assert torques[1] - torques[0] == pytest.approx(expected, abs=1e-9 * scale)


def test_force_feedforward_off_by_default_and_validated():
    sc = load_scenario(BASE)
    assert sc.plant.force_feedforward is False
    with pytest.raises(ScenarioError, match="plant.force_feedforward"):
        with_override(sc, "plant.force_feedforward", 1)


# ----------------------------------------------------------------------------- the report's claims


def test_claims_under_uncertainty_rules_by_hand():
    from fuzzy_foaic.report.comparative_claims import CLAIMS, HEADLINE, outcomes, sample_costs

    names = ["io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic"]
    # sample 0: the paper's picture; sample 1: fuzzy-fo-aic failed (no value: ranks last)
    ov0 = {"io-ic": 14.0, "io-aic": 90.0, "fuzzy-io-aic": 55.0, "fo-ic": 0.0, "fo-aic": 40.0, "fuzzy-fo-aic": 2.0}
    rms0 = {"io-ic": 9.0, "io-aic": 3.0, "fuzzy-io-aic": 2.0, "fo-ic": 8.0, "fo-aic": 4.0, "fuzzy-fo-aic": 1.0}
    rows = [{"sample": 0, "strategy": s, "overshoot_pct": ov0[s], "rms_error_pct": rms0[s]} for s in names]
    rows += [{"sample": 1, "strategy": s, "overshoot_pct": ov0[s] if s != "fuzzy-fo-aic" else None,
              "rms_error_pct": rms0[s]} for s in names]  # fmt: skip
    costs = sample_costs(rows, names, ("overshoot_pct", "rms_error_pct"))
    assert costs[1]["overshoot_pct"]["fuzzy-fo-aic"] == math.inf
    got = {c.text: outcomes(c, costs).tolist() for c in (*CLAIMS, HEADLINE)}
    assert got["IO-AIC shows the strongest force overshoot at contact"] == [1.0, 0.0]  # the failed run is worse
    assert got["FO-IC and Fuzzy-FO-AIC suppress the overshoot best"] == [1.0, 0.0]
    assert got["IO-IC and FO-IC track worst"] == [1.0, 1.0]
    assert got["the adaptive strategies track best"] == [1.0, 1.0]
    assert got["FO tools suppress vibration better than IO (each FO law against its IO twin)"] == [1.0, 0.0]
    assert got["Fuzzy-FO-AIC has the best overshoot suppression of the adaptive laws"] == [1.0, 0.0]
    assert got[HEADLINE.text] == [0.0, 0.0]  # fo-ic's 0 % beats fuzzy-fo-aic's 2 %
    # a tie for the smallest counts for the claim (as P(first) shares it)
    tie = [{"sample": 0, "strategy": s, "overshoot_pct": 0.0 if s in ("fo-ic", "fuzzy-fo-aic") else 50.0,
            "rms_error_pct": 1.0} for s in names]  # fmt: skip
    assert outcomes(HEADLINE, sample_costs(tie, names, ("overshoot_pct", "rms_error_pct"))).tolist() == [1.0]


def test_cli_usage_errors_are_one_line(tmp_path, capsys):
    path = study_file(tmp_path, VARY)
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    cases = [
        (["--address", "auto"], "--address: only with --executor ray"),
        (["--out", str(blocker / "sub")], "--out"),
        (["--strategy", "no-such-law"], "no-such-law"),
        (["--set", "plant.kp=-1"], "plant.kp"),
    ]
    for extra, needle in cases:
        code = main(["study", str(path), *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith("error: ") and needle in err[0], (extra, err)
    assert main(["study", str(tmp_path / "missing.toml")]) == 2
    assert "study file not found" in capsys.readouterr().err


def test_morris_effects_of_a_linear_function_are_its_slopes():
    """y = 3 x0 - 2 x1 (+ 0 x2) on the unit cube: every elementary effect of x_i is its slope,
    so mu* = |slope| and sigma = 0 exactly (up to rounding)."""
    from fuzzy_foaic.study.sensitivity import morris_indices

    u = unit_samples(20, 3, "morris", seed=2)
    assert u.shape == (20 * 4, 3)
    y = 3.0 * u[:, 0] - 2.0 * u[:, 1]
    idx = morris_indices(("x0", "x1", "x2"), u, y.tolist(), seed=0)
    assert [idx[k]["mu_star"] for k in ("x0", "x1", "x2")] == pytest.approx([3.0, 2.0, 0.0], abs=1e-9)
    assert [idx[k]["sigma"] for k in ("x0", "x1", "x2")] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def test_puma_claims_rules_by_hand():
    from fuzzy_foaic.report.comparative_claims import PUMA_CLAIMS, PUMA_HEADLINE, outcomes, sample_costs

    names = ["io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic"]
    ov = [{"io-ic": 10.0, "io-aic": 34.0, "fuzzy-io-aic": 20.0, "fo-ic": 6.0, "fo-aic": 30.0, "fuzzy-fo-aic": 4.0},
          {"io-ic": 10.0, "io-aic": 19.0, "fuzzy-io-aic": 20.0, "fo-ic": 1.0, "fo-aic": 30.0, "fuzzy-fo-aic": 4.0}]  # fmt: skip
    rms = [{"io-ic": 10.5, "io-aic": 7.0, "fuzzy-io-aic": 7.2, "fo-ic": 9.0, "fo-aic": 6.0, "fuzzy-fo-aic": 6.9},
           {"io-ic": 10.5, "io-aic": 7.0, "fuzzy-io-aic": 11.0, "fo-ic": 9.0, "fo-aic": 6.0, "fuzzy-fo-aic": 6.9}]  # fmt: skip
    rows = [{"sample": i, "strategy": s, "overshoot_pct": ov[i][s], "rms_error_pct": rms[i][s]} for i in (0, 1) for s in names]
    costs = sample_costs(rows, names, ("overshoot_pct", "rms_error_pct"))
    got = [outcomes(c, costs).tolist() for c in (*PUMA_CLAIMS, PUMA_HEADLINE)]
    assert got == [[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]  # io-aic 19 % is not "strongly"; fo-ic's 1 % wins


def test_a_study_file_is_read_with_the_scenario_loaders_bounds(tmp_path):
    """Study files go through the same bounded reader as scenarios (encoding, size, extends cycles)."""
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'[scenario]\ndescription = "caf\xe9"\n[study]\nsamples = 4\n')
    with pytest.raises(ScenarioError, match=r"latin1\.toml: not UTF-8 text"):
        load_study(bad)
    loop = tmp_path / "loop.toml"
    loop.write_text('[scenario]\nextends = "loop.toml"\n[study]\nsamples = 4\n')
    with pytest.raises(ScenarioError, match=r"loop\.toml: scenario\.extends = .* makes a cycle"):
        load_study(loop)


def test_a_failed_run_ranks_last_whatever_its_partial_metrics():
    """A run stopped early measured only what it reached: a plug-in that failed before touching
    the surface has an overshoot of 0 %, which must not make it the best at suppressing overshoot."""
    from fuzzy_foaic.report.comparative_claims import sample_costs
    from fuzzy_foaic.study.stats import as_costs, probability_first, ranked_value

    rows = [
        {"sample": 0, "strategy": "a", "overshoot_pct": 0.0, "failed": True},  # stopped before contact
        {"sample": 0, "strategy": "b", "overshoot_pct": 25.0, "failed": False},
    ]
    assert sample_costs(rows, ["a", "b"], ("overshoot_pct",))[0]["overshoot_pct"] == {"a": math.inf, "b": 25.0}
    first = probability_first(as_costs([[ranked_value(r, "overshoot_pct") for r in rows]]))
    assert [f["p"] for f in first] == [0.0, 1.0]


def test_a_study_extends_a_shipped_study_and_overrides_what_it_names(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        '[scenario]\nextends = "puma560-paper-choices"\nname = "my-choices"\n'
        '[study]\nsampler = "sobol"\nsamples = 4\n'
        '[study.vary]\n"plant.kp" = { uniform = [500.0, 1500.0] }\n'
    )
    shipped = load_study(ROOT / "scenarios" / "studies" / "puma560-paper-choices.toml")
    mine = load_study(path)
    assert (mine.params.sampler, mine.params.samples, mine.params.seed) == ("sobol", 4, shipped.params.seed)
    assert mine.name == "my-choices" and mine.keys == shipped.keys  # every varied key inherited, in its place
    for d, e in zip(mine.vary, shipped.vary):
        if d.key == "plant.kp":  # replaced whole: the parent's loguniform is not merged into it
            assert (d.kind, d.args, d.bounds) == ("uniform", (500.0, 1500.0), None) and e.kind == "loguniform"
        else:
            assert d == e
    assert mine.scenario.plant == shipped.scenario.plant and mine.scenario.surface == shipped.scenario.surface


def test_study_takes_sampler_and_seed_on_the_command_line(tmp_path, capsys):
    path = study_file(tmp_path, VARY)
    study = load_study(path, sampler="random", seed=7, samples=3)
    assert (study.params.sampler, study.params.seed, study.params.samples) == ("random", 7, 3)
    assert make_plan(study).fingerprint != make_plan(load_study(path, sampler="random", seed=8, samples=3)).fingerprint
    cases = [
        (["--sampler", "sobl"], "error: --sampler = 'sobl' is not allowed: choose one of 'sobol', 'lhs'"),
        (["--sampler", "sobol", "--samples", "6"], "error: --samples = 6 is not allowed with sampler = 'sobol'"),
    ]
    for extra, start in cases:
        assert main(["study", str(path), *extra, "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(start), (extra, err)
    with pytest.raises(SystemExit) as exc:  # a usage error of the parser
        main(["study", str(path), "--seed", "-1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1
    assert err[0].startswith("error: argument --seed: '-1' is out of range: allowed whole numbers in [0, 4294967295]")
