"""A scenario by name or path: the shipped scenarios, their names, close matches for a misspelling."""

from __future__ import annotations

import difflib
from pathlib import Path

from ..assets import scenarios_dir
from ..scenario import ScenarioError, check_input_path


def default_scenarios() -> list[Path]:
    """Every scenario file directly in ``scenarios/`` (sweeps live in ``scenarios/sweeps/``)."""
    return sorted(scenarios_dir().glob("*.toml"))


def scenario_names() -> list[str]:
    """The shipped scenarios as ``fuzzy-foaic list`` prints them (``onedof-constant.toml``,
    ``sweeps/onedof-alpha.toml``)."""
    folder = scenarios_dir()
    files = default_scenarios() + sorted((folder / "sweeps").glob("*.toml"))
    return [p.relative_to(folder).as_posix() for p in files]


def resolve_scenario(name: str) -> Path:
    """A scenario file: a path, or a shipped scenario by name, with or without ``.toml`` and the
    ``scenarios/`` folder (``onedof-sine``, ``onedof-sine.toml``, ``scenarios/onedof-sine.toml``,
    ``sweeps/onedof-alpha``). An unknown name is a :class:`ScenarioError` naming the close matches."""
    p = check_input_path(name)
    if p.is_file():
        return p
    folder = scenarios_dir()
    stem = name.replace("\\", "/")
    for prefix in ("./", "scenarios/"):
        if stem.startswith(prefix):
            stem = stem[len(prefix):]
    stem = stem[:-5] if stem.endswith(".toml") else stem
    known = scenario_names()
    if f"{stem}.toml" in known:
        return folder / f"{stem}.toml"
    if f"sweeps/{stem}.toml" in known:
        return folder / "sweeps" / f"{stem}.toml"
    study = folder / "studies" / f"{stem.removeprefix('studies/')}.toml"
    if "/" not in stem.removeprefix("studies/") and study.is_file():  # a shipped study's name
        raise ScenarioError(f"{name}: a shipped study, not a scenario: run it with `fuzzy-foaic study {name}`")
    if p.exists():
        what = "a folder" if p.is_dir() else "not a regular file (a pipe or device)"
        raise ScenarioError(f"{name}: {what}, not a scenario file")
    spellings = {k[:-5]: k for k in known} | {k[:-5].rsplit("/", 1)[-1]: k for k in known}
    close = difflib.get_close_matches(stem, list(spellings), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(dict.fromkeys(spellings[c][:-5] for c in close))}?" if close else ""
    raise ScenarioError(f"{name}: scenario file not found, nor a scenario of `fuzzy-foaic list`{hint}")
