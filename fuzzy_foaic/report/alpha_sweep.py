"""The report's section 2: the fractional order sweep of FO-AIC against IO-AIC (section 4.1, Fig. 10)."""

from __future__ import annotations

from .document import Report
from .plotting import coincidence_note, force_panels, legend_outside, pyplot
from .runs import ALPHAS, PROFILES, Runs


def alpha_section(rep: Report, runs: Runs, onedof) -> None:
    plt = pyplot()
    rep.text("## 2. Fractional order sweep (section 4.1, Fig. 10)\n")
    fig, axes = plt.subplots(3, 2, figsize=(12, 11))
    cmap = plt.get_cmap("viridis")
    rows = []
    found = {}
    for row, p in enumerate(PROFILES):
        results = [runs[("alpha", p, "io-aic")]] + [runs[("alpha", p, a)] for a in ALPHAS]
        colors = {r.spec.label: (cmap(i / len(ALPHAS)) if i else "tab:red") for i, r in enumerate(results)}
        # a sweep's neighbours are close by design: only identical curves are drawn apart
        found[p] = force_panels(axes[row, 0], axes[row, 1], results, onedof[p].timing.contact_stage_s, colors, overlap_fraction=0.0)
        axes[row, 0].set_title(f"{p}: contact stage")
        axes[row, 1].set_title(f"{p}: tracking stage")
        ov = [runs[("alpha", p, a)].metrics["overshoot_pct"] for a in ALPHAS]
        ovs = [runs[("alpha", p, a)].metrics["overshoot_settled_pct"] for a in ALPHAS]
        rms = [runs[("alpha", p, a)].metrics["rms_error_pct"] for a in ALPHAS]
        rows.append((p, ov, ovs, rms))
        figure, verdict = _falls(ov)
        second = "n/a (a run without a settled force)" if None in ovs else ": ".join(_falls(ovs))
        rep.claim(
            f"4.1 ({p})",
            "overshoot falls as alpha falls (FO-AIC)",
            f"peak over f_d at alpha 1.9 .. 1.1: {figure}; peak over the settled force: {second}",
            verdict,
            "holds if overshoot_pct does not rise as alpha falls and ends lower; partly if it only ends lower "
            "(overshoot_settled_pct's beside it)",
        )
        spread = max(rms) / max(min(rms), 1e-12)
        rep.claim(
            f"4.1 ({p})",
            "tracking barely changes with alpha ('a slight improvement, but not much')",
            f"rms error over alpha: {min(rms):.2f} .. {max(rms):.2f} % (max/min {spread:.2f})",
            "holds" if spread < 2.0 else "does not hold",
            "holds if the largest rms_error_pct over the sweep is under twice the smallest",
        )
    legend_outside(fig, axes[0, 1])
    fig.suptitle("Fig. 10: FO-AIC for alpha = 1.9 .. 1.1 and IO-AIC, 1-DOF")
    rep.figure(fig, "fig10_alpha_sweep.png", "Fig. 10: FO-AIC alpha sweep against IO-AIC (constant, slope, sine)." + coincidence_note(found))
    lines = ["| profile | " + " | ".join(f"a={a:g}" for a in ALPHAS) + " |", "|---|" + "---:|" * len(ALPHAS)]
    for p, ov, ovs, rms in rows:
        lines.append(f"| {p} overshoot % (peak over f_d) | " + " | ".join(f"{v:.1f}" for v in ov) + " |")
        lines.append(f"| {p} overshoot % (peak over settled) | " + " | ".join("-" if v is None else f"{v:.1f}" for v in ovs) + " |")
        lines.append(f"| {p} rms error % | " + " | ".join(f"{v:.2f}" for v in rms) + " |")
    rep.text("\n".join(lines) + "\n")


def _falls(ov: list[float]) -> tuple[str, str]:
    """The sweep's overshoot from alpha 1.9 to 1.1 and the verdict: holds if it never rises and ends
    lower, partly if it only ends lower."""
    falls = all(ov[i] >= ov[i + 1] - 1e-9 for i in range(len(ov) - 1))
    verdict = "holds" if falls and ov[-1] < ov[0] else ("partly" if ov[-1] < ov[0] else "does not hold")
    return f"{ov[0]:.1f} .. {ov[-1]:.1f} % ({'monotone' if falls else 'not monotone'})", verdict
