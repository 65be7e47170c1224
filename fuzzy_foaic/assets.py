"""Files shipped with the package: the MJCF models and the scenario TOML files.

In the repository they live at the top level (``models/``, ``scenarios/``); the
package reaches them as ``fuzzy_foaic/models`` and ``fuzzy_foaic/scenarios``
(links in the checkout, copies in the wheel), read through
:mod:`importlib.resources`, so a checkout, an editable install and a wheel
behave the same from any working directory.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path


@cache
def _folder(name: str) -> Path:
    """The package's folder ``name`` (found once per process: a study builds thousands of plants)."""
    return Path(str(resources.files("fuzzy_foaic").joinpath(name)))


def models_dir() -> Path:
    """The folder of the MJCF models."""
    return _folder("models")


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios (sweeps in ``sweeps/``)."""
    return _folder("scenarios")
