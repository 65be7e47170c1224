"""The paper reproduction report: ``make report`` -> ``report/REPORT.md`` and PNG figures.

Everything comes from this project's own runs, with the parameters of the
scenario files in ``scenarios/`` (the same for every claim; sweeps vary one key
at a time). The report regenerates the paper's Figs. 4, 5, 6, 9, 10, 11, 12 and
13, checks its claims (a verdict per claim, with the rule that decides it),
finds the true stability boundary of sigma against eq. (38), measures the
IOA's error against Grunwald-Letnikov and Oustaloup, checks Tab. 2 by sweeps,
and shows both sigma output maps and both IOA forms. Wall-clock figures are
left out, so re-running gives the same report.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..assets import scenarios_dir
from ..bench.loop import RunResult, RunSpec
from ..bench.metrics import METRIC_NAMES
from ..bench.results import environment_metadata, format_value, metrics_table, write_atomic
from ..bench.runner import run_many
from ..control.admittance import IOAEffective, MassDamperSpring
from ..control.fuzzy import FastFuzzyRule
from ..control.linear import simulate_linear
from ..control.sigma import (
    ConstantSigma,
    sigma_bound_eq38,
    sigma_bound_eq38_rederived,
    sigma_bound_io,
)
from ..control.stability import SampledLaw
from ..control.strategies import BUILTINS, AdmittanceStrategy, PIDParams, PrePID
from ..scenario import Scenario, load_scenario, with_override

PROFILES = ("constant", "slope", "sine")
ALPHAS = (1.9, 1.8, 1.7, 1.6, 1.5, 1.4, 1.3, 1.2, 1.1)
KP_SWEEP = (0.5, 1.0, 2.0, 4.0)
SIGMA_SWEEP = (0.25, 0.5, 1.0, 2.0)
BETA_SWEEP = (0.9, 0.7, 0.5, 0.3)
BOUND_GRID = [(beta, gamma, t) for t in (0.001, 0.004) for beta in (0.3, 0.5, 0.7, 0.9) for gamma in (1.0, 2.0, 4.0)]
REPORT_METRICS = tuple(n for n in METRIC_NAMES if n not in ("wall_time_s", "real_time_factor"))
"""The metrics in the report's tables (wall-clock figures left out: re-running gives the same report)."""
COINCIDE_N = 1e-9
"""Two force curves closer than this at every sample [N] are reported as coinciding."""
OVERLAP_FRACTION = 0.01
"""Two curves closer than this fraction of a panel's force range (about a line width) at every
sample cannot be told apart there."""
OVERLAP_SHARE = 0.8
"""Curves that cannot be told apart on at least this share of a panel's samples are drawn with
different line styles and named in the caption."""
OVERLAY_STYLES = ("--", ":", "-.")
"""Line styles of curves drawn over an identical earlier one (which keeps its solid line)."""
IO_COLORS = {"io-ic": "tab:gray", "io-aic": "tab:red", "fuzzy-io-aic": "tab:orange",
             "fo-ic": "tab:purple", "fo-aic": "tab:blue", "fuzzy-fo-aic": "tab:green"}  # fmt: skip


@dataclass
class Claim:
    ref: str
    text: str
    measured: str
    verdict: str  # holds / partly / does not hold
    rule: str


@dataclass
class Report:
    out_dir: Path
    reduced: bool
    sections: list[str] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)

    def figure(self, fig, name: str, caption: str) -> None:
        import matplotlib.pyplot as plt

        path = self.out_dir / name
        tmp = path.with_name(f".{name}.tmp.png")
        fig.tight_layout(rect=(0, 0, 1, 0.96))
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
        plt.close(fig)
        tmp.replace(path)
        self.figures.append(name)
        self.sections.append(f"![{caption}]({name})\n\n*{caption}*\n")

    def text(self, markdown: str) -> None:
        self.sections.append(markdown.rstrip() + "\n")

    def claim(self, ref: str, text: str, measured: str, verdict: str, rule: str) -> None:
        self.claims.append(Claim(ref, text, measured, verdict, rule))


# --------------------------------------------------------------------------- scenarios and runs


def _scenario(name: str, reduced: bool, overrides: dict | None = None) -> Scenario:
    extra = dict(overrides or {})
    if reduced:
        extra.update({"timing.duration_s": 1.5, "timing.contact_stage_s": 0.5})
    return load_scenario(scenarios_dir() / f"{name}.toml", extra)


def _variant(sc: Scenario, **keys) -> Scenario:
    for key, value in keys.items():
        sc = with_override(sc, key.replace("__", "."), value)
    return sc


