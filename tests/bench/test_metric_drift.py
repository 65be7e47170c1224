"""The loop's speed-ups keep the physics: every default run's metrics within 0.1 % of f_d of the
metrics computed before them (``tests/data/reference_metrics.json``, every default run).

The table's ``about`` says where each part comes from: the 1-DOF runs from the landed
reproduction (k_e updated every physics substep); the arm runs recomputed when the polishing
friction moved into MuJoCo (``docs/open-points.md``, 19), the curved-workpiece runs added then. ``python tests/bench/test_metric_drift.py
--update PREFIX...`` recomputes the runs of the scenarios whose names start with a prefix
(only for a change of the physics, explained in the table's ``about``).

The default run checks :data:`DEFAULT_SET` (every plant, workpiece and force profile at least
once); the other scenarios' runs are marked ``slow`` (``make test-all``)."""

import argparse
import json
import sys
from pathlib import Path

import pytest

from fuzzy_foaic.bench.runner import default_scenarios, plan, run_many
from fuzzy_foaic.scenario import load_scenario

TABLE = Path(__file__).resolve().parents[1] / "data" / "reference_metrics.json"
REFERENCE = json.loads(TABLE.read_text())["runs"]
F_D_N = 10.0  # the force of every default scenario's contact stage
FORCE_TOL_N = 1e-3 * F_D_N
"""0.1 % of f_d, for the force metrics [N]; the percentage metrics are in % of f_d: 0.1 points."""
FORCE_METRICS = ("peak_force_n", "rms_error_n", "max_abs_error_n")
PCT_METRICS = ("overshoot_pct", "rms_error_pct", "max_error_pct")
KEPT = ("contact_time_s", *FORCE_METRICS, *PCT_METRICS, "settling_time_s", "stable")
"""The metrics the table keeps for each run."""
DEFAULT_SET = frozenset({
    "onedof-constant", "onedof-slope", "onedof-sine",  # the 1-DOF, every profile (cheap)
    "puma560-sine", "puma560-slope",  # the flat wall, sine and slope
    "ur5-cylinder-sine",  # the cylinder
    "panda-freeform-constant",  # the freeform patch, constant force
})  # fmt: skip
"""The scenarios of the default run: each plant, workpiece (wall, cylinder, freeform) and profile."""


def run_reference_scenarios(names: set[str]) -> dict[tuple[str, str], dict]:
    """Metrics of every run of the default scenarios named in ``names``, by (scenario, label)."""
    scenarios = [sc for sc in (load_scenario(p) for p in default_scenarios()) if sc.name in names]
    assert {sc.force.magnitude_n for sc in scenarios} == {F_D_N}
    specs = plan(scenarios, None)
    return {(s.scenario.name, s.label): r.metrics for s, r in zip(specs, run_many(specs, jobs=2))}


class Current:
    """The current metrics, computed once per scenario when a test first asks for it (all the
    default set's scenarios at once, so that they share the pool)."""

    def __init__(self) -> None:
        self.metrics: dict[tuple[str, str], dict] = {}

    def __call__(self, scenario: str) -> dict[tuple[str, str], dict]:
        if not any(key[0] == scenario for key in self.metrics):
            names = set(DEFAULT_SET) if scenario in DEFAULT_SET else {scenario}
            self.metrics.update(run_reference_scenarios(names))
        return {k: v for k, v in self.metrics.items() if k[0] == scenario}


@pytest.fixture(scope="module")
def current():
    return Current()


def _marked(names):
    return [n if n in DEFAULT_SET else pytest.param(n, marks=pytest.mark.slow) for n in sorted(names)]


@pytest.mark.parametrize("scenario", _marked({r["scenario"] for r in REFERENCE}))
def test_every_reference_run_still_runs(current, scenario):
    """Scenarios added since have no former metrics; every one that had them runs as before."""
    assert set(current(scenario)) == {(r["scenario"], r["label"]) for r in REFERENCE if r["scenario"] == scenario}


@pytest.mark.parametrize(
    "ref",
    [r if r["scenario"] in DEFAULT_SET else pytest.param(r, marks=pytest.mark.slow) for r in REFERENCE],
    ids=lambda r: f"{r['scenario']}/{r['label']}",
)
def test_metrics_within_a_tenth_of_a_percent_of_f_d(current, ref):
    now, before = current(ref["scenario"])[(ref["scenario"], ref["label"])], ref["metrics"]
    assert now["stable"] == before["stable"]
    for name in FORCE_METRICS:
        assert now[name] == pytest.approx(before[name], abs=FORCE_TOL_N), name
    for name in PCT_METRICS:
        assert now[name] == pytest.approx(before[name], abs=0.1), name
    # the first touch: within one control period
    assert now["contact_time_s"] == pytest.approx(before["contact_time_s"], abs=0.004 + 1e-9)


def _update(prefixes: list[str], about: str) -> None:
    """Recompute (or add) the runs of every default scenario whose name starts with a prefix."""
    table = json.loads(TABLE.read_text())
    names = {sc.name for sc in (load_scenario(p) for p in default_scenarios()) if sc.name.startswith(tuple(prefixes))}
    now = run_reference_scenarios(names)
    fresh = {k: {"scenario": k[0], "label": k[1], "metrics": {m: v for m, v in now[k].items() if m in KEPT}} for k in now}
    runs = []  # a recomputed run keeps its place in the table (a small diff); new runs are appended
    for row in table["runs"]:
        if row["scenario"] not in names:
            runs.append(row)
        elif (row["scenario"], row["label"]) in fresh:
            runs.append(fresh.pop((row["scenario"], row["label"])))
    table["runs"] = runs + list(fresh.values())
    table["about"] = about
    TABLE.write_text(json.dumps(table, indent=1) + "\n")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Recompute part of the reference table (a physics change).")
    parser.add_argument("--update", nargs="+", metavar="PREFIX", required=True)
    parser.add_argument("--about", required=True, help="the table's new provenance note")
    args = parser.parse_args()
    _update(args.update, args.about)
    sys.exit(0)
