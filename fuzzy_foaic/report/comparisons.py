"""The report's section 1: the six strategies on the 1-DOF and the PUMA 560 (Figs. 11, 12, 13).

Force figures and metric tables per profile, the friction limit cycle of the integer-order
adaptive laws, and the claims of sections 4.2 and 4.3.
"""

from __future__ import annotations

from ..bench.metrics import METRIC_NAMES
from ..bench.results import format_value, metrics_table
from .document import Report
from .plotting import coincidence_note, force_panels, legend_outside, pyplot
from .runs import PROFILES, Runs

REPORT_METRICS = tuple(n for n in METRIC_NAMES if n not in ("wall_time_s", "real_time_factor"))
"""The metrics in the report's tables (wall-clock figures left out: re-running gives the same report)."""
IO_COLORS = {"io-ic": "tab:gray", "io-aic": "tab:red", "fuzzy-io-aic": "tab:orange",
             "fo-ic": "tab:purple", "fo-aic": "tab:blue", "fuzzy-fo-aic": "tab:green"}  # fmt: skip


def comparisons_section(rep: Report, runs: Runs, onedof, puma, names) -> None:
    plt = pyplot()
    rep.text("## 1. The six strategies (Figs. 11, 12, 13)\n")
    for plant, scs, fig_name, title in (
        ("onedof", onedof, "fig11_12_onedof.png", "Figs. 11-12: 1-DOF (section 4.2), six strategies"),
        ("puma", puma, "fig13_puma560.png", "Fig. 13: PUMA 560 polishing (section 4.3), six strategies"),
    ):
        fig, axes = plt.subplots(3, 2, figsize=(12, 11))
        found = {}
        for row, p in enumerate(PROFILES):
            results = [runs[(plant, p, n)] for n in names]
            found[p] = force_panels(axes[row, 0], axes[row, 1], results, scs[p].timing.contact_stage_s, IO_COLORS)
            axes[row, 0].set_title(f"{p}: contact stage")
            axes[row, 1].set_title(f"{p}: tracking stage")
        legend_outside(fig, axes[0, 1])
        fig.suptitle(title)
        rep.figure(fig, fig_name, title + "." + coincidence_note(found))
        for p in PROFILES:
            rep.text(f"**{scs[p].name}** — {scs[p].description}\n\n" + metrics_table([(r.spec.label, r.metrics) for r in (runs[(plant, p, n)] for n in names)], REPORT_METRICS))

    lines = ["| 1-DOF, constant force | rms error with eq. 43's friction | without its 4 N Coulomb part |", "|---|---:|---:|"]
    for n in ("io-aic", "fuzzy-io-aic", "fo-aic"):
        lines.append(
            f"| {n} | {format_value(runs[('onedof', 'constant', n)].metrics['rms_error_pct'], 3)} % | "
            f"{format_value(runs[('no-coulomb', n)].metrics['rms_error_pct'], 3)} % |"
        )
    rep.text(
        "The tracking-stage oscillation of the integer-order adaptive laws on the 1-DOF is a friction limit "
        "cycle (stick-slip with the integrating adaptation): it goes away with the Coulomb part of eq. 43 "
        "(`plant.coulomb_friction_scale = 0`), other parameters unchanged:\n\n" + "\n".join(lines) + "\n"
    )

    # claims of section 4.2 (1-DOF) and 4.3 (PUMA); each overshoot claim under both readings, side by
    # side: the peak over f_d (overshoot_pct, the paper's: its verdict) and the peak over the settled force
    for p in ("constant", "sine"):
        res = {n: runs[("onedof", p, n)].metrics for n in names}
        rms = {n: res[n]["rms_error_pct"] for n in names}
        for text, judge, rule in OVERSHOOT_CLAIMS_42:
            _overshoot_claim(rep, f"4.2 ({p})", text, judge, rule, res, names)
        worst2 = sorted(rms, key=rms.get)[-2:]
        rep.claim(
            f"4.2 ({p})",
            "IO-IC and FO-IC track worst",
            "two largest tracking errors: " + ", ".join(f"{n} {rms[n]:.2f} %" for n in worst2),
            "holds" if set(worst2) == {"io-ic", "fo-ic"} else "does not hold",
            "holds if the two largest rms_error_pct are io-ic and fo-ic",
        )
        ok = all(rms[a] < min(rms["io-ic"], rms["fo-ic"]) for a in ADAPTIVE)
        rep.claim(
            f"4.2 ({p})",
            "the adaptive strategies track best",
            ", ".join(f"{a} {rms[a]:.2f} %" for a in ADAPTIVE) + f" vs io-ic {rms['io-ic']:.2f} %, fo-ic {rms['fo-ic']:.2f} %",
            "holds" if ok else "does not hold",
            "holds if every adaptive rms_error_pct is below both impedance controllers'",
        )
    res = {n: runs[("puma", "constant", n)].metrics for n in names}
    rms = {n: res[n]["rms_error_pct"] for n in names}
    _overshoot_claim(rep, "4.3", *PUMA_OVERSHOOT_CLAIM, res, names)
    adaptive = ["io-aic", "fuzzy-io-aic", "fuzzy-fo-aic"]
    in_band = 7.0 <= rms["io-ic"] <= 14.0 and all(4.5 <= rms[a] <= 9.5 for a in adaptive)
    ordered = all(rms[a] < rms["io-ic"] for a in adaptive)
    rep.claim(
        "4.3",
        "steady tracking error ~10.5 % for IO-IC against ~7 % for IO-AIC, Fuzzy-IO-AIC and Fuzzy-FO-AIC (PUMA)",
        f"io-ic {rms['io-ic']:.1f} %; " + ", ".join(f"{a} {rms[a]:.1f} %" for a in adaptive),
        "holds" if in_band and ordered else ("partly" if ordered else "does not hold"),
        "holds if io-ic is in [7, 14] % and the adaptive ones in [4.5, 9.5] %; partly if only the order holds "
        "(rms_error_pct, constant force)",
    )


