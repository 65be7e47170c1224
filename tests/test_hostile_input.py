"""Hostile input (bad plug-in specs, output paths, study and Ray options, interrupts at any instant):
each case reproduced and shown handled in one line.

Most cases run the CLI in-process (``fuzzy_foaic.cli.main``); the signals that must reach a real
process (an interrupt at random instants, SIGINT during Ray's connect) use ``python -m fuzzy_foaic``,
each bounded by a generous timeout. Plug-in specs and output paths are fuzzed with hypothesis.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import SAFETY_S, cli, one_error_line
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzy_foaic.bench.results import LOCK_FILE, atomic_file, remove_temporaries, save_figure_atomic, write_atomic
from fuzzy_foaic.cli import main

ROOT = Path(__file__).resolve().parent.parent
LINUX = sys.platform.startswith("linux")
SHORT = ["--set", "timing.duration_s=0.3", "--set", "timing.contact_stage_s=0.1", "--set", "plant.contact_lost_max_fraction=1.0"]
"""A 1-DOF run of 75 periods: about 0.05 s (too short to reach contact for some laws and probes:
the contact-loss share bound is off)."""


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp") or p.name.startswith(".probe-"))


# ----------------------------------------------------------------------------- links and locks


@pytest.mark.skipif(not LINUX, reason="O_NOFOLLOW, FIFOs")
def test_a_planted_lock_symlink_is_refused_and_its_target_untouched(tmp_path, capsys):
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    victim.write_text("precious\n")
    (out / LOCK_FILE).symlink_to(victim)
    code, err = cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 2
    assert "is a symbolic link or not a regular file" in one_error_line(err)
    assert victim.read_text() == "precious\n"
    assert not (out / "results.json").exists()


@pytest.mark.skipif(not LINUX, reason="O_NOFOLLOW, FIFOs")
@pytest.mark.parametrize("kind", ["fifo", "folder", "dangling"])
def test_a_non_regular_lock_is_refused(tmp_path, capsys, kind):
    out = tmp_path / "out"
    out.mkdir()
    lock = out / LOCK_FILE
    if kind == "fifo":
        os.mkfifo(lock)
    elif kind == "folder":
        lock.mkdir()
    else:
        lock.symlink_to(tmp_path / "nowhere")
    code, err = cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 2
    assert "lock file" in one_error_line(err)
    assert not (tmp_path / "nowhere").exists()


def test_links_at_every_written_file_are_replaced_not_followed(tmp_path, capsys):
    out, outside = tmp_path / "out", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    names = ["results.json", "results.csv", "table.md"]
    for name in names:
        (outside / name).write_text("precious\n")
        (out / name).symlink_to(outside / name)
    code, _ = cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 0
    for name in names:
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 0
        assert (outside / name).read_text() == "precious\n"
    # the writers of figures and parquet tables take the same path
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow as pa

    from fuzzy_foaic.study.execute import write_table

    for name in ("fig.png", "study.parquet"):
        (outside / name).write_text("precious\n")
        (out / name).symlink_to(outside / name)
    fig = plt.figure()
    save_figure_atomic(fig, out / "fig.png")
    plt.close(fig)
    write_table(out / "study.parquet", pa.table({"a": [1, 2]}))
    for name in ("fig.png", "study.parquet"):
        assert not (out / name).is_symlink() and (outside / name).read_text() == "precious\n"
    assert (out / "fig.png").read_bytes()[:4] == b"\x89PNG"
    assert _temporaries(out) == []


def test_temporaries_are_created_exclusively_in_the_target_folder(tmp_path, monkeypatch):
    """A planted link at a predictable temporary name (the figures' old ``.name.tmp.png``) is
    never written through: the temporary name is random and opened with O_EXCL."""
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    (tmp_path / ".fig.tmp.png").symlink_to(victim)
    (tmp_path / ".fig.png.tmp").symlink_to(victim)
    seen = []
    real_open = os.open

    def spy(path, flags, *a, **k):
        seen.append((str(path), flags))
        return real_open(path, flags, *a, **k)

    monkeypatch.setattr(os, "open", spy)
    with atomic_file(tmp_path / "fig.png", "wb") as fh:
        fh.write(b"x")
    monkeypatch.undo()
    assert victim.read_text() == "precious\n"
    created = [(p, f) for p, f in seen if Path(p).parent == tmp_path and p.endswith(".tmp")]
    assert created and all(f & os.O_EXCL and f & os.O_CREAT for _, f in created)


# ----------------------------------------------------------------------------- no temporary survives


def _interrupt_at(delay_s: float, argv: list[str]) -> int:
    """``main(argv)`` with SIGINT sent to this process ``delay_s`` seconds after it starts (a late
    signal lands in a no-op handler of the test's, not in pytest)."""
    previous = signal.signal(signal.SIGINT, lambda *_: None)
    timer = threading.Timer(delay_s, os.kill, (os.getpid(), signal.SIGINT))
    try:
        timer.start()
        code = main(argv)
        timer.join()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    return code


@pytest.mark.skipif(not LINUX, reason="POSIX signals to the own process")
def test_no_temporary_file_survives_sigint_at_20_random_instants(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "onedof-constant", "--out", str(out), *SHORT]  # six runs, 18 file writes
    t0 = time.perf_counter()
    assert main(argv) == 0
    span = time.perf_counter() - t0
    rng = random.Random(28)
    codes = []
    for trial in range(24):
        delay = rng.uniform(0.0, span * 1.1)
        folder = tmp_path / f"trial{trial}"
        codes.append(_interrupt_at(delay, [*argv[:3], str(folder), *argv[4:]]))
        assert not folder.exists() or _temporaries(folder) == [], (trial, delay)
        if codes[-1] == 130 and (folder / "results.json").exists():
            doc = json.loads((folder / "results.json").read_text())
            assert doc["metadata"]["stopped_by"] == "SIGINT"
    capsys.readouterr()
    assert set(codes) <= {0, 130} and 130 in codes


@pytest.mark.skipif(not LINUX, reason="POSIX signals to the own process")
def test_writes_interrupted_at_40_random_instants_leave_only_tracked_temporaries(tmp_path):
    """SIGINT from another thread (the kernel may hand it to any thread) at random instants of a
    burst of atomic writes: what is left is tracked for the way out, which removes it."""
    from fuzzy_foaic.bench import results
    from fuzzy_foaic.bench.faults import Interrupted, stop_on_signals

    rng = random.Random(2028)
    interrupted = 0
    for trial in range(40):
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        timer = threading.Timer(rng.uniform(0.0, 0.01), os.kill, (os.getpid(), signal.SIGINT))
        previous = signal.signal(signal.SIGINT, lambda *_: None)
        try:
            with stop_on_signals():
                try:
                    timer.start()
                    for i in range(40):
                        write_atomic(folder / f"f{i % 3}.txt", "x" * 4096)
                    timer.join()
                    time.sleep(0.001)  # a signal right at the end is handled here
                except Interrupted:
                    interrupted += 1
        finally:
            timer.cancel()
            signal.signal(signal.SIGINT, previous)
        left = {str(folder / n) for n in _temporaries(folder)}
        assert left <= results._PENDING, (trial, left)
        remove_temporaries()
        assert _temporaries(folder) == [], trial
    assert interrupted > 0


def test_temporaries_interrupted_mid_write_are_removed_on_the_way_out(tmp_path):
    """An interrupt inside a write (here the writer itself raising) leaves nothing; one the
    process still holds at exit goes with :func:`remove_temporaries`."""
    with pytest.raises(KeyboardInterrupt), atomic_file(tmp_path / "a.txt") as fh:
        fh.write("half")
        raise KeyboardInterrupt
    assert _temporaries(tmp_path) == []
    from fuzzy_foaic.bench.results import temporary_beside

    fd, tmp = temporary_beside(tmp_path / "b.txt")  # as if the signal came right after creating it
    os.close(fd)
    assert Path(tmp).exists()
    remove_temporaries()
    assert not Path(tmp).exists()


def test_a_stale_temporary_from_a_killed_command_is_removed_by_the_next(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    stale = [".results.csv.k3j_9xq2.tmp", ".study.parquet.abcdefgh.tmp", ".probe-zz1234ab"]
    for name in stale:
        (out / name).write_text("left by SIGKILL")
    (out / "mine.tmp").write_text("not ours")
    code, _ = cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 0
    assert _temporaries(out) == ["mine.tmp"]


@pytest.mark.skipif(not LINUX, reason="POSIX signals")
def test_a_real_process_interrupted_mid_bench_leaves_no_temporary(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzy_foaic", "bench", "onedof-constant", "--jobs", "1", "--out", str(out),
         "--set", "timing.duration_s=0.5", "--set", "timing.contact_stage_s=0.1"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    t0 = time.monotonic()
    while not (out / "results.json").exists() and time.monotonic() - t0 < SAFETY_S and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=SAFETY_S)
    assert proc.returncode in (0, 130), err
    assert _temporaries(out) == []


# ----------------------------------------------------------------------------- a plug-in that fails to import

BROKEN_MODULES = {
    "h28_raises": ("x = 1 / 0\n", "ZeroDivisionError: division by zero"),
    "h28_syntax": ("def f(:\n", "SyntaxError: "),
    "h28_exits": ("import sys\nsys.exit(7)\n", "SystemExit: 7"),
    "h28_exits_quietly": ("import sys\nsys.exit()\n", "SystemExit: (no message)"),
}


@pytest.mark.parametrize("module", sorted(BROKEN_MODULES))
def test_a_plugin_that_fails_to_import_is_one_line_before_any_run(tmp_path, capsys, monkeypatch, module):
    source, what = BROKEN_MODULES[module]
    (tmp_path / f"{module}.py").write_text(source)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    code, err = cli(capsys, "bench", "onedof-constant", "--strategy", "io-ic", "--strategy", f"{module}:Attr",
                     "--out", str(out), *SHORT)  # fmt: skip
    assert code == 2
    line = one_error_line(err)
    assert line.startswith(f"error: --strategy {module}:Attr: cannot import {module}: {what}"), line
    assert not (out / "results.json").exists()  # before any run
    # --debug adds the module's own traceback, then the same line
    code, err = cli(capsys, "bench", "onedof-constant", "--strategy", f"{module}:Attr", "--out", str(out), "--debug")
    assert code == 2 and "Traceback" in err and err.strip().splitlines()[-1] == line
    assert f"{module}.py" in err


@pytest.mark.parametrize("spec", ["../../etc/passwd:A", "/etc/passwd:A", ".rel:A", "a..b:A", "a/b:A", "a\x00b:A"])
def test_a_path_as_module_name_is_one_line(capsys, spec):
    code, err = cli(capsys, "run", "onedof-constant", "--strategy", spec, *SHORT)
    assert code == 2
    module = spec.rpartition(":")[0]
    assert one_error_line(err).startswith(f"error: --strategy {spec}: cannot import {module}: ValueError: not a module name")


def test_study_and_tune_say_the_same(tmp_path, capsys, monkeypatch):
    (tmp_path / "h28_exits2.py").write_text("import sys\nsys.exit(7)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    expected = "error: --strategy h28_exits2:A: cannot import h28_exits2: SystemExit: 7"
    code, err = cli(capsys, "study", "onedof-paper-choices", "--strategy", "h28_exits2:A", "--samples", "2",
                     "--out", str(tmp_path / "s"))  # fmt: skip
    assert code == 2 and one_error_line(err) == expected
    code, err = cli(capsys, "tune", "--strategy", "h28_exits2:A", "--train", "tuning/train", "--test", "tuning/test",
                     "--budget", "2", "--out", str(tmp_path / "t"))  # fmt: skip
    assert code == 2 and one_error_line(err) == expected
    assert not (tmp_path / "s" / "study.parquet").exists()


_spec_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=24)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_spec_text, _spec_text, st.sampled_from(["zzq", "zzq.", "", "."]))
def test_fuzz_plugin_specs_resolve_or_fail_in_one_line(module, attr, prefix):
    """Any ``module:attr`` string either names a factory or is a :class:`StrategyError` of one
    line; no other exception escapes (the module part starts with a prefix no module has, or
    is not a module name, so no real module's import runs)."""
    from fuzzy_foaic.control.registry import StrategyError, resolve

    if prefix == "" and all(p.isidentifier() for p in module.split(".")):
        module = "zzq" + module
    spec = f"{prefix}{module}:{attr}"
    try:
        resolve(spec)
    except StrategyError as exc:
        assert "\n" not in str(exc) or "\n" in spec, str(exc)
    else:
        pytest.fail(f"{spec!r} resolved")


# ----------------------------------------------------------------------------- paths checked before any run

LONG = "n" * 300


def _no_result_files(folder: Path) -> bool:
    return not any((folder / n).exists() for n in ("results.json", "results.csv", "table.md"))


@pytest.mark.parametrize("case", ["rrd-is-a-folder", "rrd-name-too-long", "bench-rrd-is-a-folder", "out-too-long"])
def test_11_output_paths_are_refused_before_any_run_and_no_result_file_is_written(tmp_path, capsys, case):
    out = tmp_path / "out"
    args = ["run", "onedof-constant", *SHORT, "--out", str(out)]
    if case == "rrd-is-a-folder":
        (tmp_path / "x.rrd").mkdir()
        args += ["--rerun", str(tmp_path / "x.rrd")]
        expected = "is a folder, where a file is to be written"
    elif case == "rrd-name-too-long":
        args += ["--rerun", str(tmp_path / f"{LONG}.rrd")]
        expected = "bytes long; the file system allows at most"
    elif case == "bench-rrd-is-a-folder":
        (tmp_path / "rec" / "onedof-constant.rrd").mkdir(parents=True)
        args = ["bench", "onedof-constant", "onedof-sine", *SHORT, "--out", str(out), "--rerun", str(tmp_path / "rec")]
        expected = "onedof-constant.rrd is a folder"
    else:
        out = tmp_path / LONG / "x"
        args = ["run", "onedof-constant", *SHORT, "--out", str(out)]
        expected = "bytes long; the file system allows at most"
    code, err = cli(capsys, *args)
    assert code == 2
    assert expected in one_error_line(err)
    assert not os.path.exists(out) or _no_result_files(out)


@pytest.mark.parametrize("command", ["run", "bench", "study", "tune"])
def test_an_input_path_over_the_name_limit_is_one_line(tmp_path, capsys, command):
    args = {
        "run": ["run", LONG],
        "bench": ["bench", "onedof-constant", f"{LONG}.toml"],
        "study": ["study", LONG, "--out", str(tmp_path / "s")],
        "tune": ["tune", "--strategy", "io-ic", "--train", LONG, "--test", "tuning/test", "--budget", "2",
                 "--out", str(tmp_path / "t")],
    }[command]  # fmt: skip
    code, err = cli(capsys, *args)
    assert code == 2
    assert "not a usable path (File name too long" in one_error_line(err)


def test_study_and_tune_folders_are_checked_before_any_run(tmp_path, capsys):
    study_out = tmp_path / "s"
    (study_out / "study.parquet").mkdir(parents=True)
    code, err = cli(capsys, "study", "onedof-paper-choices", "--samples", "2", "--out", str(study_out))
    assert code == 2 and "study.parquet is a folder" in one_error_line(err)
    tune_out = tmp_path / "t"
    tune_out.mkdir()
    (tune_out / "optuna.log").symlink_to(tmp_path / "elsewhere.log")
    code, err = cli(capsys, "tune", "--strategy", "io-ic", "--train", "tuning/train", "--test", "tuning/test",
                     "--budget", "2", "--out", str(tune_out))  # fmt: skip
    assert code == 2 and "optuna.log is a symbolic link" in one_error_line(err)
    assert not (tmp_path / "elsewhere.log").exists()
    (tune_out / "optuna.log").unlink()
    (tune_out / "io-ic.toml").mkdir()
    code, err = cli(capsys, "tune", "--strategy", "io-ic", "--train", "tuning/train", "--test", "tuning/test",
                     "--budget", "2", "--out", str(tune_out))  # fmt: skip
    assert code == 2 and "io-ic.toml is a folder" in one_error_line(err)


_name = st.one_of(
    st.text(st.characters(blacklist_characters="/", blacklist_categories=("Cs",)), min_size=1, max_size=12),
    st.integers(250, 400).map(lambda n: "q" * n),
    st.sampled_from([".", "results.json", "x.rrd", " ", "-", "\x00"]),
).filter(lambda s: s != "..")


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(_name, min_size=1, max_size=4), st.sampled_from(["folder", "file", "plain"]))
def test_fuzz_output_paths_are_usable_or_refused_in_one_line(tmp_path_factory, parts, planted):
    """Any ``--out`` (a folder made for the result files) or ``--rerun`` file path under a fresh
    folder: accepted and then writable, or an :class:`OutputError` of one line; nothing else."""
    from fuzzy_foaic.bench.results import OutputError, ensure_writable
    from fuzzy_foaic.viz.recording import check_rrd_path

    base = tmp_path_factory.mktemp("fuzz")
    if planted == "folder":
        (base / "results.json").mkdir()
    elif planted == "file":
        (base / "x.rrd").write_text("")
    path = base.joinpath(*parts)
    rrd = path.with_name(path.name + ".rrd")
    for check, target in ((ensure_writable, path / "results.json"), (check_rrd_path, rrd)):
        try:
            check(target.parent if check is ensure_writable else target)
        except OutputError as exc:
            assert "\n" not in str(exc).replace(str(path), "") and str(exc).startswith(("--out ", "--rerun "))
        else:
            write_atomic(target, "ok")
            assert target.read_text() == "ok"
            target.unlink()


def test_what_stops_a_bench_is_recorded(tmp_path):
    from fuzzy_foaic.bench.results import OutputError
    from fuzzy_foaic.bench.runner import plan, run_bench
    from fuzzy_foaic.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "onedof-constant.toml", {"timing.duration_s": 0.3, "timing.contact_stage_s": 0.1})
    specs = plan([sc], ["io-ic", "fo-ic", "io-aic"])
    calls = []

    def refuse(i, result):
        calls.append(i)
        if len(calls) == 2:
            raise OutputError("--rerun X: cannot write the recording (No space left on device)")

    with pytest.raises(OutputError):
        run_bench(specs, tmp_path, 1, on_result=refuse)
    meta = json.loads((tmp_path / "results.json").read_text())["metadata"]
    assert meta["complete"] is False
    assert meta["stopped_by"] == "OutputError: --rerun X: cannot write the recording (No space left on device)"


