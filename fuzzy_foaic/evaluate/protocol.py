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
from ..scenario import ScenarioError
from ..scenario.schema import extends_chain, read_toml

PROTOCOLS = "protocols"
"""The folder of the shipped protocols, in ``scenarios/``."""
MAX_TRIALS = 10_000
MAX_BATCH = 256
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
_VERSION = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,31}")
SCORE_METRICS = ("rms_error_pct", "overshoot_pct", "overshoot_settled_pct", "settling_time_s", "max_error_pct", "rms_error_n",
                 "max_abs_error_n", "peak_force_n", "contact_lost_s")
"""The metrics a protocol may score (lower is better for all of them)."""

_ALLOWED = {
    "protocol": ("name", "version", "description", "seed"),
    "tuning": ("train", "budget", "batch", "startup_trials", "objective"),
    "test": ("study",),
    "score": ("metrics", "rank_by"),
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
    study: Path
    metrics: tuple[str, ...]
    rank_by: str
    path: Path

    def settings_doc(self) -> dict:
        """The protocol's design as plain JSON (relative file names), for the results."""
        return {
            "tuning": {"train": [_rel(p, self.path) for p in self.train], "budget": self.budget,
                       "batch": self.batch, "startup_trials": self.startup_trials, "seed": self.seed,
                       "objective": self.objective},
            "test": {"study": _rel(self.study, self.path)},
            "score": {"metrics": list(self.metrics), "rank_by": self.rank_by},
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
    study = _file("test.study", test.get("study"), base)
    if study in train_paths:
        raise ScenarioError("test.study: also in tuning.train; the test set must be held out")
    metrics = score.get("metrics", ["rms_error_pct", "overshoot_pct", "settling_time_s", "max_error_pct"])
    if (not isinstance(metrics, list) or not metrics or len(set(map(str, metrics))) != len(metrics)
            or any(m not in SCORE_METRICS for m in metrics)):
        raise ScenarioError(f"score.metrics = {metrics!r}: expected distinct names among {', '.join(SCORE_METRICS)}")
    rank_by = score.get("rank_by", metrics[0])
    if rank_by not in metrics:
        raise ScenarioError(f"score.rank_by = {rank_by!r}: expected one of score.metrics ({', '.join(metrics)})")
    return Protocol(name, version, description, seed, train_paths, budget, batch, startup, objective, study,
                    tuple(metrics), rank_by, path)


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
    for f in (*protocol.train, protocol.study):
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


def short(ident: dict) -> str:
    """``smoke v1 (hash 0123456789ab)``: a protocol identity in one phrase."""
    return f"{ident['name']} v{ident['version']} (hash {ident['hash'][:12]})"