ADAPTIVE = ("io-aic", "fuzzy-io-aic", "fo-aic", "fuzzy-fo-aic")
TWINS = (("io-ic", "fo-ic"), ("io-aic", "fo-aic"), ("fuzzy-io-aic", "fuzzy-fo-aic"))
SETTLED = "overshoot_settled_pct"
"""The second overshoot reading: the peak over the force the run settles to (``docs/conventions.md``)."""


def _largest_io_aic(ov: dict) -> tuple[str, str]:
    top = max(ov, key=ov.get)
    return f"largest: {top} {ov[top]:.1f} %; io-aic {ov['io-aic']:.1f} %", "holds" if top == "io-aic" else "does not hold"


def _two_smallest(ov: dict) -> tuple[str, str]:
    best2 = sorted(ov, key=ov.get)[:2]
    found = {"fo-ic", "fuzzy-fo-aic"} & set(best2)
    verdict = "holds" if len(found) == 2 else ("partly" if found else "does not hold")
    return "two smallest: " + ", ".join(f"{n} {ov[n]:.1f} %" for n in best2), verdict


def _twins(ov: dict) -> tuple[str, str]:
    wins = [ov[f] < ov[i] for i, f in TWINS]
    verdict = "holds" if all(wins) else ("partly" if any(wins) else "does not hold")
    return "; ".join(f"{f} {ov[f]:.1f} % vs {i} {ov[i]:.1f} %" for i, f in TWINS), verdict


def _fuzzy_best_adaptive(ov: dict) -> tuple[str, str]:
    low = min(ov[a] for a in ADAPTIVE)
    verdict = "holds" if ov["fuzzy-fo-aic"] <= low else "does not hold"
    return f"fuzzy-fo-aic {ov['fuzzy-fo-aic']:.1f} %; smallest adaptive {low:.1f} %", verdict


def _puma_strong(ov: dict) -> tuple[str, str]:
    strong = ov["io-aic"] > 20 and ov["fuzzy-fo-aic"] < 5
    verdict = "holds" if strong else ("partly" if ov["io-aic"] > ov["fuzzy-fo-aic"] else "does not hold")
    return f"io-aic {ov['io-aic']:.1f} %, fuzzy-fo-aic {ov['fuzzy-fo-aic']:.1f} %", verdict


OVERSHOOT_CLAIMS_42 = (
    ("IO-AIC shows the strongest vibration and force overshoot at contact", _largest_io_aic,
     "holds if io-aic has the largest overshoot of the six"),
    ("FO-IC and Fuzzy-FO-AIC suppress the overshoot best", _two_smallest,
     "holds if the two smallest overshoots are fo-ic and fuzzy-fo-aic; partly if one of them"),
    ("FO tools suppress vibration better than IO (lateral comparison)", _twins,
     "holds if each FO law overshoots less than its IO twin; partly if some do"),
    ("Fuzzy-FO-AIC has the best overshoot suppression of the adaptive laws ('double damping')", _fuzzy_best_adaptive,
     "holds if fuzzy-fo-aic has the smallest overshoot of the four adaptive laws"),
)  # fmt: skip
PUMA_OVERSHOOT_CLAIM = (
    "IO-AIC overshoots strongly; Fuzzy-FO-AIC almost not at all (PUMA, contact phase)", _puma_strong,
    "holds if io-aic > 20 % and fuzzy-fo-aic < 5 %; partly if only io-aic > fuzzy-fo-aic",
)  # fmt: skip


def _overshoot_claim(rep: Report, ref: str, text: str, judge, rule: str, res: dict, names) -> None:
    """One overshoot claim under both readings side by side; the verdict is the paper's reading's
    (the peak over f_d), the other reading's in the measured figure."""
    paper, verdict = judge({n: res[n]["overshoot_pct"] for n in names})
    settled = {n: res[n][SETTLED] for n in names}
    if any(v is None for v in settled.values()):
        other = "n/a (a run without a settled contact force)"
    else:
        figure, second = judge(settled)
        other = f"{figure}: {second}"
    rep.claim(
        ref, text, f"peak over f_d: {paper}; peak over the settled force: {other}", verdict,
        rule + " (verdict: overshoot_pct, the peak over f_d; overshoot_settled_pct's beside it)",
    )  # fmt: skip
