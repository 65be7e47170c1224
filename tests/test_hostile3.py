"""Hostile input, third round (issue 28): each numbered case of the issue, reproduced and shown handled.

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
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzy_foaic.bench.results import LOCK_FILE, atomic_file, remove_temporaries, save_figure_atomic
from fuzzy_foaic.cli import main

ROOT = Path(__file__).resolve().parent.parent
LINUX = sys.platform.startswith("linux")
SHORT = ["--set", "timing.duration_s=0.3", "--set", "timing.contact_stage_s=0.1"]
"""A 1-DOF run of 75 periods: about 0.05 s."""


def _one_error_line(err: str) -> str:
    err = err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err, err
    return err


def _cli(capsys, *args) -> tuple[int, str]:
    code = main(list(args))
    return code, capsys.readouterr().err


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp") or p.name.startswith(".probe-"))


# ----------------------------------------------------------------------------- 1: links and locks


@pytest.mark.skipif(not LINUX, reason="O_NOFOLLOW, FIFOs")
def test_1_a_planted_lock_symlink_is_refused_and_its_target_untouched(tmp_path, capsys):
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    victim.write_text("precious\n")
    (out / LOCK_FILE).symlink_to(victim)
    code, err = _cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 2
    assert "is a symbolic link or not a regular file" in _one_error_line(err)
    assert victim.read_text() == "precious\n"
    assert not (out / "results.json").exists()


@pytest.mark.skipif(not LINUX, reason="O_NOFOLLOW, FIFOs")
@pytest.mark.parametrize("kind", ["fifo", "folder", "dangling"])
def test_1_a_non_regular_lock_is_refused(tmp_path, capsys, kind):
    out = tmp_path / "out"
    out.mkdir()
    lock = out / LOCK_FILE
    if kind == "fifo":
        os.mkfifo(lock)
    elif kind == "folder":
        lock.mkdir()
    else:
        lock.symlink_to(tmp_path / "nowhere")
    code, err = _cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 2
    assert "lock file" in _one_error_line(err)
    assert not (tmp_path / "nowhere").exists()


def test_1_links_at_every_written_file_are_replaced_not_followed(tmp_path, capsys):
    out, outside = tmp_path / "out", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    names = ["results.json", "results.csv", "table.md"]
    for name in names:
        (outside / name).write_text("precious\n")
        (out / name).symlink_to(outside / name)
    code, _ = _cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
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


def test_1_temporaries_are_created_exclusively_in_the_target_folder(tmp_path, monkeypatch):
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


# ----------------------------------------------------------------------------- 2: no temporary survives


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
def test_2_no_temporary_file_survives_sigint_at_20_random_instants(tmp_path, capsys):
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


def test_2_temporaries_interrupted_mid_write_are_removed_on_the_way_out(tmp_path):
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


def test_2_a_stale_temporary_from_a_killed_command_is_removed_by_the_next(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    stale = [".results.csv.k3j_9xq2.tmp", ".study.parquet.abcdefgh.tmp", ".probe-zz1234ab"]
    for name in stale:
        (out / name).write_text("left by SIGKILL")
    (out / "mine.tmp").write_text("not ours")
    code, _ = _cli(capsys, "run", "onedof-constant", "--strategy", "io-ic", "--out", str(out), *SHORT)
    assert code == 0
    assert _temporaries(out) == ["mine.tmp"]


@pytest.mark.skipif(not LINUX, reason="POSIX signals")
def test_2_a_real_process_interrupted_mid_bench_leaves_no_temporary(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzy_foaic", "bench", "onedof-constant", "--jobs", "1", "--out", str(out),
         "--set", "timing.duration_s=0.5", "--set", "timing.contact_stage_s=0.1"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    t0 = time.monotonic()
    while not (out / "results.json").exists() and time.monotonic() - t0 < 120 and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, 130), err
    assert _temporaries(out) == []


# ----------------------------------------------------------------------------- 4: a plug-in that fails to import

BROKEN_MODULES = {
    "h28_raises": ("x = 1 / 0\n", "ZeroDivisionError: division by zero"),
    "h28_syntax": ("def f(:\n", "SyntaxError: "),
    "h28_exits": ("import sys\nsys.exit(7)\n", "SystemExit: 7"),
    "h28_exits_quietly": ("import sys\nsys.exit()\n", "SystemExit: (no message)"),
}


@pytest.mark.parametrize("module", sorted(BROKEN_MODULES))
def test_4_a_plugin_that_fails_to_import_is_one_line_before_any_run(tmp_path, capsys, monkeypatch, module):
    source, what = BROKEN_MODULES[module]
    (tmp_path / f"{module}.py").write_text(source)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    code, err = _cli(capsys, "bench", "onedof-constant", "--strategy", "io-ic", "--strategy", f"{module}:Attr",
                     "--out", str(out), *SHORT)  # fmt: skip
    assert code == 2
    line = _one_error_line(err)
    assert line.startswith(f"error: --strategy {module}:Attr: cannot import {module}: {what}"), line
    assert not (out / "results.json").exists()  # before any run
    # --debug adds the module's own traceback, then the same line
    code, err = _cli(capsys, "bench", "onedof-constant", "--strategy", f"{module}:Attr", "--out", str(out), "--debug")
    assert code == 2 and "Traceback" in err and err.strip().splitlines()[-1] == line
    assert f"{module}.py" in err


@pytest.mark.parametrize("spec", ["../../etc/passwd:A", "/etc/passwd:A", ".rel:A", "a..b:A", "a/b:A", "a\x00b:A"])
def test_4_a_path_as_module_name_is_one_line(capsys, spec):
    code, err = _cli(capsys, "run", "onedof-constant", "--strategy", spec, *SHORT)
    assert code == 2
    module = spec.rpartition(":")[0]
    assert _one_error_line(err).startswith(f"error: --strategy {spec}: cannot import {module}: ValueError: not a module name")


def test_4_study_and_tune_say_the_same(tmp_path, capsys, monkeypatch):
    (tmp_path / "h28_exits2.py").write_text("import sys\nsys.exit(7)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    expected = "error: --strategy h28_exits2:A: cannot import h28_exits2: SystemExit: 7"
    code, err = _cli(capsys, "study", "onedof-paper-choices", "--strategy", "h28_exits2:A", "--samples", "2",
                     "--out", str(tmp_path / "s"))  # fmt: skip
    assert code == 2 and _one_error_line(err) == expected
    code, err = _cli(capsys, "tune", "--strategy", "h28_exits2:A", "--train", "tuning/train", "--test", "tuning/test",
                     "--budget", "2", "--out", str(tmp_path / "t"))  # fmt: skip
    assert code == 2 and _one_error_line(err) == expected
    assert not (tmp_path / "s" / "study.parquet").exists()


_spec_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=24)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_spec_text, _spec_text, st.sampled_from(["zzq", "zzq.", "", "."]))
def test_4_fuzz_plugin_specs_resolve_or_fail_in_one_line(module, attr, prefix):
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
