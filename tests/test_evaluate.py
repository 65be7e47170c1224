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
        assert "95 % interval" in text  # against the best built-in, at least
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
    assert err == "error: --protocol nosuch: no such protocol file or shipped protocol (shipped: smoke, v1)\n"
    status, err = _main(capsys, "evaluate", "--out", tmp_path / "o")
    assert status == 2 and "give a STRATEGY to evaluate, or --builtins" in err
    project = tmp_path / "project"  # a plug-in folder must name its one strategy
    project.mkdir()
    (project / "pyproject.toml").write_text('[project]\nname = "x"\n')
    status, err = _main(capsys, "evaluate", project, "--protocol", "smoke", "--out", tmp_path / "o")
    assert status == 2 and err.count("\n") == 1 and "exactly one entry point" in err and "(found 0)" in err
    assert not (tmp_path / "o").exists()
