"""The report's approach section: an integrating law brought in on a ramp winds up; guarded, it does not.

On a ``ramp`` approach the force law acts from ``t = 0`` and integrates the whole approach's force
error; on a ``guarded`` one (``docs/conventions.md``) the arm approaches under position control
and hands over to the law at the first measured contact, the law from its reset state. The
section runs Fuzzy-FO-AIC on the 1-DOF constant case from 10 mm behind the estimated surface at
20 mm/s both ways and shows the forces side by side.
"""

from __future__ import annotations

from ..scenario import Scenario, with_override
from .document import Report
from .plotting import pyplot
from .runs import Runs

APPROACH_KEYS = {"plant.start_offset_m": 0.01, "plant.approach_speed_m_s": 0.02}
"""The windup case: 10 mm behind the estimated surface, approached at 20 mm/s."""
APPROACHES = ("ramp", "guarded")
STRATEGY = "fuzzy-fo-aic"


def approach_runs(runs: Runs, base: Scenario) -> None:
    """Add the section's two runs (:data:`APPROACHES`) of :data:`STRATEGY` on ``base`` to ``runs``."""
    sc = base
    for key, value in APPROACH_KEYS.items():
        sc = with_override(sc, key, value)
    for approach in APPROACHES:
        runs.add(("approach", approach), STRATEGY, with_override(sc, "plant.approach", approach), f"{STRATEGY} {approach}")


def approach_section(rep: Report, runs: Runs, base: Scenario) -> None:
    plt = pyplot()
    rep.text(
        "## The approach: windup on a ramp, none when guarded\n\n"
        f"{STRATEGY} on the 1-DOF constant case, the tool starting 10 mm behind the estimated surface "
        "and brought in at 20 mm/s: on a `ramp` the law acts from t = 0 and integrates the whole "
        "approach's force error; `guarded`, the arm approaches under position control and hands "
        "over to the law, from its reset state, at the first measured force above "
        "`plant.contact_threshold_n`.\n"
    )
    fig, ax = plt.subplots(figsize=(9, 4))
    lines = ["| approach | stable | stop reason | peak force [N] | rms error % |", "|---|---|---|---:|---:|"]
    f_d = base.force.magnitude_n
    for approach, style in zip(APPROACHES, ("tab:red", "tab:blue")):
        r = runs[("approach", approach)]
        ax.plot(r.traces["t"], r.traces["f_e"], color=style, label=f"{approach}")
        m = r.metrics
        peak = "-" if m["peak_force_n"] is None else f"{m['peak_force_n']:.1f}"
        rms = "-" if m["rms_error_pct"] is None else f"{m['rms_error_pct']:.2f}"
        reason = (r.stop_reason or "").split(":")[0] or "-"
        lines.append(f"| {approach} | {'yes' if m['stable'] else 'no'} | {reason} | {peak} | {rms} |")
    ax.axhline(f_d, color="black", lw=0.8, ls="--", label="f_d")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("contact force f_e [N]")
    ax.set_ylim(0.0, 4.0 * f_d)
    ax.legend()
    fig.suptitle(f"{STRATEGY}, 1-DOF constant, 10 mm at 20 mm/s: ramp against guarded approach")
    ends = "; ".join(f"{a}: {_end(runs[('approach', a)])}" for a in APPROACHES)
    rep.figure(
        fig,
        "approach_windup.png",
        f"The approach: {STRATEGY}'s contact force on a ramp and guarded ({ends}); the force axis cut at four times f_d.",
    )
    rep.text("\n".join(lines) + "\n")


def _end(result) -> str:
    """How a run ended, in a few words: ``stable`` or its stop reason's kind."""
    return "stable" if result.stop_reason is None else f"stopped, {result.stop_reason.split(':')[0]}"