class Runs:
    """Collects run specs under keys, runs them all at once (in a pool), then serves results."""

    def __init__(self) -> None:
        self.specs: dict[tuple, RunSpec] = {}
        self.results: dict[tuple, RunResult] = {}

    def add(self, key: tuple, strategy: str, scenario: Scenario, label: str | None = None) -> None:
        self.specs[key] = RunSpec(label or strategy, strategy, scenario)

    def execute(self, jobs: int) -> None:
        keys = list(self.specs)
        for key, result in zip(keys, run_many([self.specs[k] for k in keys], jobs)):
            self.results[key] = result

    def __getitem__(self, key: tuple) -> RunResult:
        return self.results[key]


def _rise_time(r: RunResult, fraction: float = 0.9) -> float | None:
    """First time ``f_e >= fraction f_d`` [s] (the response time of Tab. 2)."""
    t, f_e, f_d = r.traces["t"], r.traces["f_e"], r.traces["f_d"]
    hit = np.nonzero(f_e >= fraction * f_d)[0]
    return float(t[hit[0]]) if hit.size else None


# --------------------------------------------------------------------------- plotting helpers


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def overlapping(curves: list[np.ndarray], tol: float, share: float = OVERLAP_SHARE) -> list[tuple[int, int, float, float]]:
    """``(i, j, fraction, max |f_i - f_j|)`` for each curve ``j`` within ``tol`` of an earlier
    curve ``i`` on at least ``share`` of the samples (the first such ``i``; same length; NaN
    counts as apart): ``fraction`` is the share of samples within ``tol``."""
    pairs = []
    for j, fj in enumerate(curves):
        for i in range(j):
            fi = curves[i]
            if len(fi) == len(fj) and len(fi):
                d = np.abs(fi - fj)
                within = float(np.mean(d < tol))  # False for NaN
                if within >= share:
                    pairs.append((i, j, within, float(np.max(d))))
                    break
    return pairs


