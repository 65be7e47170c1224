"""The report's section 5: the fuzzy update rate's control surface (Fig. 9) and its two sigma output maps."""

from __future__ import annotations

import numpy as np

from ..bench.results import LOST_MARK, LOST_NOTE, format_value, lost_contact
from ..control.fuzzy import FastFuzzyRule
from .document import Report
from .plotting import pyplot
from .runs import Runs


def fuzzy_section(rep: Report, runs: Runs, onedof) -> None:
    plt = pyplot()
    rep.text("## 5. The fuzzy update rate (Fig. 9) and its output maps\n")
    grid = np.linspace(-10, 10, 81)
    e, de = np.meshgrid(grid, grid, indexing="ij")
    fig = plt.figure(figsize=(12, 5))
    for i, inference in enumerate(("mamdani", "weighted-centre")):
        rule = FastFuzzyRule(inference)
        z = np.vectorize(lambda a, b, rule=rule: rule(float(a), float(b)))(e, de)
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        ax.plot_surface(e, de, z, cmap="coolwarm", linewidth=0)
        ax.set_xlabel("e_f (scaled)")
        ax.set_ylabel("de_f (scaled)")
        ax.set_zlabel("sigma*")
        ax.set_title(inference + (" (the text)" if inference == "mamdani" else " (eq. 22)"))
    fig.suptitle("Fig. 9: control surface sigma*(e_f, de_f) of Tab. 1")
    rep.figure(fig, "fig9_fuzzy_surface.png", "Fig. 9: output surface of the fuzzy logic control")
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5))
    for row, p in enumerate(("constant", "sine")):
        for n, color in (("fuzzy-io-aic", "tab:orange"), ("fuzzy-fo-aic", "tab:green")):
            for r, ls in ((runs[("onedof", p, n)], "-"), (runs[("affine", p, n)], ":")):
                t = r.traces["t"]
                axes[row, 0].plot(t, r.traces["f_e"], color=color, ls=ls, lw=1, label=r.spec.label + (" paper" if ls == "-" else ""))
                axes[row, 1].plot(t, r.traces["sigma"], color=color, ls=ls, lw=1, label=r.spec.label + (" paper" if ls == "-" else ""))
        axes[row, 0].set_ylabel(f"{p}: f_e [N]")
        axes[row, 1].set_ylabel("sigma")
        for ax in axes[row]:
            ax.grid(alpha=0.3)
            ax.set_xlabel("t [s]")
    axes[0, 1].legend(fontsize=8)
    fig.suptitle("sigma output maps: paper (eq. 23-24, sigma in [-B, B], solid) and affine ([0, B], dotted)")
    rep.figure(fig, "fig_output_maps.png", "The two sigma output maps on the 1-DOF")
    lines = ["| run | overshoot % (peak over f_d) | overshoot % (peak over settled) | rms error % |", "|---|---:|---:|---:|"]
    for p in ("constant", "sine"):
        for n in ("fuzzy-io-aic", "fuzzy-fo-aic"):
            for key, name in (((("onedof", p, n)), "paper"), ((("affine", p, n)), "affine")):
                m = runs[key].metrics
                lines.append(f"| {p} {n} {name}{_mark(m)} | {format_value(m['overshoot_pct'], 3)} | {format_value(m['overshoot_settled_pct'], 3)} "
                             f"| {format_value(m['rms_error_pct'], 3)} |")
        r = runs[("fuzzy-parallel", p)].metrics
        lines.append(f"| {p} fuzzy-fo-aic paper, IOA eq. 6 instead of eq. 9{_mark(r)} | {format_value(r['overshoot_pct'], 3)} "
                     f"| {format_value(r['overshoot_settled_pct'], 3)} | {format_value(r['rms_error_pct'], 3)} |")
    if any(LOST_MARK in ln for ln in lines[2:]):
        lines += ["", LOST_NOTE]
    rep.text("\n".join(lines) + "\n")


def _mark(metrics: dict) -> str:
    """The table's mark of a run that lost contact in its tracking stage (:data:`LOST_MARK`)."""
    return f" {LOST_MARK}" if lost_contact(metrics) else ""
