"""The report's "tuned with equal budget" section: the six built-ins, each tuned with the same
reduced Optuna budget on ``scenarios/tuning/train`` and judged against its defaults on the held-out
``scenarios/tuning/test`` (:mod:`fuzzy_foaic.tune`).

``make report`` uses :data:`REPORT_BUDGET` trials per strategy (a few minutes on 2 cores); the
full budget is a command of its own (``fuzzy-foaic tune ... --budget 200``, on Ray for a cluster).
The tuning's own files (``tuning.json``, ``comparison.md``, the fragments and figures) are kept
in ``<report>/tuning/``. A folder whose recorded inputs (:mod:`.stage_reuse`) equal today's is read back;
otherwise it is emptied first and the tuning runs again, so the section never mixes in stale trials.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ..control.builtin_laws import BUILTINS
from ..tune.objective import DEFAULT_OBJECTIVE, PENALTY, parse_objective
from ..tune.pipeline import run_tuning
from ..tune.tuner import RESULTS_NAME, Settings
from .sizes import COSTS, READ_BACK, SHORT_RUNS, about, stage_s
from .stage_reuse import inputs_record, remember, reusable

TUNING_FIGURES = ("convergence.png", "test_paired.png")

TRAIN = "tuning/train"
TEST = "tuning/test"
REPORT_BUDGET = 16
"""Trials per strategy in ``make report`` (batches of 4; 8 random start-up trials, then TPE)."""
REDUCED_BUDGET = 4
"""... and in ``fuzzy-foaic report --reduced`` (a smoke test, with short runs)."""
FULL_BUDGET = 200


def tuning_section(rep, reduced: bool, jobs: int) -> None:
    """Tune the six built-ins with an equal budget and add the section to ``rep``."""
    budget = REDUCED_BUDGET if reduced else REPORT_BUDGET
    overrides = SHORT_RUNS if reduced else None
    out = Path(rep.out_dir) / "tuning"
    names = [b.name for b in BUILTINS]
    settings = Settings(parse_objective(DEFAULT_OBJECTIVE), budget, seed=0, batch_size=4,
                        startup_trials=min(8, budget - 1))  # TPE runs at least one trial
    inputs = inputs_record(
        rep, "tuning", strategies=names, train=[TRAIN], test=[TEST], overrides=overrides,
        settings={"objective": DEFAULT_OBJECTIVE, "budget": budget, "seed": settings.seed,
                  "batch_size": settings.batch_size, "startup_trials": settings.startup_trials},
    )  # fmt: skip
    reuse = reusable(out, inputs, rep.fresh, needs=(RESULTS_NAME, *TUNING_FIGURES))
    expected = READ_BACK if reuse else about(stage_s(COSTS[reduced].tuning_s, jobs))
    with rep.progress.stage("tuning of the six built-ins", budget * len(names), "trial", expected=expected) as stage:
        if reuse:
            doc = json.loads((out / RESULTS_NAME).read_text(encoding="utf-8"))
            stage.note = "reused"
        else:
            if out.exists():
                shutil.rmtree(out)  # never a stale trial of another tuning
            out.mkdir(parents=True)
            doc = run_tuning(names, [TRAIN], [TEST], settings, out, jobs=jobs, overrides=overrides).doc
            remember(out, inputs)
    stats = doc["test"]["stats"]
    rk = stats["ranking"]

    def cell(v: float) -> str:
        return "penalty" if v >= PENALTY else f"{v:.3g}"

    lines = [
        "## Tuned with equal budget, judged on held-out scenarios\n",
        f"Defaults against tuned settings can flip a ranking, so every strategy here gets the same automated "
        f"tuning: {budget} Optuna trials each (TPE, seed 0, trial 0 = its defaults, so the tuned result is "
        f"never worse than the default on the training objective) over the search ranges its parameters "
        f"declare, minimizing `{DEFAULT_OBJECTIVE}` averaged over the training scenarios "
        f"(`scenarios/{TRAIN}`: " + ", ".join(f"`{c['label']}`" for c in doc["settings"]["train"]) + "); "
        f"a trial with an unstable run or lost contact scores {PENALTY:g}. Then default and tuned are run on "
        f"the held-out `scenarios/{TEST}` (" + ", ".join(f"`{s}`" for s in doc["test"]["scenarios"]) + "). "
        f"This is a reduced budget; the full one is `fuzzy-foaic tune --strategy io-ic ... --train {TRAIN} "
        f"--test {TEST} --budget {FULL_BUDGET}` (add `--executor ray --address auto` on a cluster). "
        f"Every statistic, per-scenario value and the tuned values are in [`tuning/comparison.md`]"
        f"(tuning/comparison.md); the tuned parameters in `tuning/<strategy>.toml` (`bench --params FILE`).\n",
        "| strategy | train: default | train: tuned | test: default (rank) | test: tuned (rank) "
        "| tuned beats default on test | test failures default / tuned |",
        "|---|---:|---:|---:|---:|---|---|",
    ]
    for n in sorted(names, key=lambda n: rk["tuned"][n]["rank"]):
        s = doc["strategies"][n]
        default = next(t["objective"] for t in s["trials"] if t["number"] == 0)
        e = stats["strategies"][n]
        w = e["metrics"]["objective"]["tuned_beats_default"]
        fd, ft = e["failures"]["default"], e["failures"]["tuned"]
        lines.append(
            f"| {n} | {cell(default)} | {cell(s['best']['objective'])} "
            f"| {cell(rk['default'][n]['mean_objective'])} ({rk['default'][n]['rank']}) "
            f"| {cell(rk['tuned'][n]['mean_objective'])} ({rk['tuned'][n]['rank']}) "
            f"| {w['rate']:.2f} [{w['ci'][0]:.2f}, {w['ci'][1]:.2f}] | {fd['failed']}/{fd['n']} / {ft['failed']}/{ft['n']} |"
        )
    before = sorted(names, key=lambda n: rk["default"][n]["rank"])
    after = sorted(names, key=lambda n: rk["tuned"][n]["rank"])
    lines.append(
        "\nTest objective: the mean over the test scenarios (a failed run counts the penalty); "
        "`tuned beats default`: the fraction of test scenarios where tuned is lower (95 % Wilson). "
        f"Ranking before tuning: {' > '.join(before)}; after: {' > '.join(after)}"
        + (" (unchanged)." if before == after else " (changed).") + "\n"
    )
    lines.append("![Best training objective against trial](tuning/convergence.png)\n\n"
                 "*Best training objective against trial (equal budget; dots: each trial).*\n")
    lines.append("![Test objective per scenario, default and tuned](tuning/test_paired.png)\n\n"
                 "*Test objective per held-out scenario, default against tuned.*\n")
    rep.text("\n".join(lines))