# ----------------------------------------------------------------------------- plug-ins that exit or move

PLUGIN = '''
import os
import sys


class Exits:
    def __init__(self, period_s):
        self.k = 0

    def reset(self):
        self.k = 0

    def step(self, f_e, f_d):
        self.k += 1
        if self.k == 10:
            sys.exit(3)
        return 0.0


class Moves:
    def __init__(self, period_s):
        self.k = 0

    def reset(self):
        self.k = 0

    def step(self, f_e, f_d):
        self.k += 1
        if self.k == 10:
            os.chdir(os.environ["H28_ELSEWHERE"])
        return 0.0
'''


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    (tmp_path / "h28_plugin.py").write_text(PLUGIN)
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("H28_ELSEWHERE", str(tmp_path / "elsewhere"))
    return tmp_path


@pytest.mark.parametrize("where", [["run"], ["bench", "--jobs", "2"], ["bench", "--jobs", "1", "--engine", "batch"]],
                         ids=["in-process", "worker", "batch"])  # fmt: skip
def test_sys_exit_in_step_is_that_strategys_error(plugin_dir, capsys, where):
    out = plugin_dir / "out"
    code, err = cli(capsys, where[0], "onedof-constant", *where[1:], "--strategy", "h28_plugin:Exits",
                     "--strategy", "io-ic", "--out", str(out), *SHORT)  # fmt: skip
    assert code == 1, err
    doc = json.loads((out / "results.json").read_text())
    assert doc["metadata"]["complete"] is True and "stopped_by" not in doc["metadata"]
    by = {r["strategy"]: r for r in doc["runs"]}
    assert by["io-ic"]["metrics"]["stable"] is True
    assert by["Exits"]["stop_reason"] == "strategy_error: SystemExit: 3 at t = 0.036 s"


