"""Result files: ``results.json``, ``results.csv``, ``table.md``, each written atomically.

A file is written to a temporary name in the same folder (created with ``O_EXCL``, never
through a link), flushed and renamed over the old one, so a reader (or an interrupted bench)
never sees half a file, and a symbolic link planted at the target is replaced, not followed
(:func:`atomic_file`, which every file the commands write goes through). No temporary file
survives the command: SIGINT and SIGTERM wait while one is created or renamed, the command
removes its own on the way out (:func:`remove_temporaries`), and the next command on a folder
removes those a killed one left (:func:`lock_output`).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import hashlib
import io
import json
import math
import os
import platform
import re
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from importlib import metadata, resources
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no output lock
    fcntl = None

from .faults import signals_held
from .metrics import METRIC_NAMES

PACKAGES = (
    "fuzzy_foaic", "mujoco", "pin", "example-robot-data", "numpy", "scipy", "scikit-fuzzy", "networkx", "rerun-sdk",
    "mujoco-warp", "warp-lang",  # the warp backend (an extra: None where not installed)
)  # fmt: skip
LOCK_NAME = "requirements.lock"
"""The lock of the tested versions, shipped with the package (a link to the repository's in a checkout)."""


RESULT_FILES = ("results.json", "results.csv", "table.md")
LOCK_FILE = ".fuzzy-foaic.lock"
"""The lock file a command holds in its output folder while it writes there."""


class OutputError(OSError):
    """The output folder cannot be written (or another command is writing it)."""


def probe_writable(folder: Path, option: str, create: bool = True) -> Path:
    """Prove a file can be written in ``folder`` (created if ``create``), before any run starts;
    else an :class:`OutputError` naming the option (``--out DIR``, ``--rerun FILE``) and the reason."""
    try:
        if create:
            folder.mkdir(parents=True, exist_ok=True)
        elif not folder.is_dir():
            raise OSError(f"folder {folder} does not exist")
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-", delete=True):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OutputError(f"{option}: cannot write there ({reason})") from None
    return folder


def ensure_writable(out_dir: Path, names: tuple[str, ...] = RESULT_FILES, option: str = "--out") -> Path:
    """Create ``out_dir`` and prove the files ``names`` can be written there, before any run
    starts (:func:`check_output_path` for the folder and each file, then a probe file)."""
    check_output_path(out_dir, f"{option} {out_dir}", folder=True)
    probe_writable(out_dir, f"{option} {out_dir}")
    for name in names:
        check_output_path(out_dir / name, f"{option} {out_dir}")
    return out_dir


def _limits(path: Path) -> tuple[int, int]:
    """The file system's longest name and path [bytes] where ``path`` would be (255, 4096 unknown)."""
    where = path.absolute().parent
    while where != where.parent and not os.path.isdir(where):  # isdir: False, never an error
        where = where.parent
    out = []
    for key, default in (("PC_NAME_MAX", 255), ("PC_PATH_MAX", 4096)):
        try:
            out.append(int(os.pathconf(where, key)))
        except (OSError, ValueError, AttributeError):
            out.append(default)
    return out[0], out[1]


def check_output_path(path: Path, option: str, folder: bool = False) -> None:
    """Refuse, before any run, an output path whose names are longer than the file system allows,
    or that is of the wrong type: a file where a folder is to be made (``folder``), a folder or a
    pipe or device where a file is to be written (a link there is fine: it is replaced). An
    :class:`OutputError` naming ``option``."""
    if "\x00" in str(path):
        raise OutputError(f"{option}: the path holds a NUL character")
    name_max, path_max = _limits(path)
    for part in path.absolute().parts:
        size = len(os.fsencode(part))
        if size > name_max:
            shown = part if len(part) <= 40 else part[:37] + "..."
            raise OutputError(
                f"{option}: the name {shown!r} is {size} bytes long; the file system allows at most {name_max}"
            )
    size = len(os.fsencode(str(path.absolute())))
    if size >= path_max:
        raise OutputError(f"{option}: the path is {size} bytes long; the file system allows less than {path_max}")
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"{option}: cannot use {path} ({exc.strerror or exc})") from None
    if folder:
        if not stat.S_ISDIR(mode) and not (stat.S_ISLNK(mode) and path.is_dir()):
            raise OutputError(f"{option}: {path} exists and is not a folder")
    elif stat.S_ISDIR(mode):
        raise OutputError(f"{option}: {path} is a folder, where a file is to be written")
    elif not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
        raise OutputError(f"{option}: {path} is not a regular file (a pipe or device), where a file is to be written")


