"""The report's provenance section: Python, packages, lock file, scenario files with seeds and hashes, and the sweeps."""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..assets import scenarios_dir
from ..bench.results import environment_metadata
from ..scenario import load_scenario
from .runs import ALPHAS, BETA_SWEEP, KP_SWEEP, SIGMA_SWEEP


def provenance(onedof, puma) -> str:
    """The "Provenance" section (markdown) for the scenarios ``onedof`` and ``puma`` (profile -> scenario)."""
    meta = environment_metadata()
    files = sorted({sc.source for sc in list(onedof.values()) + list(puma.values())})
    prov = ["## Provenance\n", f"- Python {meta['python']} on {meta['platform']}"]
    prov += [f"- {k} {v}" for k, v in meta["packages"].items()]
    prov.append(f"- lock: `{meta['lock']['file']}` sha256 `{meta['lock']['sha256']}`")
    for f in files:
        digest = hashlib.sha256(Path(f).read_bytes()).hexdigest()[:16]
        sc = load_scenario(f)
        prov.append(f"- scenario `scenarios/{Path(f).relative_to(scenarios_dir())}` (seed {sc.seed}, sha256 {digest}…)")
    prov.append(
        "- sweeps vary one key of `onedof-*.toml` at a time: alpha "
        + ", ".join(f"{a:g}" for a in ALPHAS)
        + f"; pre-PID k_p {', '.join(f'{v:g}' for v in KP_SWEEP)}; sigma fraction {', '.join(f'{v:g}' for v in SIGMA_SWEEP)}; "
        + f"beta {', '.join(f'{v:g}' for v in BETA_SWEEP)}"
    )
    prov.append("- re-running gives the same report (no wall-clock figures; fixed seeds)")
    return "\n".join(prov) + "\n"