@pytest.mark.parametrize("where", [["run"], ["bench", "--jobs", "1", "--engine", "batch"]], ids=["run", "batch"])
def test_a_plugin_that_changes_the_working_directory_fails_its_run_only(plugin_dir, capsys, where):
    code, err = cli(capsys, where[0], "onedof-constant", *where[1:], "--strategy", "h28_plugin:Moves",
                     "--strategy", "io-ic", "--out", "rel-out", *SHORT)  # fmt: skip
    assert code == 1, err
    assert Path.cwd() == plugin_dir  # restored
    doc = json.loads((plugin_dir / "rel-out" / "results.json").read_text())
    by = {r["strategy"]: r for r in doc["runs"]}
    assert by["Moves"]["stop_reason"].startswith("strategy_error: changed the working directory (to ")
    assert by["Moves"]["stop_reason"].endswith("at t = 0.036 s")
    assert by["io-ic"]["metrics"]["stable"] is True
    assert not (plugin_dir / "elsewhere" / "rel-out").exists()


# ----------------------------------------------------------------------------- the objective's size

@pytest.mark.parametrize(
    "text, expected",
    [
        (" + ".join(["rms_error_pct"] * 5000), "characters; allowed: at most 1000"),
        ("(" * 5000 + "rms_error_pct" + ")" * 5000, "characters; allowed: at most 1000"),
        ("-" * 200 + "rms_error_pct", "deep; allowed: at most 100"),
        ("(" * 300 + "rms_error_pct" + ")" * 300, "allowed: at most 100"),
    ],
    ids=["5000-terms", "5000-parentheses", "200-signs", "300-parentheses"],
)
def test_a_deep_or_long_objective_is_one_line(tmp_path, capsys, text, expected):
    code, err = cli(capsys, "tune", "--strategy", "io-ic", "--train", "tuning/train", "--test", "tuning/test",
                     "--budget", "2", "--out", str(tmp_path / "t"), f"--objective={text}")  # fmt: skip
    assert code == 2
    line = one_error_line(err)
    assert line.startswith("error: --objective ") and expected in line and len(line) < 400


