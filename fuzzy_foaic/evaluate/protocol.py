"""Protocol files: ``scenarios/protocols/<name>.toml`` read and validated, and the protocol's
identity (name, version, the sha256 of every file it reads, a digest of the package's code).

.. code-block:: toml

    [protocol]
    name = "smoke"
    version = "1"
    description = "one line"
    seed = 0                     # the tuning sampler's seed

    [tuning]
    train = ["smoke/train-constant.toml"]   # scenario files, relative to this file
    budget = 4                   # Optuna trials per strategy (trial 0: its defaults)
    batch = 4
    startup_trials = 4
    objective = "rms_error_pct + 0.5 * overshoot_pct"

    [test]
    study = "smoke/test.toml"    # a study file (scenario + [study] + [study.vary]), held out
    # or one study per part of the task, scored per part and pooled (v2: one per arm):
    # studies = { puma560 = "v2/test-puma560.toml", ur5 = "v2/test-ur5.toml" }

    [score]
    metrics = ["rms_error_pct", "overshoot_pct", "settling_time_s", "max_error_pct"]
    rank_by = "rms_error_pct"

Errors are one :class:`~fuzzy_foaic.scenario.ScenarioError` line naming the key and what is allowed.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..assets import scenarios_dir
from ..bench.metrics import SCORES
from ..scenario import ScenarioError
from ..scenario.schema import extends_chain, read_toml

PROTOCOLS = "protocols"
"""The folder of the shipped protocols, in ``scenarios/``."""
MAX_TRIALS = 10_000
MAX_BATCH = 256
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
_VERSION = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,31}")
SCORE_METRICS = SCORES
"""The metrics a protocol may score (lower is better for all of them)."""

_ALLOWED = {
    "protocol": ("name", "version", "description", "seed"),
    "tuning": ("train", "budget", "batch", "startup_trials", "objective"),
    "test": ("study", "studies"),
    "score": ("metrics", "rank_by", "guard_trip_fails"),
}


@dataclass(frozen=True)
class Protocol:
    """A validated protocol and where its files are."""

    name: str
    version: str
    description: str
    seed: int
    train: tuple[Path, ...]
    budget: int
    batch: int
    startup_trials: int
    objective: str
    tests: tuple[tuple[str, Path], ...]
    """The held-out studies by part (``("", path)`` alone for ``test.study``; ``test.studies``: by its names)."""
    metrics: tuple[str, ...]
    rank_by: str
    path: Path
    guard_trip_fails: bool = False
    """``score.guard_trip_fails``: a test run whose force guard tripped counts as failed (v2: a polishing
    cell stops on a guard trip)."""

    @property
    def parts(self) -> list[str]:
        """The parts the test set is scored by (``test.studies``' names); empty for one ``test.study``."""
        return [] if len(self.tests) == 1 and not self.tests[0][0] else [n for n, _ in self.tests]

    @property
    def study(self) -> Path:
        """The one held-out study (``test.study``; the first part's with ``test.studies``)."""
        return self.tests[0][1]

    def settings_doc(self) -> dict:
        """The protocol's design as plain JSON (relative file names), for the results."""
        return {
            "tuning": {"train": [_rel(p, self.path) for p in self.train], "budget": self.budget,
                       "batch": self.batch, "startup_trials": self.startup_trials, "seed": self.seed,
                       "objective": self.objective},
            "test": ({"studies": {n: _rel(f, self.path) for n, f in self.tests}} if self.parts
                     else {"study": _rel(self.study, self.path)}),
            "score": {"metrics": list(self.metrics), "rank_by": self.rank_by,
                      **({"guard_trip_fails": True} if self.guard_trip_fails else {})},
        }


def protocol_path(name: str) -> Path:
    """A protocol file: a path, or a shipped protocol's name (``v1``, ``smoke``, ``smoke.toml``)."""
    p = Path(name)
    if p.is_file():
        return p
    stem = p.name[:-5] if p.name.endswith(".toml") else p.name
    shipped = scenarios_dir() / PROTOCOLS / f"{stem}.toml"
    if len(p.parts) == 1 and shipped.is_file():
        return shipped
    known = ", ".join(shipped_protocols()) or "none"
    raise ScenarioError(f"--protocol {name}: no such protocol file or shipped protocol (shipped: {known})")


def shipped_protocols() -> list[str]:
    """The names of the shipped protocols."""
    return sorted(p.stem for p in (scenarios_dir() / PROTOCOLS).glob("*.toml"))


def _rel(p: Path, protocol_file: Path) -> str:
    return Path(os.path.relpath(p.resolve(), protocol_file.resolve().parent)).as_posix()


def _table(data: dict, name: str, required: bool = True) -> dict:
    t = data.get(name)
    if t is None:
        if required:
            raise ScenarioError(f"[{name}]: required table missing from the protocol file")
        return {}
    if not isinstance(t, dict):
        raise ScenarioError(f"{name}: expected a table")
    for key in t:
        if key not in _ALLOWED[name]:
            raise ScenarioError(f"{name}.{key}: unknown key; allowed: {', '.join(_ALLOWED[name])}")
    return t


def _whole(where: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ScenarioError(f"{where} = {v!r} is out of range: allowed whole numbers in [{lo}, {hi}]")
    return v


def _file(where: str, v: Any, base: Path) -> Path:
    if not isinstance(v, str) or not v:
        raise ScenarioError(f"{where}: expected a file name (a string, relative to the protocol file)")
    p = (base / v).resolve()
    if not p.is_file():
        raise ScenarioError(f"{where} = {v!r}: no such file ({p})")
    return p


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate a protocol file (the scenario reader's bounds: size, nesting, strings)."""
    from ..tune.objective import parse_objective

    path = Path(path)
    data = read_toml(path)
    for key in data:
        if key not in _ALLOWED:
            raise ScenarioError(f"[{key}]: unknown table; allowed: {', '.join(_ALLOWED)}")
    head, tuning, test, score = (_table(data, n) for n in ("protocol", "tuning", "test", "score"))
    name = head.get("name")
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
        raise ScenarioError(f"protocol.name = {name!r}: expected at most 64 letters, digits, '_', '.', '+' or '-', "
                            "starting with a letter or digit")
    version = head.get("version")
    if not isinstance(version, str) or not _VERSION.fullmatch(version):
        raise ScenarioError(f"protocol.version = {version!r}: expected a string of at most 32 letters, digits, "
                            "'_', '.', '+' or '-' (e.g. \"1\")")
    description = head.get("description", "")
    if not isinstance(description, str) or "\n" in description or len(description) > 500:
        raise ScenarioError("protocol.description: expected one line of at most 500 characters")
    seed = _whole("protocol.seed", head.get("seed", 0), 0, 2**32 - 1)
    base = path.resolve().parent
    train = tuning.get("train")
    if not isinstance(train, list) or not train:
        raise ScenarioError("tuning.train: expected a non-empty list of scenario files (relative to the protocol)")
    train_paths = tuple(_file(f"tuning.train[{i}]", v, base) for i, v in enumerate(train))
    if len(set(train_paths)) != len(train_paths):
        raise ScenarioError("tuning.train: a file is listed twice")
    budget = _whole("tuning.budget", tuning.get("budget"), 1, MAX_TRIALS)
    batch = _whole("tuning.batch", tuning.get("batch", 4), 1, MAX_BATCH)
    startup = _whole("tuning.startup_trials", tuning.get("startup_trials", 10), 1, MAX_TRIALS)
    objective = tuning.get("objective", "rms_error_pct + 0.5 * overshoot_pct")
    if not isinstance(objective, str):
        raise ScenarioError("tuning.objective: expected a string such as \"rms_error_pct + 0.5 * overshoot_pct\"")
    try:
        objective = parse_objective(objective).text
    except ScenarioError as exc:
        raise ScenarioError(f"tuning.objective: {str(exc).replace('--objective ', '')}") from None
    tests = _tests(test, base, train_paths)
    metrics = score.get("metrics", ["rms_error_pct", "overshoot_pct", "settling_time_s", "max_error_pct"])
    if (not isinstance(metrics, list) or not metrics or len(set(map(str, metrics))) != len(metrics)
            or any(m not in SCORE_METRICS for m in metrics)):
        raise ScenarioError(f"score.metrics = {metrics!r}: expected distinct names among {', '.join(SCORE_METRICS)}")
    rank_by = score.get("rank_by", metrics[0])
    if rank_by not in metrics:
        raise ScenarioError(f"score.rank_by = {rank_by!r}: expected one of score.metrics ({', '.join(metrics)})")
    guard_trip_fails = score.get("guard_trip_fails", False)
    if not isinstance(guard_trip_fails, bool):
        raise ScenarioError(f"score.guard_trip_fails = {guard_trip_fails!r}: expected true or false")
    return Protocol(name, version, description, seed, train_paths, budget, batch, startup, objective, tests,
                    tuple(metrics), rank_by, path, guard_trip_fails)


def _tests(test: dict, base: Path, train: tuple[Path, ...]) -> tuple[tuple[str, Path], ...]:
    """``test.study`` (one study) or ``test.studies`` (a table of part names to study files)."""
    if ("study" in test) == ("studies" in test):
        raise ScenarioError("[test]: give either study (one study file) or studies (a table: part name = file)")
    if "study" in test:
        out = (("", _file("test.study", test["study"], base)),)
    else:
        table = test["studies"]
        if not isinstance(table, dict) or not table:
            raise ScenarioError('test.studies: expected a table of part names to study files, e.g. { ur5 = "v2/test-ur5.toml" }')
        for part in table:
            if not _NAME.fullmatch(part):
                raise ScenarioError(f"test.studies.{part}: expected a part name of letters, digits, '_', '.', '+' or '-'")
        out = tuple((part, _file(f"test.studies.{part}", f, base)) for part, f in table.items())
        if len({f for _, f in out}) != len(out):
            raise ScenarioError("test.studies: a file is listed twice")
    for part, f in out:
        if f in train:
            where = f"test.studies.{part}" if part else "test.study"
            raise ScenarioError(f"{where}: also in tuning.train; the test set must be held out")
    return out


# ----------------------------------------------------------------------------- identity


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _chain(path: Path) -> list[Path]:
    """A scenario or study file and every file its ``scenario.extends`` chain reads (a path or a
    shipped scenario's or study's name, resolved as the scenario reader resolves it)."""
    return extends_chain(path)


def files_read(protocol: Protocol) -> list[Path]:
    """Every file the protocol reads: itself, the training scenarios and the study, with their
    ``extends`` chains (each once, in order of first reading)."""
    out: list[Path] = [protocol.path.resolve()]
    for f in (*protocol.train, *(f for _, f in protocol.tests)):
        for p in _chain(f):
            if p not in out:
                out.append(p)
    return out


def _file_key(p: Path, protocol_file: Path) -> str:
    """A file's name in the identity: its path relative to the protocol file; a shipped scenario or
    study that a protocol outside the package reaches (by name: ``extends = "onedof-constant"``)
    by its path in the shipped folder, ``shipped:onedof-constant.toml``, the same wherever the
    package is installed."""
    shipped = scenarios_dir().resolve()
    p = p.resolve()
    if p.is_relative_to(shipped) and not protocol_file.resolve().is_relative_to(shipped):
        return f"shipped:{p.relative_to(shipped).as_posix()}"
    return _rel(p, protocol_file)


def code_digest() -> dict:
    """The code's digest: :func:`fuzzy_foaic.bench.results.source_digest`, the sha256 of every file
    of the installed package (modules, models, shipped scenarios, the lock) by relative path and
    content; the same for a checkout, an editable install and a wheel of the same code (no git)."""
    from ..bench.results import source_digest

    return {"sha256": source_digest(),
            "of": "every file of the installed fuzzy_foaic package (modules, models, scenarios, lock)"}


def identity(protocol: Protocol, code: dict | None = None) -> dict:
    """The protocol's identity: name, version, the sha256 of each file it reads (by its path
    relative to the protocol file), the code digest, and ``hash``: the sha256 of all of these."""
    files = {_file_key(p, protocol.path): _sha256(p) for p in files_read(protocol)}
    doc = {"name": protocol.name, "version": protocol.version, "files": files,
           "code": code if code is not None else code_digest()}
    doc["hash"] = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    return doc


def label(ident: dict) -> str:
    """A protocol by name and version, each shown once: ``smoke v1``, but ``v1`` (not ``v1 v1``)
    for a protocol whose name already is its version."""
    name, version = ident["name"], str(ident["version"])
    return name if name in (version, f"v{version}") else f"{name} v{version}"


def short(ident: dict) -> str:
    """``smoke v1 (hash 0123456789ab)``: a protocol identity in one phrase (:func:`label`)."""
    return f"{label(ident)} (hash {ident['hash'][:12]})"
