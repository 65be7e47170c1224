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

    # claims of section 4.2 (1-DOF) and 4.3 (PUMA)
    for p in ("constant", "sine"):
        res = {n: runs[("onedof", p, n)].metrics for n in names}
        ov = {n: res[n]["overshoot_pct"] for n in names}
        rms = {n: res[n]["rms_error_pct"] for n in names}
        top = max(ov, key=ov.get)
        rep.claim(
            f"4.2 ({p})",
            "IO-AIC shows the strongest vibration and force overshoot at contact",
            f"largest overshoot: {top} {ov[top]:.1f} %; io-aic {ov['io-aic']:.1f} %",
            "holds" if top == "io-aic" else "does not hold",
            "holds if io-aic has the largest overshoot_pct of the six",
        )
        best2 = sorted(ov, key=ov.get)[:2]
        both = set(best2) == {"fo-ic", "fuzzy-fo-aic"}
        rep.claim(
            f"4.2 ({p})",
            "FO-IC and Fuzzy-FO-AIC suppress the overshoot best",
            "two smallest overshoots: " + ", ".join(f"{n} {ov[n]:.1f} %" for n in best2),
            "holds" if both else ("partly" if {"fo-ic", "fuzzy-fo-aic"} & set(best2) else "does not hold"),
            "holds if the two smallest overshoot_pct are fo-ic and fuzzy-fo-aic; partly if one of them",
        )
        worst2 = sorted(rms, key=rms.get)[-2:]
        rep.claim(
            f"4.2 ({p})",
            "IO-IC and FO-IC track worst",
            "two largest tracking errors: " + ", ".join(f"{n} {rms[n]:.2f} %" for n in worst2),
            "holds" if set(worst2) == {"io-ic", "fo-ic"} else "does not hold",
            "holds if the two largest rms_error_pct are io-ic and fo-ic",
        )
        adaptive = ["io-aic", "fuzzy-io-aic", "fo-aic", "fuzzy-fo-aic"]
        ok = all(rms[a] < min(rms["io-ic"], rms["fo-ic"]) for a in adaptive)
        rep.claim(
            f"4.2 ({p})",
            "the adaptive strategies track best",
            ", ".join(f"{a} {rms[a]:.2f} %" for a in adaptive) + f" vs io-ic {rms['io-ic']:.2f} %, fo-ic {rms['fo-ic']:.2f} %",
            "holds" if ok else "does not hold",
            "holds if every adaptive rms_error_pct is below both impedance controllers'",
        )
        pairs = [("io-ic", "fo-ic"), ("io-aic", "fo-aic"), ("fuzzy-io-aic", "fuzzy-fo-aic")]
        wins = [ov[f] < ov[i] for i, f in pairs]
        rep.claim(
            f"4.2 ({p})",
            "FO tools suppress vibration better than IO (lateral comparison)",
            "; ".join(f"{f} {ov[f]:.1f} % vs {i} {ov[i]:.1f} %" for i, f in pairs),
            "holds" if all(wins) else ("partly" if any(wins) else "does not hold"),
            "holds if each FO law overshoots less than its IO twin; partly if some do",
        )
        fuzzy_best = ov["fuzzy-fo-aic"] <= min(ov[a] for a in adaptive)
        rep.claim(
            f"4.2 ({p})",
            "Fuzzy-FO-AIC has the best overshoot suppression of the adaptive laws ('double damping')",
            f"fuzzy-fo-aic {ov['fuzzy-fo-aic']:.1f} %; smallest adaptive {min(ov[a] for a in adaptive):.1f} %",
            "holds" if fuzzy_best else "does not hold",
            "holds if fuzzy-fo-aic has the smallest overshoot_pct of the four adaptive laws",
        )
    res = {n: runs[("puma", "constant", n)].metrics for n in names}
    ov = {n: res[n]["overshoot_pct"] for n in names}
    rms = {n: res[n]["rms_error_pct"] for n in names}
    rep.claim(
        "4.3",
        "IO-AIC overshoots strongly; Fuzzy-FO-AIC almost not at all (PUMA, contact phase)",
        f"io-aic {ov['io-aic']:.1f} %, fuzzy-fo-aic {ov['fuzzy-fo-aic']:.1f} %",
        "holds" if ov["io-aic"] > 20 and ov["fuzzy-fo-aic"] < 5 else ("partly" if ov["io-aic"] > ov["fuzzy-fo-aic"] else "does not hold"),
        "holds if io-aic > 20 % and fuzzy-fo-aic < 5 %; partly if only io-aic > fuzzy-fo-aic",
    )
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