def test_the_bounds_leave_room_for_real_objectives():
    from fuzzy_foaic.tune.objective import parse_objective

    forty = " + ".join(["rms_error_pct"] * 40)
    assert parse_objective(forty).evaluate({"rms_error_pct": 1.0}) == 40.0
    nested = "(" * 50 + "rms_error_pct" + ")" * 50
    assert parse_objective(nested).evaluate({"rms_error_pct": 2.0}) == 2.0


# ----------------------------------------------------------------------------- sizes and the run's wall-clock limit


@pytest.mark.parametrize(
    "samples, expected",
    [
        ("1048576", "error: --samples = 1048576 is out of range: allowed integers in [2, 65536]"),
        ("8192", "error: --samples = 8192: 131072 sample rows = 8192 x (14 varied keys + 2) with sampler = 'saltelli'; "
                 "allowed: at most 65536 rows (N <= 4096)"),
    ],
)  # fmt: skip
def test_samples_and_the_saltelli_expansion_are_bounded_before_planning(tmp_path, capsys, samples, expected):
    t0 = time.perf_counter()
    code, err = cli(capsys, "study", "onedof-paper-choices", "--samples", samples, "--out", str(tmp_path / "s"))
    assert code == 2 and one_error_line(err) == expected
    assert time.perf_counter() - t0 < 20.0  # a safety net: the refusal comes before any planning (was 30 s and more)
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("sampler, samples", [("saltelli", 4096), ("sobol", 65536)])
def test_a_study_at_the_row_cap_is_planned_as_numbers_not_scenarios(tmp_path, monkeypatch, sampler, samples):
    """At the cap (65 536 rows of 14 keys: ``onedof-paper-choices``, Saltelli N = 4096 or Sobol
    N = 65536), planning builds one scenario (sample 0, checked before any run) where it built and
    kept one per row (minutes and hundreds of MB); each other row's is built by the worker that runs its batch.
    The plan's memory (traced on the Sobol design: SALib's Python loops are slow to trace) is bounded
    by a small multiple of its design, the ``rows x keys`` floats of the unit cube."""
    import tracemalloc

    from fuzzy_foaic.study import sampler as sampler_module
    from fuzzy_foaic.study.plan import make_plan
    from fuzzy_foaic.study.spec import MAX_ROWS, load_study

    src = ROOT / "scenarios/studies/onedof-paper-choices.toml"
    path = tmp_path / "choices.toml"
    path.write_text(
        src.read_text()
        .replace('extends = "../onedof-constant.toml"', f'extends = "{ROOT / "scenarios/onedof-constant.toml"}"')
        .replace('sampler = "saltelli"', f'sampler = "{sampler}"')
    )
    make_plan(load_study(path, samples=2))  # the modules it imports (SALib, pandas) are not the plan's memory
    study = load_study(path, samples=samples)
    built: list[int] = []
    real = sampler_module.scenario_from_dict
    monkeypatch.setattr(sampler_module, "scenario_from_dict", lambda raw, source="": built.append(1) or real(raw, source))
    traced = sampler == "sobol"
    if traced:
        tracemalloc.start()
    try:
        plan = make_plan(study)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    rows, keys = len(plan.samples), len(study.vary)
    assert (rows, keys) == (MAX_ROWS, 14)
    assert built == [1]  # sample 0's scenario only (the old plan: 65 536)
    design = 8 * rows * keys  # bytes: one float64 per key and row (7.3 MB here)
    assert not traced or peak < 4 * design + (8 << 20), f"{peak / 1e6:.1f} MB"
    assert plan.samples[rows - 1].index == rows - 1 and len(built) == 1  # a sample's values: still no scenario