@contextlib.contextmanager
def lock_output(folder: Path, option: str = "--out") -> Iterator[Path]:
    """Hold ``folder``'s lock (:data:`LOCK_FILE`, ``flock``) while the block writes there; a second
    command on the same folder is refused at once with an :class:`OutputError` naming it. The
    lock goes with the process (exit, crash or kill); the file stays, empty of meaning. A lock
    path that is a symbolic link or not a regular file is refused (opened with ``O_NOFOLLOW``:
    nothing outside the folder is written). Once held, the temporary files a killed command
    left in the folder are removed (:func:`remove_stale`)."""
    if fcntl is None:
        yield folder
        return
    path = folder / LOCK_FILE
    refused = (
        f"{option} {folder}: the lock file {path} is a symbolic link or not a regular file; "
        "remove it (a command writes only a regular file of its own there)"
    )
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        if os.path.islink(path):
            raise OutputError(refused)
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        if exc.errno == errno.ELOOP:
            raise OutputError(refused) from None
        raise OutputError(f"{option} {folder}: cannot create the lock file {path} ({exc.strerror or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OutputError(refused)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            other = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
            who = f" (pid {other})" if other.isdigit() else ""
            raise OutputError(
                f"{option} {folder}: another fuzzy-foaic command{who} is writing this folder; "
                f"wait for it to end or choose another {option}"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        remove_stale(folder)
        yield folder
    finally:
        os.close(fd)


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_TEMPORARY = re.compile(r"^\.(.+)\.[A-Za-z0-9_]{8}\.tmp$|^\.probe-[A-Za-z0-9_]{8}$")
"""The names of this package's temporary files (:func:`temporary_beside`, the write probe)."""

_PENDING: set[str] = set()
"""This process's temporary files not yet renamed or removed."""


def remove_stale(folder: Path) -> list[str]:
    """Remove the temporary files (:data:`_TEMPORARY`) a killed command left in ``folder`` (the
    caller holds its lock); returns their names. Folders and unreadable entries are left."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if _TEMPORARY.match(entry.name) and os.path.join(folder, entry.name) not in _PENDING:
            with contextlib.suppress(OSError):
                if not entry.is_dir(follow_symlinks=False):
                    os.unlink(entry.path)
                    removed.append(entry.name)
    return removed


def remove_temporaries() -> None:
    """Remove every temporary file this process created and has not renamed (the CLI's way out)."""
    with signals_held():
        for tmp in list(_PENDING):
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            _PENDING.discard(tmp)


def temporary_beside(path: Path) -> tuple[int, str]:
    """A temporary file in ``path``'s folder (for an atomic rename), with the usual permissions:
    created with ``O_EXCL | O_NOFOLLOW`` (``mkstemp``), recorded for :func:`remove_temporaries`."""
    with signals_held():  # the name cut to 60 characters: the temporary's fits wherever the target's does
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:60]}.", suffix=".tmp")
        _PENDING.add(tmp)
    os.fchmod(fd, _umask_mode())  # mkstemp makes it private
    return fd, tmp


def _discard(tmp: str) -> None:
    with signals_held():
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        _PENDING.discard(tmp)


def commit(tmp: str, path: Path) -> None:
    """Rename ``tmp`` over ``path`` (a link there is replaced, not followed)."""
    with signals_held():
        os.replace(tmp, path)
        _PENDING.discard(tmp)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[str]:
    """A temporary path beside ``path`` for a writer that takes a file name (Rerun): renamed over
    ``path`` when the block ends, removed when it raises."""
    fd, tmp = temporary_beside(path)
    try:
        os.close(fd)
        yield tmp
        commit(tmp, path)
    except BaseException:
        _discard(tmp)
        raise


@contextlib.contextmanager
def atomic_file(path: Path, mode: str = "w") -> Iterator:
    """``path`` written atomically: the block writes the yielded file object (``mode`` ``"w"``
    text, ``"wb"`` bytes), which is flushed, synced and renamed over ``path`` when it ends."""
    fd, tmp = temporary_beside(path)
    try:
        text = "b" not in mode
        with os.fdopen(fd, mode, **({"encoding": "utf-8", "newline": ""} if text else {})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        commit(tmp, path)
    except BaseException:
        _discard(tmp)
        raise


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and a rename."""
    with atomic_file(path) as fh:
        fh.write(text)


def save_figure_atomic(fig, path: Path, **kwargs) -> None:
    """A matplotlib figure as PNG at ``path``, atomically (``kwargs`` go to ``savefig``)."""
    with atomic_file(path, "wb") as fh:
        fig.savefig(fh, format="png", **kwargs)


def environment_metadata() -> dict:
    """Versions of what ran, and the lock of what was tested (``requirements.lock``)."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    lock_lines: list[str] = []
    lock_sha = None
    lock_file = Path(str(resources.files("fuzzy_foaic").joinpath(LOCK_NAME)))
    if lock_file.is_file():
        text = lock_file.read_text()
        lock_sha = hashlib.sha256(text.encode()).hexdigest()
        lock_lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": versions,
        "lock": {"file": LOCK_NAME, "sha256": lock_sha, "pins": lock_lines},
        "git": git_revision(),
    }


def git_revision() -> dict | None:
    """The commit (and whether the tree has changes) when the package runs from a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        top = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--show-toplevel", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.split()  # fmt: skip
        if len(top) != 2:
            return None
        # the package's own file must be tracked there (not a copy installed inside a checkout)
        subprocess.run(
            ["git", "-C", str(here), "ls-files", "--error-unmatch", Path(__file__).name],
            capture_output=True, timeout=5, check=True,
        )  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", top[0], "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": top[1], "dirty": bool(dirty)}


SOURCE_SUFFIXES = (".py", ".xml", ".toml", ".md", ".lock", ".stl", ".obj")


def source_digest() -> str:
    """sha256 of the code that runs: every file of the installed ``fuzzy_foaic`` package (its
    modules, models, scenarios and lock), by relative path and content. Equal digests mean the same
    code and the same shipped inputs, in a checkout (committed or not) and in a wheel alike."""
    root = Path(str(resources.files("fuzzy_foaic"))).resolve()
    files = []
    for folder, dirs, names in os.walk(root, followlinks=True):  # models/ and scenarios/ are links in a checkout
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        files += [Path(folder) / n for n in names if Path(n).suffix in SOURCE_SUFFIXES]
    h = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.relative_to(root).as_posix()):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def format_value(value, digits: int = 4) -> str:
    """One cell of a table: ``-`` for none, ``yes``/``NO``, floats to ``digits`` significant digits."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf"
        return f"{value:.{digits}g}"
    return str(value)


LOST_MARK = "†"
"""Marks, in every metrics table, a run that lost contact in its tracking stage (``contact_lost_s > 0``)."""
LOST_NOTE = f"{LOST_MARK} lost contact in the tracking stage (contact_lost_s > 0)"


def lost_contact(metrics: dict) -> bool:
    """Whether a run's ``metrics`` show any contact loss in the tracking stage."""
    lost = metrics.get("contact_lost_s")
    return isinstance(lost, (int, float)) and not isinstance(lost, bool) and lost > 0.0


def metrics_table(rows: list[tuple[str, dict]], names: tuple[str, ...] = METRIC_NAMES, digits: int = 4) -> str:
    """A Markdown table: one row per ``(label, metrics)``, the metrics ``names`` as columns; a run
    with any contact loss in its tracking stage is marked :data:`LOST_MARK`, explained under the table."""
    lines = ["| strategy | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    marked = False
    for label, metrics in rows:
        mark = f" {LOST_MARK}" if lost_contact(metrics) else ""
        marked = marked or bool(mark)
        lines.append(f"| {label}{mark} | " + " | ".join(format_value(metrics.get(m), digits) for m in names) + " |")
    if marked:
        lines += ["", LOST_NOTE]
    return "\n".join(lines) + "\n"


def markdown_tables(records: list[dict]) -> str:
    """One Markdown table per scenario (strategies as rows, the metrics as columns), grouped by
    plant (the 1-DOF slider, then each arm) under a heading of its own."""
    out = []
    plants = list(dict.fromkeys(r.get("plant", "") for r in records))
    for plant in plants:
        if len(plants) > 1 or plant:
            out.append(f"## {plant}\n")
        in_plant = [r for r in records if r.get("plant", "") == plant]
        for scenario in dict.fromkeys(r["scenario"] for r in in_plant):
            rows = [r for r in in_plant if r["scenario"] == scenario]
            out.append(f"### {scenario}\n")
            desc = table_caption(rows[0])
            if desc:
                out.append(f"{desc}\n")
            out.append(metrics_table([(r["label"], r["metrics"]) for r in rows]))
    return "\n".join(out)


def table_caption(record: dict) -> str:
    """The line under a scenario's heading: the file's description. After ``--set`` overrides of
    what a description speaks of (force, surface, plant, strategy), the overrides and the desired
    force they give instead, since the file's description may no longer hold; after others
    (timing, sensor, seed), the description followed by the overrides."""
    overrides = record.get("overrides") or {}
    desc = record.get("description") or ""
    if not overrides:
        return desc
    changed = "with --set " + ", ".join(f"{k}={_toml_value(v)}" for k, v in overrides.items())
    if desc and all(k.split(".")[0] in _UNDESCRIBED for k in overrides):
        return f"{desc} ({changed})"
    params = record.get("scenario_parameters") or {}
    force, timing = params.get("force"), params.get("timing")
    what = f": {desired_force_text(force, timing['contact_stage_s'])}" if force and timing else ""
    return f"{changed}{what}"


_UNDESCRIBED = ("timing", "sensor", "scenario", "path")
"""Tables a scenario's description does not speak of."""


def desired_force_text(force: dict, contact_stage_s: float) -> str:
    """``f_d(t)`` in words, from the ``[force]`` table's values (e.g. ``f_d = 10 N, then 10 + 3 sin(2 pi 0.5 (t - 1)) N``)."""
    m, tc = force["magnitude_n"], contact_stage_s
    head = f"f_d = {m:g} N"
    if force["profile"] == "slope":
        return f"{head}, then {m:g} + {force['slope_n_per_s']:g} (t - {tc:g}) N"
    if force["profile"] == "sine":
        return f"{head}, then {m:g} + {force['sine_amplitude_n']:g} sin(2 pi {force['sine_frequency_hz']:g} (t - {tc:g})) N"
    return head


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return v
    return format_value(v, 6) if isinstance(v, float) else str(v)


def csv_text(records: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["plant", "scenario", "strategy", "label", *METRIC_NAMES])
    for r in records:
        row = [r.get("plant", ""), r["scenario"], r["strategy"], r["label"]]
        row += ["" if r["metrics"][m] is None else r["metrics"][m] for m in METRIC_NAMES]
        writer.writerow(row)
    return buf.getvalue()


def incomplete_note(records: list[dict], meta: dict) -> str | None:
    """The line an incomplete bench's files carry (``meta["complete"]`` false: interrupted, or
    still running), or ``None`` for a complete one."""
    if meta.get("complete", True):
        return None
    planned = meta.get("planned_runs")
    of = f" of {planned} planned" if planned is not None else ""
    why = f"; stopped by {meta['stopped_by']}" if meta.get("stopped_by") else ""
    return f"INCOMPLETE: {len(records)}{of} runs finished (complete: false{why})"


def write_results(out_dir: Path, records: list[dict], meta: dict) -> None:
    """Write the three result files for the runs finished so far. An incomplete bench's
    ``table.md`` opens with a caption line and its ``results.csv`` with a ``#`` comment line
    saying so (:func:`incomplete_note`), as ``results.json`` says ``complete: false``."""
    doc = {"metadata": meta, "runs": records}
    note = incomplete_note(records, meta)
    write_atomic(out_dir / "results.json", json.dumps(doc, indent=2, allow_nan=True) + "\n")
    write_atomic(out_dir / "results.csv", (f"# {note}\n" if note else "") + csv_text(records))
    write_atomic(out_dir / "table.md", (f"**{note}**\n\n" if note else "") + markdown_tables(records))
