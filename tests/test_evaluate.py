"""``fuzzy-foaic evaluate`` and ``leaderboard``: the example plug-in through the smoke protocol next
to the six built-ins, its numbers those of ``tune`` and ``study`` for the same inputs, the same
scorecard on 1 or 2 processes (and on Ray), the protocol hash (files and code) guarding every
reuse and merge, and the HTML scorecard (valid everywhere; rendered in a headless browser where
one is installed)."""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
from conftest import SAFETY_S

from fuzzy_foaic.bench import results
from fuzzy_foaic.evaluate.protocol import code_digest, identity, load_protocol, protocol_path
from fuzzy_foaic.scenario import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "pi_force_control"
SMOKE = ROOT / "scenarios" / "protocols" / "smoke"
METRICS = ("rms_error_pct", "overshoot_pct", "settling_time_s", "max_error_pct")
BUILTINS = ("io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic")
FAST = ("--engine", "run")  # a few short 1-DOF runs: the per-run engine is faster (the same numbers)


def _cli(*args, timeout=SAFETY_S):
    return subprocess.run([sys.executable, "-m", "fuzzy_foaic", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """``evaluate examples/pi_force_control --builtins --protocol smoke`` on 2 processes (the plug-in
    by its project folder, as from a clean clone): the folder and its scorecard."""
    out = tmp_path_factory.mktemp("smoke") / "eval"
    proc = _cli("evaluate", EXAMPLE, "--builtins", "--protocol", "smoke", "--jobs", "2", "--out", out, *FAST)
    assert proc.returncode == 0, proc.stderr
    (out.parent / "stderr.txt").write_text(proc.stderr)  # not a terminal: the progress lines, no bars
    return out, json.loads((out / "scorecard.json").read_text())


def _main(capsys, *args) -> tuple[int, str]:
    """The CLI in this process (no start-up cost): its exit status and standard error."""
    from fuzzy_foaic.cli import main

    status = main([str(a) for a in args])
    return status, capsys.readouterr().err


def _before_timings(path: Path) -> str:
    text = path.read_text()
    cut = text.index('\n  "timings":')
    return text[:cut]


def test_smoke_scorecard_holds_every_strategy_and_the_protocol_identity(smoke):
    out, card = smoke
    assert list(card["strategies"]) == ["pi", *BUILTINS]
    assert card["evaluated"] == ["pi"]
    ident = card["protocol"]
    assert (ident["name"], ident["version"]) == ("smoke", "1")
    assert set(ident["files"]) == {"smoke.toml", "smoke/train-constant.toml", "smoke/test.toml",
                                   "../onedof-constant.toml", "../onedof-sine.toml"}
    assert len(ident["code"]["sha256"]) == 64 and len(ident["hash"]) == 64
    for name in card["strategies"]:  # every result carries the identity
        result = json.loads((out / "strategies" / f"{name}.json").read_text())
        assert result["protocol"] == ident
    for f in ("scorecard.md", "scorecard.html", "figures/iqm.png", "figures/profiles.png"):
        assert (out / f).is_file(), f
    md = (out / "scorecard.md").read_text()
    for m in METRICS:
        assert card["sentences"]["pi"][m] in md
        agg, text = card["strategies"]["pi"]["metrics"][m], card["sentences"]["pi"][m]
        if agg["n"] >= 2:
            lo, hi = agg["iqm_ci"]
            assert f"interquartile mean of {agg['iqm']:.3g} (95 % interval {lo:.3g} to {hi:.3g}" in text
        if card["ranking"][m]:
            assert "95 % interval" in text  # against the best built-in, at least
        else:  # no strategy has a value: no rank, no comparison, and it says so
            assert "no values" in text and "rank 1" not in text
    assert card["strategies"]["pi"]["metrics"]["rms_error_pct"]["n"] == 4  # tracking is always measured
    pi = card["strategies"]["pi"]
    assert set(pi["tuned"]["params"]) == {"kp", "ki"} and pi["tuned"]["trials"] == 4
    assert set(pi["better_than"]) == set(BUILTINS)


def test_better_than_is_the_paired_fraction_of_samples(smoke):
    """Independent count: over the common samples, pi lower (a failed run the worst, ties half)."""
    out, card = smoke
    pi = {r["sample"]: r for r in json.loads((out / "strategies" / "pi.json").read_text())["test"]["records"]}
    for b in BUILTINS:
        other = {r["sample"]: r for r in json.loads((out / "strategies" / f"{b}.json").read_text())["test"]["records"]}
        for m in METRICS:
            score = 0.0
            for i in pi:
                x = None if pi[i]["failed"] else pi[i][m]
                y = None if other[i]["failed"] else other[i][m]
                x, y = (float("inf") if v is None else v for v in (x, y))
                score += 1.0 if x < y else 0.5 if x == y else 0.0
            got = card["strategies"]["pi"]["better_than"][b][m]
            assert got["pairs"] == len(pi) == 4
            assert got["rate"] == pytest.approx(score / len(pi), abs=1e-12)
            assert got["ci"][0] <= got["rate"] <= got["ci"][1]


@pytest.fixture
def in_process(monkeypatch):
    """The plug-in importable in this process (the CLI runs here, on one process)."""
    monkeypatch.syspath_prepend(str(EXAMPLE))
    monkeypatch.setenv("PYTHONPATH", str(EXAMPLE))
    return "pi_force_control:PIForceControl"


def test_numbers_equal_what_tune_and_study_give(smoke, in_process, tmp_path, capsys):
    _, card = smoke
    train, study = SMOKE / "train-constant.toml", SMOKE / "test.toml"
    status, err = _main(capsys, "tune", "--strategy", in_process, "--strategy", "io-ic", "--train", train, "--test", study,
                        "--budget", 4, "--seed", 0, "--batch", 4, "--startup-trials", 4, "--jobs", 1,
                        "--out", tmp_path / "tune", *FAST)
    assert status == 0, err
    doc = json.loads((tmp_path / "tune" / "tuning.json").read_text())
    for name in ("pi", "io-ic"):
        best = doc["strategies"][name]["best"]
        assert card["strategies"][name]["tuned"]["params"] == best["params"]
        assert card["strategies"][name]["tuned"]["objective"] == best["objective"]
    sets = [x for k, v in card["strategies"]["pi"]["tuned"]["params"].items() for x in ("--set", f"strategy.pi.{k}={v!r}")]
    status, err = _main(capsys, "study", study, "--strategy", in_process, *sets, "--jobs", 1, "--out", tmp_path / "study",
                        *FAST)
    assert status == 0, err
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    for m in METRICS:
        assert card["strategies"]["pi"]["metrics"][m] == summary["metrics"][m]["pi"]
    assert card["strategies"]["pi"]["failures"] == summary["failures"]["pi"]


def test_same_protocol_and_seed_give_the_same_scorecard_on_one_process(smoke, in_process, tmp_path, capsys):
    """The plug-in again on one process (this one), the built-ins taken from the first folder: the
    same bytes (timings apart); then --resume keeps every result and writes them again."""
    out, _ = smoke
    again = tmp_path / "again"
    status, err = _main(capsys, "evaluate", EXAMPLE, "--protocol", "smoke", "--baseline", out, "--jobs", 1,
                        "--out", again, *FAST)
    assert status == 0, err
    assert _before_timings(again / "scorecard.json") == _before_timings(out / "scorecard.json")
    status, err = _main(capsys, "evaluate", EXAMPLE, "--protocol", "smoke", "--baseline", out, "--resume",
                        "--out", again)
    assert status == 0, err
    assert _before_timings(again / "scorecard.json") == _before_timings(out / "scorecard.json")


@pytest.mark.slow
def test_every_strategy_gives_the_same_scorecard_on_one_process(smoke, in_process, tmp_path, capsys):
    """The full-size variant: the built-ins computed again too, on one process."""
    out, _ = smoke
    status, err = _main(capsys, "evaluate", EXAMPLE, "--builtins", "--protocol", "smoke", "--jobs", 1,
                        "--out", tmp_path / "all", *FAST)
    assert status == 0, err
    assert _before_timings(tmp_path / "all" / "scorecard.json") == _before_timings(out / "scorecard.json")


def test_the_same_scorecard_on_ray(smoke, tmp_path):
    pytest.importorskip("ray")
    out, _ = smoke
    proc = _cli("evaluate", EXAMPLE, "--protocol", "smoke", "--baseline", out, "--executor", "ray", "--jobs", 2,
                "--out", tmp_path / "ray", *FAST)
    assert proc.returncode == 0, proc.stderr
    assert _before_timings(tmp_path / "ray" / "scorecard.json") == _before_timings(out / "scorecard.json")


def _copy_protocol(tmp_path: Path) -> Path:
    """The smoke protocol and the scenarios it extends, copied with the same layout."""
    root = tmp_path / "scenarios"
    shutil.copytree(ROOT / "scenarios" / "protocols", root / "protocols")
    for f in ("onedof-constant.toml", "onedof-sine.toml"):
        shutil.copy(ROOT / "scenarios" / f, root / f)
    return root / "protocols" / "smoke.toml"


def test_a_changed_protocol_file_or_code_changes_the_hash(tmp_path, monkeypatch):
    shipped = identity(load_protocol(protocol_path("smoke")))
    copy = _copy_protocol(tmp_path)
    assert identity(load_protocol(copy)) == shipped  # the same bytes: the same identity, wherever they are
    study = copy.parent / "smoke" / "test.toml"
    study.write_text(study.read_text().replace("samples = 4", "samples = 8"))
    changed = identity(load_protocol(copy))
    assert changed["hash"] != shipped["hash"] and changed["files"]["smoke/test.toml"] != shipped["files"]["smoke/test.toml"]
    base = copy.parent.parent / "onedof-constant.toml"  # a file read through an extends chain
    base.write_text(base.read_text() + "\n# a comment\n")
    assert identity(load_protocol(copy))["hash"] != changed["hash"]
    package = tmp_path / "pkg" / "fuzzy_foaic"  # a copy of the installed package (models and scenarios too)
    shutil.copytree(ROOT / "fuzzy_foaic", package, ignore=shutil.ignore_patterns("__pycache__"))
    protocol = load_protocol(protocol_path("smoke"))
    here = code_digest()
    with monkeypatch.context() as m:
        m.setattr(results.resources, "files", lambda name: package)
        assert code_digest() == here
        (package / "bench" / "metrics.py").write_text((package / "bench" / "metrics.py").read_text() + "# changed\n")
        other = code_digest()
    assert other["sha256"] != here["sha256"]
    assert identity(protocol, code=other)["hash"] != shipped["hash"]


def test_a_protocol_s_files_extend_shipped_scenarios_by_name(tmp_path, capsys):
    copy = tmp_path / "protocols" / "smoke.toml"  # the smoke protocol, its files extending by name
    shutil.copytree(ROOT / "scenarios" / "protocols", copy.parent)
    for name, parent in (("train-constant.toml", "onedof-constant"), ("test.toml", "onedof-sine")):
        f = copy.parent / "smoke" / name
        f.write_text(f.read_text().replace(f'extends = "../../{parent}.toml"', f'extends = "{parent}"'))
        assert f'extends = "{parent}"' in f.read_text()
    shipped = identity(load_protocol(protocol_path("smoke")))
    ident = identity(load_protocol(copy))
    for f in ("onedof-constant.toml", "onedof-sine.toml"):  # read through the chains as the scenario reader reads them
        assert ident["files"][f"shipped:{f}"] == shipped["files"][f"../{f}"]  # named wherever the package is
    assert len(ident["files"]) == len(shipped["files"])
    # evaluate reads the protocol and its identity, then refuses (no built-in results in --out) in one line
    status, err = _main(capsys, "evaluate", EXAMPLE, "--protocol", copy, "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1 and "--builtins --protocol" in err, err


def _forge(src: Path, dst: Path, field: str = "hash") -> None:
    """A copy of an evaluate folder whose results claim another protocol hash."""
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.parquet", "*.log", "*.png"))
    for p in [dst / "scorecard.json", *(dst / "strategies").glob("*.json")]:
        doc = json.loads(p.read_text())
        doc["protocol"][field] = "0" * 64
        p.write_text(json.dumps(doc))


def test_builtin_results_of_another_protocol_are_refused(smoke, in_process, tmp_path, capsys):
    out, _ = smoke
    pi = EXAMPLE
    _forge(out, tmp_path / "old")
    status, err = _main(capsys, "evaluate", pi, "--protocol", "smoke", "--baseline", tmp_path / "old",
                        "--out", tmp_path / "o")
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("error: --baseline")
    assert "was made with protocol smoke v1 (hash 000000000000)" in err
    status, err = _main(capsys, "evaluate", pi, "--protocol", "smoke", "--out", tmp_path / "empty")
    assert status == 2 and err.count("\n") == 1
    assert "fuzzy-foaic evaluate --builtins --protocol smoke" in err
    assert not (tmp_path / "empty" / "scorecard.json").exists()
    _forge(out, tmp_path / "folder")  # a folder of another protocol is not written into
    (tmp_path / "folder" / "protocol.json").write_text(json.dumps({**json.loads((out / "protocol.json").read_text()),
                                                                   "hash": "1" * 64}))
    status, err = _main(capsys, "evaluate", pi, "--protocol", "smoke", "--out", tmp_path / "folder")
    assert status == 2 and err.count("\n") == 1 and "holds results of protocol smoke v1 (hash 111111111111)" in err


def test_leaderboard_merges_one_protocol_and_refuses_two(smoke, tmp_path, capsys):
    out, card = smoke
    status, err = _main(capsys, "leaderboard", out, out / "scorecard.json", "--out", tmp_path / "board")
    assert status == 0, err
    board = json.loads((tmp_path / "board" / "leaderboard.json").read_text())
    assert sorted(board["order"]) == sorted(card["strategies"])
    def key(n):  # fewer failures first, then the lower IQM of rank_by (a missing one last)
        s = board["strategies"][n]
        v = s["metrics"]["rms_error_pct"]["iqm"]
        return (s["failures"]["failed"], float("inf") if v is None else v)

    keys = [key(n) for n in board["order"]]
    assert keys == sorted(keys)
    assert "| 1 |" in (tmp_path / "board" / "leaderboard.md").read_text()
    _check_html((tmp_path / "board" / "leaderboard.html").read_text(), tables=1, images=0)
    _forge(out, tmp_path / "other")
    status, err = _main(capsys, "leaderboard", out, tmp_path / "other", "--out", tmp_path / "board2")
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("error: leaderboard:")
    assert "same protocol hash" in err
    assert not (tmp_path / "board2").exists()


class _Checker(HTMLParser):
    VOID = {"meta", "img", "br", "hr", "link", "input"}

    def __init__(self):
        super().__init__()
        self.stack, self.tags, self.srcs, self.errors, self.doctype = [], [], [], [], False

    def handle_decl(self, decl):
        self.doctype = decl.lower() == "doctype html"

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href"):
                self.srcs.append(v or "")
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()


def _check_html(text: str, tables: int, images: int) -> None:
    c = _Checker()
    c.feed(text)
    c.close()
    assert c.doctype and not c.errors and not c.stack, (c.errors, c.stack)
    assert c.tags.count("table") >= tables and c.tags.count("img") == images
    assert not {"script", "link", "iframe", "object"} & set(c.tags)
    for src in c.srcs:  # no network: every resource is inline
        assert src.startswith("data:image/png;base64,"), src[:40]
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "http://" not in text and "https://" not in text


def test_scorecard_html_is_valid_and_self_contained(smoke):
    out, card = smoke
    text = (out / "scorecard.html").read_text()
    _check_html(text, tables=3, images=2)
    assert card["protocol"]["hash"] in text and "Tuned parameters" in text


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.skipif(_browser() is None, reason="no headless browser installed (chromium; .ci/run installs it)")
def test_scorecard_renders_in_a_headless_browser(smoke, tmp_path):
    out, _ = smoke
    artifacts = Path(os.environ.get("FUZZY_FOAIC_TEST_ARTIFACTS", ROOT / "test-artifacts"))
    artifacts.mkdir(parents=True, exist_ok=True)
    shot = artifacts / "scorecard.png"
    url = (out / "scorecard.html").resolve().as_uri()
    flags = ["--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp_path / 'profile'}",
             "--enable-logging=stderr", "--v=0"]
    dom = subprocess.run([_browser(), *flags, "--dump-dom", url], capture_output=True, text=True, timeout=SAFETY_S)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert dom.stdout.count("<table") >= 3 and dom.stdout.count("<img") == 2
    console = [line for line in dom.stderr.splitlines() if "CONSOLE" in line]
    assert not console, console
    pic = subprocess.run([_browser(), *flags, f"--screenshot={shot}", "--window-size=1280,2400", url],
                         capture_output=True, text=True, timeout=SAFETY_S)
    assert pic.returncode == 0 and shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "edit, words",
    [
        (("budget = 4", "budget = 0"), "tuning.budget = 0 is out of range: allowed whole numbers in [1, 10000]"),
        (("budget = 4", "budjet = 4"), "tuning.budjet: unknown key"),
        (('version = "1"', "version = 1"), "protocol.version = 1"),
        (('rank_by = "rms_error_pct"', 'rank_by = "wall_time_s"'), "score.rank_by = 'wall_time_s'"),
        (('study = "smoke/test.toml"', 'study = "smoke/train-constant.toml"'), "test.study: also in tuning.train"),
        (('study = "smoke/test.toml"', 'study = "smoke/nothing.toml"'), "test.study = 'smoke/nothing.toml': no such file"),
        (('objective = "rms_error_pct + 0.5 * overshoot_pct"', 'objective = "speed"'), "tuning.objective:"),
    ],
)
def test_protocol_files_are_validated_with_one_line_errors(tmp_path, edit, words):
    copy = _copy_protocol(tmp_path)
    text = copy.read_text()
    assert edit[0] in text
    copy.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(ScenarioError) as err:
        load_protocol(copy)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_cli_refuses_bad_input_before_running(tmp_path, capsys):
    status, err = _main(capsys, "evaluate", "io-aic", "--protocol", "smoke", "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1
    assert "a built-in" in err  # a built-in is not evaluated: it comes with --builtins
    status, err = _main(capsys, "evaluate", "--protocol", "nosuch", "--builtins", "--out", tmp_path / "o")
    assert status == 2
    assert err == "error: --protocol nosuch: no such protocol file or shipped protocol (shipped: smoke, smoke-v2, v1, v2)\n"
    status, err = _main(capsys, "evaluate", "--out", tmp_path / "o")
    assert status == 2 and "give a STRATEGY to evaluate, or --builtins" in err
    project = tmp_path / "project"  # a plug-in folder must name its one strategy
    project.mkdir()
    (project / "pyproject.toml").write_text('[project]\nname = "x"\n')
    status, err = _main(capsys, "evaluate", project, "--protocol", "smoke", "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1 and "exactly one entry point" in err and "(found 0)" in err
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- scorecards that cannot mislead


def test_scorecard_and_results_record_where_each_controller_comes_from(smoke):
    """``strategy_source`` as ``bench`` records it: the built-ins by this package's version, the
    plug-in by its distribution or by its module file and that file's sha256."""
    import hashlib

    import fuzzy_foaic

    out, card = smoke
    for b in BUILTINS:
        want = {"source": "builtin", "distribution": "fuzzy_foaic", "version": fuzzy_foaic.__version__}
        assert card["strategies"][b]["strategy_source"] == want
        assert json.loads((out / "strategies" / f"{b}.json").read_text())["strategy_source"] == want
    pi = card["strategies"]["pi"]["strategy_source"]
    assert pi == json.loads((out / "strategies" / "pi.json").read_text())["strategy_source"]
    if "sha256" in pi:  # a module of one's own: its file and content
        module = EXAMPLE / "pi_force_control" / "__init__.py"
        assert Path(pi["file"]).resolve() == module.resolve()
        assert pi["sha256"] == hashlib.sha256(module.read_bytes()).hexdigest()
    else:  # the example installed: its distribution
        assert pi["distribution"] == "pi-force-control"


def test_leaderboard_refuses_two_controllers_under_one_name(smoke, tmp_path, capsys):
    out, card = smoke
    other = json.loads((out / "scorecard.json").read_text())
    other["strategies"]["pi"]["strategy_source"] = {"source": "module:attr", "spec": "x:PI", "module": "x",
                                                    "file": "/elsewhere/x.py", "sha256": "ab" * 32}
    (tmp_path / "other.json").write_text(json.dumps(other))
    for order in ((out, tmp_path / "other.json"), (tmp_path / "other.json", out)):
        status, err = _main(capsys, "leaderboard", *order, "--out", tmp_path / "board")
        assert status == 2 and err.count("\n") == 1, err
        assert "'pi' names two different controllers" in err and "/elsewhere/x.py (sha256 abababababab)" in err
        src = card["strategies"]["pi"]["strategy_source"]
        assert (src.get("distribution") or src["file"]) in err
    assert not (tmp_path / "board").exists()


def _result(name: str, values: dict[str, list], failed: list[bool], builtin: bool) -> dict:
    """A strategy's result as ``evaluate`` writes it, from per-sample values (``None``: no value)."""
    from fuzzy_foaic.study.stats import aggregate, failure_rate

    n = len(failed)
    records = [{"sample": i, **{m: v[i] for m, v in values.items()}, "failed": failed[i],
                "stable": not failed[i], "stop_reason": "completed"} for i in range(n)]
    return {"spec": name, "builtin": builtin, "strategy_source": {"source": "builtin"},
            "tuning": {"best": {"params": {}, "number": 0, "objective": 1.0}, "defaults": {},
                       "default_objective": 1.0, "trials": 1},
            "test": {"sampler": "sobol", "samples": n, "varied": ["a"], "records": records,
                     "failures": failure_rate(failed),
                     "metrics": {m: aggregate([x for x in v if x is not None]) for m, v in values.items()}}}


def _synthetic(order):
    """Four strategies on 4 samples: ``dead`` fails every run (with overshoot 0, as a controller
    that never touches the surface reads), nobody has a settling time, ``a`` and ``io-ic`` tie."""
    none = [None] * 4
    spec = {
        "a": ({"rms_error_pct": [2.0, 3.0, 4.0, 5.0], "overshoot_pct": [5.0, 6.0, 7.0, 8.0],
               "settling_time_s": none}, [False] * 4, False),
        "dead": ({"rms_error_pct": [100.0] * 4, "overshoot_pct": [0.0] * 4, "settling_time_s": none}, [True] * 4,
                 False),
        "io-ic": ({"rms_error_pct": [2.0, 3.0, 4.0, 5.0], "overshoot_pct": [1.0, 2.0, 3.0, 4.0],
                   "settling_time_s": none}, [False] * 4, True),
        "fo-ic": ({"rms_error_pct": [9.0, 9.5, 10.0, 11.0], "overshoot_pct": [2.0, 3.0, 4.0, 5.0],
                   "settling_time_s": none}, [False, False, False, True], True),
    }
    return {n: _result(n, *spec[n]) for n in order}


SETTINGS = {"score": {"metrics": ["rms_error_pct", "overshoot_pct", "settling_time_s"], "rank_by": "rms_error_pct"},
            "tuning": {"budget": 1, "objective": "rms_error_pct"}}


def _card(order):
    from fuzzy_foaic.evaluate.scorecard import build

    ident = {"name": "t", "version": "1", "hash": "0" * 64, "code": {"sha256": "0" * 64}}
    results = _synthetic(order)
    return build(ident, SETTINGS, results, [n for n in order if not results[n]["builtin"]])


def test_a_strategy_whose_runs_all_failed_ranks_last_on_every_metric():
    card = _card(["a", "dead", "io-ic", "fo-ic"])
    for m in ("rms_error_pct", "overshoot_pct"):
        assert card["ranks"][m]["dead"] == 4 and card["ranking"][m][-1] == "dead"
    assert card["ranks"]["overshoot_pct"]["io-ic"] == 1  # the IQM of 0 of "dead" does not rank it first
    assert card["ranks"]["rms_error_pct"]["a"] == card["ranks"]["rms_error_pct"]["io-ic"] == 1  # a tie shares
    assert "every test run failed" in card["sentences"]["dead"]["overshoot_pct"]
    assert "rank 4 of 4" in card["sentences"]["dead"]["overshoot_pct"]
    assert "rank 1 of 4 (tied)" in card["sentences"]["a"]["rms_error_pct"]


def test_a_metric_without_values_ranks_nobody_and_says_no_values():
    card = _card(["a", "dead", "io-ic", "fo-ic"])
    assert card["ranking"]["settling_time_s"] == []
    assert set(card["ranks"]["settling_time_s"].values()) == {None}
    for n in ("a", "dead"):
        text = card["sentences"][n]["settling_time_s"]
        assert "no values" in text and "rank" not in text.replace("no rank", "")


def test_ranks_and_mean_ranks_do_not_depend_on_the_order_of_the_arguments():
    """A permutation test: every order of the strategies within one scorecard, and every order of
    the scorecards given to the leaderboard, gives the same ranks, mean ranks and order."""
    import itertools

    from fuzzy_foaic.evaluate.leaderboard import merge

    names = ["a", "dead", "io-ic", "fo-ic"]
    base = _card(names)
    for perm in itertools.permutations(names):
        assert _card(list(perm))["ranks"] == base["ranks"]
    split = [_card(["a", "io-ic"]), _card(["dead", "fo-ic", "io-ic"]), _card(["fo-ic"])]
    boards = [merge([(str(i), split[i]) for i in perm]) for perm in itertools.permutations(range(3))]
    for b in boards:
        assert b["order"] == boards[0]["order"]
        assert {n: (s["ranks"], s["mean_rank"]) for n, s in b["strategies"].items()} == \
            {n: (s["ranks"], s["mean_rank"]) for n, s in boards[0]["strategies"].items()}
    s = boards[0]["strategies"]  # metrics without values do not count in the mean rank
    assert s["io-ic"]["mean_rank"] == (1 + 1) / 2 and s["dead"]["mean_rank"] == 4.0
    assert boards[0]["order"][-1] == "dead"


def test_rates_and_numbers_have_one_format(smoke):
    import re

    from fuzzy_foaic.evaluate.render import tables
    from fuzzy_foaic.evaluate.scorecard import num

    _, card = smoke
    rate = r"\d+ % \[\d+ %, \d+ %\]"
    for title, _, _header, rows in tables(card):
        for row in rows:
            assert not any("e+" in c for c in row), row  # no 1e+02 for 100
            if title.startswith("Interquartile"):
                assert re.fullmatch(r"\d+/\d+ failed: " + rate, row[-1]), row[-1]
            if title.startswith("P("):
                assert all(re.fullmatch(rate, c) for c in row[1:]), row
    assert [num(v) for v in (99.96, 100.0, 1234.5, 0.5, 3e7)] == ["100", "100", "1230", "0.5", "3e+07"]


def test_a_protocol_is_shown_once_by_name_and_version(smoke):
    from fuzzy_foaic.evaluate.protocol import short

    v1 = identity(load_protocol(protocol_path("v1")))
    assert short(v1) == f"v1 (hash {v1['hash'][:12]})"
    out, card = smoke
    assert short(card["protocol"]).startswith("smoke v1 (hash")
    for f in ("scorecard.md", "scorecard.html"):
        text = (out / f).read_text()
        assert "smoke v1" in text and "version 1" not in text


def test_figures_have_captions_and_empty_panels_say_no_values(smoke, tmp_path, monkeypatch):
    from fuzzy_foaic.evaluate import render

    out, card = smoke
    md, page = (out / "scorecard.md").read_text(), (out / "scorecard.html").read_text()
    for f in render.FIGURES:
        assert render.CAPTIONS[f] in md and f"<figcaption>{render.CAPTIONS[f]}</figcaption>" in page
    empty = []
    monkeypatch.setattr(render, "_no_values", lambda ax: empty.append(ax.get_title() or ax.get_xlabel()))
    render.write_figures(tmp_path, _card(["a", "dead", "io-ic", "fo-ic"]))
    assert empty == ["settling_time_s", "tau (settling_time_s)"]  # the one metric without values, in both figures


def test_progress_prints_one_line_per_stage_and_strategy_off_a_terminal(smoke):
    out, _ = smoke
    lines = (out.parent / "stderr.txt").read_text().splitlines()
    for n in ("pi", *BUILTINS):
        for stage in ("tuning (4 trials on 1 training scenario)", "testing (4 held-out samples)", "done ("):
            assert sum(line.startswith(f"evaluate: {n}: {stage}") for line in lines) == 1, (n, stage)
    assert not any("\r" in line or "it/s" in line for line in lines)  # no bars off a terminal


def test_tuned_values_are_a_parameters_file_for_run_and_bench(smoke, in_process, tmp_path, capsys):
    from fuzzy_foaic.tune.fragment import params_as_sets

    out, card = smoke
    path = out / "strategies" / "pi" / "tuned.toml"
    sets = sorted(params_as_sets(str(path)))
    assert sets == sorted(f"strategy.pi.{k}={v!r}" for k, v in card["strategies"]["pi"]["tuned"]["params"].items())
    status, err = _main(capsys, "run", SMOKE / "train-constant.toml", "--strategy", in_process, "--params", path,
                        "--out", tmp_path / "run")
    assert status == 0, err
    record = json.loads((tmp_path / "run" / "results.json").read_text())["runs"][0]
    for k, v in card["strategies"]["pi"]["tuned"]["params"].items():
        assert record["strategy_parameters"][k] == v


def test_a_cold_warp_cache_says_it_is_compiling(tmp_path, monkeypatch, capsys):
    from fuzzy_foaic.evaluate.cli import _warp_note

    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("WARP_CACHE_PATH", str(cache))
    _warp_note("mujoco")
    _warp_note("warp:cpu")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiling MuJoCo Warp's kernels" in err and "1 to 3 minutes" in err
    (cache / "kernel.o").write_bytes(b"")  # a warm cache: nothing to say
    _warp_note("warp:cpu")
    assert capsys.readouterr().err == ""


def test_errors_name_evaluates_own_arguments(tmp_path, capsys):
    status, err = _main(capsys, "evaluate", "nosuch_module_xyz:Law", "--protocol", "smoke", "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1
    assert err.startswith("error: STRATEGY nosuch_module_xyz:Law: cannot import") and "--strategy" not in err
    status, err = _main(capsys, "evaluate", "nosuch", "--protocol", "smoke", "--out", tmp_path / "o")
    assert status == 2 and err.startswith("error: STRATEGY nosuch is not known") and "--strategy" not in err
    law = tmp_path / "untunable_law.py"  # a strategy whose Params declares no search range
    law.write_text((EXAMPLE / "pi_force_control" / "__init__.py").read_text()
                   .replace(', search=(1e-6, 1e-3, "log")', "").replace(', search=(1e-4, 1e-1, "log")', ""))
    sys.path.insert(0, str(tmp_path))
    try:
        status, err = _main(capsys, "evaluate", "untunable_law:PIForceControl", "--protocol", "smoke",
                            "--out", tmp_path / "o")
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("untunable_law", None)
    assert status == 2 and err.count("\n") == 1
    assert err.startswith("error: STRATEGY untunable_law:PIForceControl: its Params declares no search range")
    assert "docs/protocol.md" in err
    status, err = _main(capsys, "evaluate", "--builtins", "--protocol", "smoke", "--backend", "warp", "--engine", "run",
                        "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1 and "--backend warp" in err
    status, err = _main(capsys, "evaluate", "--builtins", "--protocol", "smoke", "--device", "cpu",
                        "--out", tmp_path / "o")
    assert status == 2 and err == "error: --device cpu: only with --backend warp\n"
    assert not (tmp_path / "o").exists()


def test_a_suggested_command_names_the_protocol_as_given(smoke, in_process, tmp_path, capsys):
    """A protocol given by its path is suggested by that path (its name would not resolve)."""
    out, _ = smoke
    copy = _copy_protocol(tmp_path)
    renamed = copy.with_name("mine.toml")
    renamed.write_text(copy.read_text().replace('name = "smoke"', 'name = "mine"'))
    _forge(out, tmp_path / "old")
    status, err = _main(capsys, "evaluate", EXAMPLE, "--protocol", renamed, "--baseline", tmp_path / "old",
                        "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1
    assert f"--protocol {renamed} --out" in err
    suggested = err.split("rerun ", 1)[1].split()
    assert suggested[:4] == ["fuzzy-foaic", "evaluate", "--builtins", "--protocol"]
    assert load_protocol(protocol_path(suggested[4])).name == "mine"  # the suggested protocol resolves


# ----------------------------------------------------------------------------- v2: the arms, per arm and pooled

ARMS = ("puma560", "ur5", "panda")


def test_protocol_v2_is_the_polishing_task_on_the_three_arms():
    """v2's design as docs/protocol.md states it: a test study of at least 64 scrambled-Sobol
    samples per arm over the workpieces, both force profiles, the environment, the sensor, the model
    error, the inner loop's gains and the start, on the guarded approach; training on each arm's
    nominal case and varied samples of another seed; the polishing metrics."""
    from fuzzy_foaic.study.spec import load_study
    from fuzzy_foaic.tune.sets import load_set

    v2 = load_protocol(protocol_path("v2"))
    assert (v2.name, v2.version, v2.budget) == ("v2", "2", 64) and v2.parts == list(ARMS)
    assert {"rms_error_pct", "overshoot_pct", "overshoot_settled_pct", "max_error_pct", "contact_lost_s",
            "path_error_rms_m", "tool_axis_error_rms_deg", "guard_trips"} == set(v2.metrics)
    keys = {"surface.shape", "force.profile", "surface.stiffness_n_per_m", "surface.stiffness_amplitude_n_per_m",
            "surface.location_error_m", "surface.tilt_error_deg", "surface.friction", "sensor.noise_std_n",
            "sensor.bias_n", "sensor.bias_drift_n_per_s", "sensor.delay_samples", "sensor.lowpass",
            "plant.model_mass_scale", "plant.coulomb_friction_scale", "plant.kp", "plant.kd",
            "plant.start_offset_m", "plant.approach_speed_m_s"}
    seeds = set()
    for arm, path in v2.tests:
        study = load_study(path, strategies=["io-ic"])
        assert study.scenario.plant.model == arm and study.scenario.plant.approach == "guarded"
        assert study.params.samples >= 64 and study.params.sampler == "sobol"
        assert {d.key for d in study.vary} == keys
        seeds.add(study.params.seed)
    train = load_set([str(p) for p in v2.train], "tuning.train", ["io-ic"])
    assert {c.scenario.plant.model for c in train} == set(ARMS)
    varied = [load_study(p, strategies=["io-ic"]) for p in v2.train if "varied" in p.name]
    assert len(varied) == 3 and all(s.params.seed not in seeds for s in varied)  # another seed: none a test sample
    v1 = load_protocol(protocol_path("v1"))
    assert v1.parts == [] and v1.settings_doc()["test"] == {"study": "v1/test.toml"}  # v1 as it was
    assert v2.guard_trip_fails and not v1.guard_trip_fails


def test_a_guard_trip_fails_a_run_where_the_protocol_says_so(tmp_path):
    """``score.guard_trip_fails``: a test run whose force guard tripped counts as failed (a polishing
    cell stops on a guard trip); the other failures stay; a value other than true or false is refused
    in one line naming the key."""
    import pyarrow as pa

    from fuzzy_foaic.evaluate.runner import _guard_trips_fail

    table = pa.table({"guard_trips": [0, 2, 0, 1], "failed": [False, False, True, True], "x": [1, 2, 3, 4]})
    out = _guard_trips_fail(table)
    assert out.column("failed").to_pylist() == [False, True, True, True]
    assert out.column("x").to_pylist() == [1, 2, 3, 4] and out.schema.names == table.schema.names
    shipped = protocol_path("smoke-v2")
    text = shipped.read_text().replace("guard_trip_fails = true", "guard_trip_fails = 1")
    copy = tmp_path / "p.toml"  # its files named from the shipped folder
    copy.write_text(text.replace('"smoke-v2/', f'"{shipped.parent / "smoke-v2"}/'))
    with pytest.raises(ScenarioError, match=r"^score.guard_trip_fails = 1: expected true or false$"):
        load_protocol(copy)


@pytest.fixture(scope="module")
def smoke_v2(tmp_path_factory):
    """``evaluate examples/pi_force_control --builtins --protocol smoke-v2`` in this process, on one
    process (v2's pipeline at a tiny size: three arms, two 0.6 s samples each)."""
    from fuzzy_foaic.cli import main

    out = tmp_path_factory.mktemp("smoke_v2") / "eval"
    mp = pytest.MonkeyPatch()
    mp.syspath_prepend(str(EXAMPLE))
    mp.setenv("PYTHONPATH", str(EXAMPLE))
    try:
        assert main(["evaluate", str(EXAMPLE), "--builtins", "--protocol", "smoke-v2", "--jobs", "1",
                     "--out", str(out), *FAST]) == 0
    finally:
        mp.undo()
    return out, json.loads((out / "scorecard.json").read_text())


def test_a_test_set_of_several_studies_is_scored_per_part_and_pooled(smoke_v2, in_process, tmp_path, capsys):
    """Per arm: the numbers ``study`` gives for that arm's study and the tuned values; pooled: every
    sample of every arm, the failures and value counts the sums of the arms'."""
    out, card = smoke_v2
    assert list(card["parts"]) == list(ARMS) and list(card["strategies"]) == ["pi", *BUILTINS]
    tuned = out / "strategies" / "pi" / "tuned.toml"  # the tuned values, as study --params takes them
    status, err = _main(capsys, "study", ROOT / "scenarios" / "protocols" / "smoke-v2" / "test-ur5.toml",
                        "--strategy", in_process, "--params", tuned, "--jobs", 1, "--out", tmp_path / "study", *FAST)
    assert status == 0, err
    summary = json.loads((tmp_path / "study" / "summary.json").read_text())
    ur5 = card["parts"]["ur5"]["strategies"]["pi"]
    assert ur5["failures"] == summary["failures"]["pi"]
    for m in card["settings"]["score"]["metrics"]:
        assert ur5["metrics"][m] == summary["metrics"][m]["pi"], m
    for n in card["strategies"]:
        parts = [card["parts"][a]["strategies"][n] for a in ARMS]
        s = card["strategies"][n]
        assert s["failures"]["n"] == sum(p["failures"]["n"] for p in parts) == 6
        assert s["failures"]["failed"] == sum(p["failures"]["failed"] for p in parts)
        for m in card["settings"]["score"]["metrics"]:
            assert s["metrics"][m]["n"] == sum(p["metrics"][m]["n"] for p in parts)
        for by in s["better_than"].values():
            assert by["rms_error_pct"]["pairs"] == 6
    result = json.loads((out / "strategies" / "pi.json").read_text())
    assert sorted({r["part"] for r in result["test"]["records"]}) == sorted(ARMS)
    for a in ARMS:
        assert (out / result["parts"][a]["table"]).is_file()


def test_the_scorecard_and_the_leaderboard_show_the_parts(smoke_v2, tmp_path, capsys):
    out, card = smoke_v2
    md = (out / "scorecard.md").read_text()
    assert "Interquartile mean on the test samples (pooled over puma560, ur5, panda)" in md
    assert "## P(pi better than each built-in) (pooled over puma560, ur5, panda)" in md
    for a in ARMS:
        assert f"## Interquartile mean on the test samples: {a}" in md
        assert f"## P(pi better than each built-in): {a}" in md
        prof = card["parts"][a]["profiles"]["rms_error_pct"]  # per arm: a fraction of its 2 samples
        assert all(x in (0.0, 0.5, 1.0) for f in prof["fraction"].values() for x in f)
    _check_html((out / "scorecard.html").read_text(), tables=6, images=2)
    status, err = _main(capsys, "leaderboard", out, "--out", tmp_path / "board")
    assert status == 0, err
    board = json.loads((tmp_path / "board" / "leaderboard.json").read_text())
    assert board["parts"] == list(ARMS)
    for n, row in board["strategies"].items():
        assert set(row["parts"]) == set(ARMS)
        assert row["parts"]["panda"]["failures"] == card["parts"]["panda"]["strategies"][n]["failures"]
    text = (tmp_path / "board" / "leaderboard.md").read_text()
    assert all(f"{a}: rms_error_pct IQM, failed" in text for a in ARMS)