SLEEPY = '''
import time


class Sleepy:
    def __init__(self, period_s):
        pass

    def reset(self):
        pass

    def step(self, f_e, f_d):
        time.sleep(3600)
        return 0.0
'''


@pytest.mark.parametrize("where", [["run"], ["bench", "--jobs", "2"]], ids=["in-process", "worker"])
def test_run_timeout_stops_a_sleeping_plugin_and_the_others_go_on(tmp_path, capsys, monkeypatch, where):
    (tmp_path / "h28_sleepy.py").write_text(SLEEPY)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    code, err = cli(capsys, where[0], "onedof-constant", *where[1:], "--strategy", "h28_sleepy:Sleepy",
                     "--strategy", "io-ic", "--out", str(out), "--run-timeout", "0.5", *SHORT)  # fmt: skip
    assert code == 1, err
    by = {r["strategy"]: r for r in json.loads((out / "results.json").read_text())["runs"]}
    assert by["Sleepy"]["stop_reason"].startswith("strategy_error: timeout (the run went past --run-timeout 0.5 s")
    assert by["io-ic"]["metrics"]["stable"] is True and by["io-ic"]["stop_reason"] is None


def test_run_timeout_is_off_by_default_and_checked(capsys):
    from fuzzy_foaic.bench.records import RunSpec
    from fuzzy_foaic.cli import build_parser

    assert build_parser().parse_args(["run", "onedof-constant"]).run_timeout is None
    assert RunSpec.__dataclass_fields__["timeout_s"].default is None
    for bad in ("0", "-1", "nan", "1e9", "x"):
        with pytest.raises(SystemExit) as exc:
            main(["run", "onedof-constant", "--run-timeout", bad])
        assert exc.value.code == 2
        assert "--run-timeout" in one_error_line(capsys.readouterr().err)
    code, err = cli(capsys, "bench", "onedof-constant", "--engine", "batch", "--run-timeout", "5", *SHORT)
    assert code == 2 and "--run-timeout: not with --engine batch" in one_error_line(err)