def _force_panels(
    ax_contact, ax_track, results: list[RunResult], contact_stage_s: float, colors=None, labels=None, overlap_fraction: float = OVERLAP_FRACTION
) -> list[tuple]:
    """Contact and tracking stages of ``f_e`` with ``f_d``.

    In each panel a curve that cannot be told from an earlier one (within
    ``overlap_fraction`` of the panel's force range on :data:`OVERLAP_SHARE` of its
    samples; with 0, only identical curves, within :data:`COINCIDE_N`) is drawn
    over it dashed (then dotted, dash-dotted) with markers, the earlier one wider and
    paler. Returns those pairs as ``(stage, earlier label, later label, share of the samples
    within the tolerance, the tolerance [N], max |difference| [N])``.
    """
    names = [labels[i] if labels else r.spec.label for i, r in enumerate(results)]
    ref = results[0]
    found = []
    for ax, stage, in_stage in ((ax_contact, "contact", True), (ax_track, "tracking", False)):
        masks = [(r.traces["t"] <= contact_stage_s) == in_stage for r in results]
        curves = [r.traces["f_e"][m] for r, m in zip(results, masks)]
        finite = [c[np.isfinite(c)] for c in curves if np.isfinite(c).any()]
        span = float(np.ptp(np.concatenate(finite))) if finite else 0.0
        tol = max(overlap_fraction * span, COINCIDE_N)
        pairs = overlapping(curves, tol, OVERLAP_SHARE if overlap_fraction > 0 else 1.0)
        over = {j: k for k, (_, j, _, _) in enumerate(pairs)}
        under = {i for i, _, _, _ in pairs}
        for i, (r, m) in enumerate(zip(results, masks)):
            color = (colors or {}).get(r.spec.label) if colors else None
            if i in over:
                style = {"ls": OVERLAY_STYLES[over[i] % len(OVERLAY_STYLES)], "lw": 1.3, "marker": "o", "ms": 3,
                         "markevery": max(1, int(m.sum()) // 12)}  # fmt: skip
            else:
                style = {"ls": "-", "lw": 2.8 if i in under else (1.2 if in_stage else 1.0), "alpha": 0.5 if i in under else 1.0}
            ax.plot(r.traces["t"][m], r.traces["f_e"][m], color=color, label=names[i], **style)
        sel = (ref.traces["t"] <= contact_stage_s) == in_stage
        ax.plot(ref.traces["t"][sel], ref.traces["f_d"][sel], "k--", lw=1.0, label="f_d")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("f_e [N]")
        ax.grid(alpha=0.3)
        found += [(stage, names[i], names[j], share, tol, d) for i, j, share, d in pairs]
    ax_contact.set_title("contact stage")
    ax_track.set_title("tracking stage")
    return found


def _legend_outside(fig, ax, fontsize: float = 8) -> None:
    """One legend for the whole figure (the handles of ``ax``), right of the panels, off the data."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.0, 0.95), fontsize=fontsize, frameon=False)


def _coincidence_note(found: dict[str, list[tuple]]) -> str:
    """Caption sentences naming the curves that coincide or overlap (``found``: panel row ->
    what :func:`_force_panels` returned), or ''."""
    pairs: dict[tuple[str, str], dict] = {}
    for row, items in found.items():
        for stage, a, b, _share, _tol, d in items:
            entry = pairs.setdefault((a, b), {"where": {}, "max": 0.0})
            entry["where"].setdefault(stage, []).append(row)
            entry["max"] = max(entry["max"], d)
    if not pairs:
        return ""

    def where(entry) -> str:
        return "; ".join(f"{stage} stage of {', '.join(rows)}" for stage, rows in entry["where"].items())

    same = [f"{b} on {a} ({where(e)})" for (a, b), e in pairs.items() if e["max"] < COINCIDE_N]
    near = [f"{b} on {a} ({where(e)}; max |difference| {e['max']:.2g} N)" for (a, b), e in pairs.items() if e["max"] >= COINCIDE_N]
    text = ""
    if same:
        text += f" Identical curves (|difference| < {COINCIDE_N:g} N at every sample): " + ", ".join(same) + "."
    if near:
        text += (
            f" Curves within {100 * OVERLAP_FRACTION:g} % of a panel's force range on at least {100 * OVERLAP_SHARE:g} % "
            "of its samples: " + ", ".join(near) + "."
        )
    return text + " The later curve of each is drawn dashed with markers over the earlier, wider one."


# --------------------------------------------------------------------------- the report


def build_report(out_dir: Path, reduced: bool = False, jobs: int = 2) -> Path:
    """Run everything, write the figures and ``REPORT.md`` into ``out_dir``; return its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rep = Report(out_dir, reduced)
    runs = Runs()
    names = [b.name for b in BUILTINS]

    onedof = {p: _scenario(f"onedof-{p}", reduced) for p in PROFILES}
    puma = {p: _scenario(f"puma560-{p}", reduced) for p in PROFILES}
    for p in PROFILES:
        for n in names:
            runs.add(("onedof", p, n), n, onedof[p])
            runs.add(("puma", p, n), n, puma[p])
        runs.add(("alpha", p, "io-aic"), "io-aic", onedof[p])
        for a in ALPHAS:
            runs.add(("alpha", p, a), "fo-aic", _variant(onedof[p], strategy__fractional__alpha=a), f"fo-aic a={a:g}")
    base = onedof["constant"]
    for p in ("constant", "sine"):
        for op, form in (("ioa", "parallel"), ("ioa", "effective"), ("gl", "paper"), ("oustaloup", "paper")):
            sc = _variant(onedof[p], strategy__fractional__operator=op, strategy__fractional__ioa_form=form)
            runs.add(("operator", p, op, form), "fo-aic", sc, f"fo-aic {op}{'-' + form if op == 'ioa' else ''}")
        for n in ("fuzzy-io-aic", "fuzzy-fo-aic"):
            sc = _variant(onedof[p], strategy__fuzzy__output_map="affine")
            runs.add(("affine", p, n), n, sc, f"{n} affine")
        sc = _variant(onedof[p], strategy__fractional__ioa_form="parallel")
        runs.add(("fuzzy-parallel", p), "fuzzy-fo-aic", sc, "fuzzy-fo-aic parallel")
    for n in ("io-aic", "fuzzy-io-aic", "fo-aic"):
        runs.add(("no-coulomb", n), n, _variant(base, plant__coulomb_friction_scale=0.0), f"{n} without Coulomb friction")
    for kp in KP_SWEEP:
        runs.add(("kp", kp), "fuzzy-fo-aic", _variant(base, strategy__pre_pid__kp=kp), f"kp={kp:g}")
    for s in SIGMA_SWEEP:
        runs.add(("sigma", s), "fo-aic", _variant(base, strategy__adaptive__sigma_fraction=s), f"sigma={s:g} B")
    for b in BETA_SWEEP:
        runs.add(("beta", b), "fuzzy-fo-aic", _variant(base, strategy__fractional__alpha=1.0 + b), f"beta={b:g}")
    runs.execute(jobs)

    rep.text(_header(reduced))
    _comparisons(rep, runs, onedof, puma, names)
    _alpha_section(rep, runs, onedof)
    _bode_section(rep, base)
    _ioa_section(rep, runs, onedof)
    _fig6_section(rep, base)
    _fuzzy_section(rep, runs, onedof)
    _tab2_section(rep, runs, base)
    _bound_section(rep, base, reduced)
    from .uncertainty import uncertainty_section  # the comparative claims over the paper-choices study

    uncertainty_section(rep, reduced, jobs)
    from .tuning import tuning_section  # every built-in tuned with the same budget, judged on held-out scenarios

    tuning_section(rep, reduced, jobs)
    _write(rep, onedof, puma)
    return out_dir / "REPORT.md"


def _header(reduced: bool) -> str:
    note = (
        "\n> **Reduced report** (short runs: 1.5 s, contact stage 0.5 s): a smoke test of the pipeline; "
        "its numbers are not the paper's conditions.\n"
        if reduced
        else ""
    )
    return (
        "# Reproduction report: Fuzzy-FO-AIC\n\n"
        "Paper: *Design of a fuzzy fractional order adaptive impedance controller with integer order "
        "approximation for stable robotic contact force tracking in uncertain environment*.\n"
        f"{note}\n"
        "Every number and figure below comes from this project's runs with the scenario files of "
        "`scenarios/` (parameters listed at the end). The paper's figures are "
        "regenerated here from their captions and text. Forces are the true normal contact "
        "force; errors over the tracking stage. Strategy names: `io-ic` IO-IC, `io-aic` IO-AIC, "
        "`fuzzy-io-aic` Fuzzy-IO-AIC, `fo-ic` FO-IC, `fo-aic` FO-AIC, `fuzzy-fo-aic` Fuzzy-FO-AIC; "
        "every FO law runs through the paper's IOA unless stated.\n"
    )


def _comparisons(rep: Report, runs: Runs, onedof, puma, names) -> None:
    plt = _plt()
    rep.text("## 1. The six strategies (Figs. 11, 12, 13)\n")
    for plant, scs, fig_name, title in (
        ("onedof", onedof, "fig11_12_onedof.png", "Figs. 11-12: 1-DOF (section 4.2), six strategies"),
        ("puma", puma, "fig13_puma560.png", "Fig. 13: PUMA 560 polishing (section 4.3), six strategies"),
    ):
        fig, axes = plt.subplots(3, 2, figsize=(12, 11))
        found = {}
        for row, p in enumerate(PROFILES):
            results = [runs[(plant, p, n)] for n in names]
            found[p] = _force_panels(axes[row, 0], axes[row, 1], results, scs[p].timing.contact_stage_s, IO_COLORS)
            axes[row, 0].set_title(f"{p}: contact stage")
            axes[row, 1].set_title(f"{p}: tracking stage")
        _legend_outside(fig, axes[0, 1])
        fig.suptitle(title)
        rep.figure(fig, fig_name, title + "." + _coincidence_note(found))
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


def _alpha_section(rep: Report, runs: Runs, onedof) -> None:
    plt = _plt()
    rep.text("## 2. Fractional order sweep (section 4.1, Fig. 10)\n")
    fig, axes = plt.subplots(3, 2, figsize=(12, 11))
    cmap = plt.get_cmap("viridis")
    rows = []
    found = {}
    for row, p in enumerate(PROFILES):
        results = [runs[("alpha", p, "io-aic")]] + [runs[("alpha", p, a)] for a in ALPHAS]
        colors = {r.spec.label: (cmap(i / len(ALPHAS)) if i else "tab:red") for i, r in enumerate(results)}
        # a sweep's neighbours are close by design: only identical curves are drawn apart
        found[p] = _force_panels(axes[row, 0], axes[row, 1], results, onedof[p].timing.contact_stage_s, colors, overlap_fraction=0.0)
        axes[row, 0].set_title(f"{p}: contact stage")
        axes[row, 1].set_title(f"{p}: tracking stage")
        ov = [runs[("alpha", p, a)].metrics["overshoot_pct"] for a in ALPHAS]
        rms = [runs[("alpha", p, a)].metrics["rms_error_pct"] for a in ALPHAS]
        rows.append((p, ov, rms))
        falls = all(ov[i] >= ov[i + 1] - 1e-9 for i in range(len(ov) - 1))
        rep.claim(
            f"4.1 ({p})",
            "overshoot falls as alpha falls (FO-AIC)",
            f"overshoot at alpha 1.9 .. 1.1: {ov[0]:.1f} .. {ov[-1]:.1f} % ({'monotone' if falls else 'not monotone'})",
            "holds" if falls and ov[-1] < ov[0] else ("partly" if ov[-1] < ov[0] else "does not hold"),
            "holds if overshoot_pct does not rise as alpha falls and ends lower; partly if it only ends lower",
        )
        spread = max(rms) / max(min(rms), 1e-12)
        rep.claim(
            f"4.1 ({p})",
            "tracking barely changes with alpha ('a slight improvement, but not much')",
            f"rms error over alpha: {min(rms):.2f} .. {max(rms):.2f} % (max/min {spread:.2f})",
            "holds" if spread < 2.0 else "does not hold",
            "holds if the largest rms_error_pct over the sweep is under twice the smallest",
        )
    _legend_outside(fig, axes[0, 1])
    fig.suptitle("Fig. 10: FO-AIC for alpha = 1.9 .. 1.1 and IO-AIC, 1-DOF")
    rep.figure(fig, "fig10_alpha_sweep.png", "Fig. 10: FO-AIC alpha sweep against IO-AIC (constant, slope, sine)." + _coincidence_note(found))
    lines = ["| profile | " + " | ".join(f"a={a:g}" for a in ALPHAS) + " |", "|---|" + "---:|" * len(ALPHAS)]
    for p, ov, rms in rows:
        lines.append(f"| {p} overshoot % | " + " | ".join(f"{v:.1f}" for v in ov) + " |")
        lines.append(f"| {p} rms error % | " + " | ".join(f"{v:.2f}" for v in rms) + " |")
    rep.text("\n".join(lines) + "\n")


def _bode_section(rep: Report, base: Scenario) -> None:
    plt = _plt()
    m, b = base.strategy.impedance.mass, base.strategy.impedance.damping
    w = np.logspace(-1, 3.5, 400)
    s = 1j * w
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for alpha, color in zip((2.0, 1.8, 1.6, 1.4, 1.2), ("tab:red", "tab:orange", "tab:green", "tab:blue", "tab:purple")):
        y = 1.0 / (m * s**alpha + b * s)
        ax_m.semilogx(w, 20 * np.log10(np.abs(y)), color=color, label=f"alpha={alpha:g}" + (" (IO-AIC)" if alpha == 2 else ""))
        ax_p.semilogx(w, np.degrees(np.angle(y)), color=color)
        if alpha < 2:
            beta = alpha - 1.0
            y_ioa = beta / (m * s**2 + b * s) + (1 - beta) / (b * s)
            ax_m.semilogx(w, 20 * np.log10(np.abs(y_ioa)), color=color, ls=":", lw=1)
            ax_p.semilogx(w, np.degrees(np.angle(y_ioa)), color=color, ls=":", lw=1)
    ax_m.set_ylabel("|Y| [dB re 1 m/N]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("w [rad/s]")
    ax_m.legend(fontsize=8)
    for ax in (ax_m, ax_p):
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"Fig. 4: admittance Y = 1/(m s^a + b s), m = {m:g}, b = {b:g}; dotted: the IOA of eq. 6")
    rep.text("## 3. Frequency responses (Figs. 4 and 6)\n")
    rep.figure(fig, "fig4_bode.png", "Fig. 4: Bode diagram of FO-AIC (solid) and its IOA (dotted) against IO-AIC")


def _fig6_section(rep: Report, base: Scenario) -> None:
    plt = _plt()
    m, b = base.strategy.impedance.mass, base.strategy.impedance.damping
    k_e = base.surface.stiffness_n_per_m
    beta = base.strategy.fractional.beta
    w = np.logspace(0, 3, 500)
    s = 1j * w
    fig, ax = plt.subplots(figsize=(8, 4.5))
    peaks = []
    for gamma in (1.0, 2.0, 4.0, 8.0):
        mm, bb = m / (gamma * beta), b / (gamma * beta * (1 - beta))
        h = k_e / (mm * s**2 + bb * s + k_e)
        mag = np.abs(h)
        peaks.append((gamma, float(w[np.argmax(mag)]), float(mag.max())))
        ax.semilogx(w, 20 * np.log10(mag), label=f"gamma={gamma:g}: M={mm:.3g}, B={bb:.3g}")
    ax.set_xlabel("w [rad/s]")
    ax.set_ylabel("|f_e / f_r| [dB]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 6: closed-loop force response as inertia and damping fall together (beta = {beta:g}, k_e = {k_e:g})")
    rep.figure(fig, "fig6_inertia_damping.png", "Fig. 6: frequency response for decreasing inertia and damping")
    # a resonance is a peak above the low-frequency gain (0 dB) inside the band
    resonant = [(g, wp, mp) for g, wp, mp in peaks if mp > 1.0 + 1e-6 and wp > w[0]]
    rising = all(peaks[i][2] <= peaks[i + 1][2] + 1e-12 for i in range(len(peaks) - 1))
    freq_up = all(resonant[i][1] <= resonant[i + 1][1] for i in range(len(resonant) - 1))
    measured = ", ".join(
        f"gamma {g:g}: " + (f"peak {20 * math.log10(mp):.2f} dB at {wp:.0f} rad/s" if (g, wp, mp) in resonant else "no resonance (overdamped)")
        for g, wp, mp in peaks
    )
    rep.claim(
        "3.2 (Fig. 6)",
        "lowering inertia and damping together (beta fixed) raises the resonance amplitude and frequency",
        measured,
        "holds" if rising and freq_up and len(resonant) >= 2 else ("partly" if rising and resonant else "does not hold"),
        "holds if the peak gain grows with gamma and, where a resonance exists (two at least), so does its frequency; "
        "partly if only the gain grows",
    )


def _ioa_section(rep: Report, runs: Runs, onedof) -> None:
    plt = _plt()
    rep.text("## 4. The integer-order approximation (Fig. 5, eq. 6 vs eq. 9)\n")
    keys = [("ioa", "parallel"), ("ioa", "effective"), ("gl", "paper"), ("oustaloup", "paper")]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5))
    lines = [
        "| profile | IOA (eq. 6) vs GL | IOA (eq. 6) vs Oustaloup | GL vs Oustaloup | IOA eq. 9 vs eq. 6 |",
        "|---|---:|---:|---:|---:|",
    ]
    found = {}
    for row, p in enumerate(("constant", "sine")):
        res = [runs[("operator", p, *k)] for k in keys]
        found[p] = _force_panels(axes[row, 0], axes[row, 1], res, onedof[p].timing.contact_stage_s)
        axes[row, 0].set_title(f"{p}: contact stage")
        axes[row, 1].set_title(f"{p}: tracking stage")
        f = {k: runs[("operator", p, *k)].traces["f_e"] for k in keys}
        fd = float(np.mean(runs[("operator", p, *keys[0])].traces["f_d"]))

        def rel(a, b, f=f, fd=fd):
            return 100.0 * float(np.sqrt(np.mean((f[a] - f[b]) ** 2))) / fd

        e_gl = rel(keys[0], keys[2])
        e_ou = rel(keys[0], keys[3])
        e_ref = rel(keys[2], keys[3])
        e_form = rel(keys[1], keys[0])
        lines.append(f"| {p} | {e_gl:.2f} % | {e_ou:.2f} % | {e_ref:.2f} % | {e_form:.2f} % |")
        rep.claim(
            f"3.1.2 ({p})",
            "the IOA reproduces the FO-AIC response closely enough to replace it (Fig. 5)",
            f"rms difference of f_e, IOA vs GL {e_gl:.2f} %, vs Oustaloup {e_ou:.2f} % of f_d (GL vs Oustaloup {e_ref:.2f} %)",
            "holds" if max(e_gl, e_ou) < 5.0 else ("partly" if min(e_gl, e_ou) < 5.0 else "does not hold"),
            "holds if the rms difference to both true operators is under 5 % of f_d",
        )
        rep.claim(
            f"3.2 eq. 7-9 ({p})",
            "the effective law of eq. 9 is the parallel IOA of eq. 6 rewritten (with gamma = 1)",
            f"rms difference of f_e between the two forms: {e_form:.2f} % of f_d",
            "holds" if e_form < 1.0 else "does not hold",
            "holds if the two forms' responses differ by under 1 % of f_d rms (eq. 7 inverts a sum as a sum of inverses)",
        )
    _legend_outside(fig, axes[0, 1])
    fig.suptitle("Fig. 5: FO-AIC through the IOA (both forms), Grunwald-Letnikov and Oustaloup, 1-DOF")
    rep.figure(fig, "fig5_ioa_operators.png", "Fig. 5: IOA effects of FO-AIC." + _coincidence_note(found))
    rep.text("IOA error against the true fractional operators on the same runs (rms of the force difference, % of mean f_d):\n\n" + "\n".join(lines) + "\n")


