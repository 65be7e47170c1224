"""The report's section 6: Tab. 2 checked by sweeps of k_p, sigma and beta, with a verdict per trend."""

from __future__ import annotations

import numpy as np

from ..bench.loop import RunResult
from ..bench.results import format_value
from ..scenario import Scenario
from .document import Report
from .plotting import pyplot
from .runs import BETA_SWEEP, KP_SWEEP, SIGMA_SWEEP, Runs


def tab2_section(rep: Report, runs: Runs, base: Scenario) -> None:
    plt = pyplot()
    rep.text("## 6. Tab. 2 checked by sweeps (1-DOF, constant force)\n")
    sweeps = [
        ("kp", "pre-PID k_p up (Fuzzy-FO-AIC)", KP_SWEEP, +1, {"time": -1, "overshoot": +1, "error": -1}),
        ("sigma", "sigma up (FO-AIC, sigma as a fraction of eq. 38)", SIGMA_SWEEP, +1, {"time": -1, "overshoot": +1, "error": -1}),
        ("beta", "alpha or beta down (Fuzzy-FO-AIC)", BETA_SWEEP, -1, {"time": +1, "overshoot": -1, "error": +1}),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    lines = ["| sweep | values | response time (rise to 90 %) [s] | overshoot [%] | rms error [%] |", "|---|---|---|---|---|"]
    for ax, (key, title, values, _, expected) in zip(axes, sweeps):
        res = [runs[(key, v)] for v in values]
        times = [_rise_time(r) for r in res]
        ov = [r.metrics["overshoot_pct"] for r in res]
        ovs = [r.metrics["overshoot_settled_pct"] for r in res]
        err = [r.metrics["rms_error_pct"] for r in res]
        for r in res:
            ax.plot(r.traces["t"], r.traces["f_e"], lw=1, label=r.spec.label)
        ax.set_xlim(0, base.timing.contact_stage_s)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        lines.append(
            f"| {title} | {', '.join(f'{v:g}' for v in values)} | {', '.join(format_value(x, 3) for x in times)} | "
            f"{', '.join(format_value(x, 3) for x in ov)} | {', '.join(format_value(x, 3) for x in err)} |"
        )
        for what, series in (("time", times), ("overshoot", ov), ("error", err)):
            d = _direction(series)
            want = expected[what]
            label = {"time": "response time", "overshoot": "overshoot", "error": "tracking error"}[what]
            trend = {1: "rises", -1: "falls", 0: "no clear trend"}
            measured = f"{label}: " + ", ".join(format_value(x, 3) for x in series) + f" -> {trend[d]}"
            if what == "overshoot":  # both readings side by side: the verdict the peak over f_d's
                second = "n/a" if None in ovs else trend[_direction(ovs)]
                measured += "; peak over the settled force: " + ", ".join(format_value(x, 3) for x in ovs) + f" -> {second}"
            rep.claim(
                "3.4 Tab. 2",
                f"{title}: {label} {'rises' if want > 0 else 'falls'}",
                measured,
                "holds" if d == want else ("partly" if d == 0 else "does not hold"),
                "trend = sign of last minus first, when every step moves that way or stays (else 'no clear trend': partly)",
            )
    fig.suptitle("Tab. 2 sweeps: contact-stage force")
    rep.figure(fig, "fig_tab2_sweeps.png", "Tab. 2: effect of k_p, sigma and beta")
    rep.text("\n".join(lines) + "\n")
    # sigma and tracking precision, section 4.2's conclusion
    err = [runs[("sigma", v)].metrics["rms_error_pct"] for v in SIGMA_SWEEP]
    rep.claim(
        "4.2",
        "tracking precision depends on sigma: the larger sigma, the higher the precision",
        "rms error over sigma = " + ", ".join(f"{v:g}" for v in SIGMA_SWEEP) + " B: " + ", ".join(f"{e:.2f} %" for e in err),
        "holds" if _direction(err) == -1 else ("partly" if err[-1] < err[0] else "does not hold"),
        "holds if the rms error falls at every step; partly if it only ends lower",
    )


def _direction(series: list) -> int:
    vals = [v for v in series if v is not None]
    if len(vals) < 2:
        return 0
    steps = np.diff(vals)
    tol = 1e-9 * max(1.0, max(abs(v) for v in vals))
    if np.all(steps >= -tol) and vals[-1] > vals[0] + tol:
        return 1
    if np.all(steps <= tol) and vals[-1] < vals[0] - tol:
        return -1
    return 0


def _rise_time(r: RunResult, fraction: float = 0.9) -> float | None:
    """First time ``f_e >= fraction f_d`` [s] (the response time of Tab. 2)."""
    t, f_e, f_d = r.traces["t"], r.traces["f_e"], r.traces["f_d"]
    hit = np.nonzero(f_e >= fraction * f_d)[0]
    return float(t[hit[0]]) if hit.size else None