# ----------------------------------------------------------------------------- a Ray address where nothing listens


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("command", ["study", "tune"])
def test_an_address_where_nothing_listens_is_one_line_after_the_bounded_wait(tmp_path, capsys, command):
    address = f"127.0.0.1:{_free_port()}"
    common = ["--executor", "ray", "--address", address, "--connect-timeout", "1", "--out", str(tmp_path / "o")]
    args = {
        "study": ["study", "onedof-paper-choices", "--samples", "2", *common],
        "tune": ["tune", "--strategy", "io-ic", "--train", "tuning/train", "--test", "tuning/test", "--budget", "2",
                 *common],
    }[command]  # fmt: skip
    code, err = cli(capsys, *args)
    assert code == 2
    assert one_error_line(err) == f"error: --address {address}: no Ray cluster answered within 1 s"
    assert not any((tmp_path / "o").glob("*.parquet")) and not (tmp_path / "o" / "tuning.json").exists()


def test_the_default_wait_is_30_s_and_a_listening_address_passes_at_once():
    import socket

    from fuzzy_foaic.cli import build_parser
    from fuzzy_foaic.study.cluster import host_port, wait_for_cluster

    assert build_parser().parse_args(["study", "x"]).connect_timeout == 30.0
    assert host_port("auto") is None and host_port("ray://h:10001") == ("h", 10001) and host_port("[::1]:6379") == ("::1", 6379)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        wait_for_cluster(f"127.0.0.1:{server.getsockname()[1]}", 30.0)  # returns: something answered