def _fuzzy_section(rep: Report, runs: Runs, onedof) -> None:
    plt = _plt()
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
    lines = ["| run | overshoot % | rms error % |", "|---|---:|---:|"]
    for p in ("constant", "sine"):
        for n in ("fuzzy-io-aic", "fuzzy-fo-aic"):
            for key, name in (((("onedof", p, n)), "paper"), ((("affine", p, n)), "affine")):
                m = runs[key].metrics
                lines.append(f"| {p} {n} {name} | {format_value(m['overshoot_pct'], 3)} | {format_value(m['rms_error_pct'], 3)} |")
        r = runs[("fuzzy-parallel", p)].metrics
        lines.append(f"| {p} fuzzy-fo-aic paper, IOA eq. 6 instead of eq. 9 | {format_value(r['overshoot_pct'], 3)} | {format_value(r['rms_error_pct'], 3)} |")
    rep.text("\n".join(lines) + "\n")


def _tab2_section(rep: Report, runs: Runs, base: Scenario) -> None:
    plt = _plt()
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
            rep.claim(
                "3.4 Tab. 2",
                f"{title}: {label} {'rises' if want > 0 else 'falls'}",
                f"{label}: " + ", ".join(format_value(x, 3) for x in series) + f" -> {({1: 'rises', -1: 'falls', 0: 'no clear trend'})[d]}",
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


def _bound_section(rep: Report, base: Scenario, reduced: bool) -> None:
    plt = _plt()
    m, b = base.strategy.impedance.mass, base.strategy.impedance.damping
    k_e = base.surface.stiffness_n_per_m
    sim_s = 8.0 if reduced else 20.0
    rep.text(
        "## 7. The sigma bound, eq. (38), against the true stability boundary\n\n"
        f"Sampled closed loop of Fig. 7 (ideal position loop, bilateral spring k_e = {k_e:g} N/m), m = {m:g}, "
        f"b = {b:g}; the law as implemented (backward differences, the adaptive term of eq. 10 with a one-sample "
        "delay). The boundary is where the spectral radius of the loop's transition matrix reaches 1 "
        f"(`fuzzy_foaic/stability.py`); each is confirmed by simulating the implemented strategy for {sim_s:g} s at "
        "0.97 and 1.03 times it (the force error must decay below and grow above).\n"
    )
    lines = ["| law | beta | gamma | T [ms] | eq. 38 | true boundary | eq. 38 / true | b T/((1-beta) m + b T) | simulation |", "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    ratios = []
    unsafe = []
    confirmed = 0
    total = 0
    cases = [("io-aic", None, 1.0, t) for t in (0.001, 0.004)] + [("eq. 9", be, g, t) for be, g, t in BOUND_GRID]
    # outside the grid: gamma beta (1 - beta) > 1, where eq. 38 goes past the boundary
    cases += [("eq. 9*", 0.5, 8.0, 0.004), ("eq. 9*", 0.7, 8.0, 0.004)]
    for kind, beta, gamma, t in cases:
        if kind == "io-aic":  # the IO-AIC law and its bound
            law = SampledLaw.io_aic(m, b, t, k_e)
            paper = sigma_bound_io(m, b, t)
            rederived = paper
        else:
            law = SampledLaw.effective_ioa(m, b, beta, gamma, t, k_e)
            paper = sigma_bound_eq38(m, b, t, beta, gamma)
            rederived = sigma_bound_eq38_rederived(m, b, t, beta)
        true = law.sigma_boundary()
        ok = _confirm(kind, m, b, beta, gamma, t, k_e, true, sim_s)
        total += 1
        confirmed += ok
        ratio = paper / true
        ratios.append((kind, beta, gamma, t, ratio))
        if ratio > 1.0 + 1e-6 and kind == "eq. 9":
            unsafe.append((beta, gamma, t, ratio))
        lines.append(
            f"| {kind} | {format_value(beta, 3)} | {gamma:g} | {t * 1e3:g} | {paper:.4g} | {true:.4g} | {ratio:.3f} | {rederived:.4g} | "
            f"{'confirmed' if ok else 'NOT confirmed'} |"
        )
    rep.text("\n".join(lines) + "\n\n`eq. 9*`: outside the issue's grid, added to show eq. 38 where gamma beta (1 - beta) > 1.\n")
    fig, ax = plt.subplots(figsize=(10, 4))
    labels = [("IO" if k == "io-aic" else f"b{be:g} g{g:g}") + f" T{t * 1e3:g}" for k, be, g, t, _ in ratios]
    ax.bar(range(len(ratios)), [r[-1] for r in ratios], color=["tab:red" if r[-1] > 1.0 + 1e-6 else "tab:blue" for r in ratios])
    ax.axhline(1.0, color="k", lw=1)
    ax.set_xticks(range(len(ratios)))
    ax.set_xticklabels(labels, rotation=90, fontsize=7)
    ax.set_ylabel("eq. 38 / true boundary")
    fig.suptitle("sigma bound: eq. 38 relative to the true stability boundary (above 1: eq. 38 admits unstable sigma)")
    rep.figure(fig, "fig_sigma_bound.png", "eq. 38 against the true sigma boundary")
    eq38 = [r for r in ratios if r[0] == "eq. 9"]
    beyond = [r for r in ratios if r[0] == "eq. 9*"]
    lo, hi = min(r[-1] for r in eq38), max(r[-1] for r in eq38)
    rep.claim(
        "3.3.3 eq. 38",
        "eq. 38 bounds sigma for a stable loop (a sufficient condition)",
        f"eq. 38 / true boundary from {lo:.3f} to {hi:.3f} over the grid; "
        + (f"{len(unsafe)} case(s) above 1 (eq. 38 admits an unstable sigma)" if unsafe else "never above 1")
        + "; beyond it " + ", ".join(f"beta {be:g}, gamma {g:g}: {r:.2f}" for _, be, g, _, r in beyond),
        "holds" if not unsafe and all(r[-1] <= 1 for r in beyond) else "partly",
        "holds if eq. 38 never exceeds the true boundary, on the grid and beyond it; partly if it does somewhere",
    )
    rederived_match = all(
        abs(sigma_bound_eq38_rederived(m, b, t, be) / SampledLaw.effective_ioa(m, b, be, g, t, ke).sigma_boundary() - 1) < 1e-4
        for be, g, t in BOUND_GRID
        for ke in (k_e / 4.0, k_e, 4.0 * k_e)
    )
    rep.claim(
        "3.3.3 eq. 38",
        "eq. 38 is the boundary (tight)",
        "the true boundary is b T / ((1 - beta) m + b T) on the whole grid, independent of gamma and of k_e "
        f"(checked at {k_e / 4:g}, {k_e:g}, {4 * k_e:g} N/m); eq. 38 is that times gamma beta (1 - beta)"
        if rederived_match
        else f"ratios {lo:.3f} .. {hi:.3f}",
        "does not hold" if abs(hi - 1) > 1e-3 or abs(lo - 1) > 1e-3 else "holds",
        "holds if eq. 38 / true boundary is 1 within 0.1 % everywhere",
    )
    io = [r for r in ratios if r[0] == "io-aic"]
    rep.claim(
        "3.3.3 (IO-AIC)",
        "the IO-AIC bound b T / (m + b T) (Jung 2004) is the boundary",
        ", ".join(f"T = {t * 1e3:g} ms: ratio {r:.4f}" for _, _, _, t, r in io),
        "holds" if all(abs(r - 1) < 1e-3 for *_, r in io) else "does not hold",
        "holds if bound / true boundary is 1 within 0.1 %",
    )
    rep.claim(
        "3.3.3",
        "the boundaries are confirmed by simulation of the implemented strategies",
        f"{confirmed} of {total} cases decay at 0.97 and grow at 1.03 times the boundary",
        "holds" if confirmed == total else "partly",
        "holds if every case is confirmed",
    )
    unsafe += [(be, g, t, r) for _, be, g, t, r in beyond if r > 1.0 + 1e-6]
    if unsafe:
        rep.text(
            "**Where eq. 38 is wrong.** Redoing eq. (33)-(37) while keeping the factor gamma beta (1 - beta) on the "
            "sigma term (the paper drops it between eq. 33 and eq. 34) gives b T / ((1 - beta) m + b T), which is the "
            "exact boundary of the sampled loop here. Eq. 38 is that value times gamma beta (1 - beta): too "
            "conservative when gamma beta (1 - beta) < 1 and unsafe (admitting unstable sigma) when it exceeds 1: "
            + "; ".join(f"beta {be:g}, gamma {g:g}, T {t * 1e3:g} ms: {r:.2f} x" for be, g, t, r in unsafe)
            + ".\n"
        )
    else:
        rep.text(
            "Redoing eq. (33)-(37) while keeping the factor gamma beta (1 - beta) on the sigma term gives "
            "b T / ((1 - beta) m + b T): eq. 38 is that value times gamma beta (1 - beta).\n"
        )


def _confirm(kind, m, b, beta, gamma, t, k_e, boundary, sim_s) -> bool:
    def peak(fraction: float, start: float, stop: float) -> float:
        if kind == "io-aic":
            adm = MassDamperSpring(m, b, 0.0, t)
        else:
            adm = IOAEffective(m, b, 0.0, beta, t)
        strat = AdmittanceStrategy(adm, ConstantSigma(fraction * boundary), PrePID(PIDParams(kp=gamma), t))
        r = simulate_linear(strat, sim_s, 10.0, k_e, bilateral=True)
        e = np.abs(r["f_e"] - 10.0)
        n = len(e)
        return float(e[int(start * n) : int(stop * n)].max())

    below = peak(0.97, 0.9, 1.0) < peak(0.97, 0.4, 0.5)
    above = peak(1.03, 0.9, 1.0) > peak(1.03, 0.4, 0.5)
    return below and above


def _write(rep: Report, onedof, puma) -> None:
    verdicts = {"holds": 0, "partly": 0, "does not hold": 0}
    for c in rep.claims:
        verdicts[c.verdict] += 1
    lines = [
        "## Claims of the paper, checked\n",
        f"{verdicts['holds']} hold, {verdicts['partly']} partly, {verdicts['does not hold']} do not hold "
        f"(of {len(rep.claims)}). Each verdict follows the stated rule from the measured figure.\n",
        "| # | section | claim | measured here | verdict | rule |",
        "|---:|---|---|---|---|---|",
    ]
    for i, c in enumerate(rep.claims, 1):
        lines.append(f"| {i} | {c.ref} | {c.text} | {c.measured} | **{c.verdict}** | {c.rule} |")
    claims_md = "\n".join(lines) + "\n"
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
    body = [rep.sections[0], claims_md, *rep.sections[1:], "\n".join(prov) + "\n"]
    write_atomic(rep.out_dir / "REPORT.md", "\n".join(body))


__all__ = ["build_report"]