@pytest.mark.skipif(not LINUX, reason="POSIX signals")
def test_sigint_during_the_wait_exits_130_at_once(tmp_path):
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzy_foaic", "study", "onedof-paper-choices", "--samples", "2", "--executor", "ray",
         "--address", f"127.0.0.1:{_free_port()}", "--connect-timeout", "3600", "--out", str(out)],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    t0 = time.monotonic()
    while not out.exists() and time.monotonic() - t0 < SAFETY_S and proc.poll() is None:
        time.sleep(0.02)  # the folder is made just before the wait begins
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    try:  # the wait would last an hour: ending before the safety net is ending on the signal
        _, err = proc.communicate(timeout=SAFETY_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("the wait did not end on SIGINT")
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT): while waiting for --address" in err and "Traceback" not in err


# ----------------------------------------------------------------------------- BLAS threads per process

THREADS_PLUGIN = '''
import os
from pathlib import Path


class Probe:
    """Writes the thread variables its process saw (in the worker that builds it)."""

    def __init__(self, period_s):
        names = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
        seen = ",".join(os.environ.get(n, "unset") for n in names)
        Path(os.environ["H28_PROBE_DIR"], f"{os.getpid()}.txt").write_text(seen)

    def reset(self):
        pass

    def step(self, f_e, f_d):
        return 0.0
'''


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_every_simulating_process_has_its_share_of_blas_threads(tmp_path, jobs):
    """The CLI's processes (the parent running in-process, the pool's workers) start with the
    BLAS/OpenMP thread variables at their share of the cores (1 here), set before NumPy loads."""
    (tmp_path / "h28_threads.py").write_text(THREADS_PLUGIN)
    probe = tmp_path / "probe"
    probe.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env.update(H28_PROBE_DIR=str(probe), PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]))
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzy_foaic", "bench", "onedof-constant", "onedof-sine", "--strategy", "h28_threads:Probe",
         "--jobs", jobs, "--out", str(tmp_path / "out"), *SHORT],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=SAFETY_S,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    seen = {p.read_text() for p in probe.iterdir()}
    assert seen == {"1,1,1"}, seen


def test_a_thread_setting_of_the_users_is_kept(monkeypatch):
    from fuzzy_foaic import _threads

    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "3")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    env = _threads.thread_environment()
    assert "OPENBLAS_NUM_THREADS" not in env and env["OMP_NUM_THREADS"] == "1"
    for jobs in (1, 2, 8, 64):
        assert 1 <= _threads.share(jobs) <= max(1, _threads.cores() // jobs)


@pytest.mark.parametrize("address", [None, "127.0.0.1:6379"])
def test_ray_workers_get_the_thread_limit_in_their_environment(monkeypatch, address):
    """Ray's worker processes start with the thread variables set (``runtime_env``), for a local
    instance and for a joined cluster, in a study and in a tuning (``ray.init`` captured, not run)."""
    ray = pytest.importorskip("ray")
    from fuzzy_foaic.study.execute import StudyRunError, run_ray
    from fuzzy_foaic.tune.tuner import Executor

    seen = []

    def fake_init(**kwargs):
        seen.append(kwargs)
        raise RuntimeError("not started in this test")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", fake_init)
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    with pytest.raises(StudyRunError):
        run_ray([], 2, address, lambda rows: None)
    with pytest.raises(StudyRunError), Executor("ray", 2, address):
        pass
    assert len(seen) == 2
    for kwargs in seen:
        assert kwargs["runtime_env"]["env_vars"]["OPENBLAS_NUM_THREADS"] == "1"
        assert kwargs.get("address") == address
