"""The report's section 7: the sigma bound of eq. (38) against the true stability boundary of the sampled loop."""

from __future__ import annotations

import numpy as np

from ..bench.results import format_value
from ..control.admittance import IOAEffective, MassDamperSpring
from ..control.builtin_laws import AdmittanceStrategy, PIDParams, PrePID
from ..control.linear_contact import simulate_linear
from ..control.sigma import (
    ConstantSigma,
    sigma_bound_eq38,
    sigma_bound_eq38_rederived,
    sigma_bound_io,
)
from ..control.stability import SampledLaw
from ..scenario import Scenario
from .document import Report
from .plotting import pyplot

BOUND_GRID = [(beta, gamma, t) for t in (0.001, 0.004) for beta in (0.3, 0.5, 0.7, 0.9) for gamma in (1.0, 2.0, 4.0)]


CASES = [("io-aic", None, 1.0, t) for t in (0.001, 0.004)] + [("eq. 9", be, g, t) for be, g, t in BOUND_GRID] + [
    ("eq. 9*", 0.5, 8.0, 0.004), ("eq. 9*", 0.7, 8.0, 0.004),
]  # fmt: skip
"""The cases of the table: the IO-AIC law at both periods, eq. 9 on :data:`BOUND_GRID`, and, outside
the grid (``eq. 9*``), gamma beta (1 - beta) > 1, where eq. 38 goes past the boundary."""


def bound_section(rep: Report, base: Scenario, reduced: bool) -> None:
    """Section 7: eq. 38 against the true boundary on every case, its figure and its claims."""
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
    lines, ratios, confirmed = _bound_table(m, b, k_e, sim_s)
    rep.text("\n".join(lines) + "\n\n`eq. 9*`: outside the issue's grid, added to show eq. 38 where gamma beta (1 - beta) > 1.\n")
    rep.figure(_ratio_figure(ratios), "fig_sigma_bound.png", "eq. 38 against the true sigma boundary")
    unsafe = _bound_claims(rep, m, b, k_e, ratios, confirmed)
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


def _bound_table(m: float, b: float, k_e: float, sim_s: float) -> tuple[list[str], list[tuple], int]:
    """The table's lines over :data:`CASES`, each case's ``(kind, beta, gamma, T, eq. 38 / true)`` and
    how many cases the simulation confirms."""
    lines = ["| law | beta | gamma | T [ms] | eq. 38 | true boundary | eq. 38 / true | b T/((1-beta) m + b T) | simulation |", "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    ratios = []
    confirmed = 0
    for kind, beta, gamma, t in CASES:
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
        confirmed += ok
        ratio = paper / true
        ratios.append((kind, beta, gamma, t, ratio))
        lines.append(
            f"| {kind} | {format_value(beta, 3)} | {gamma:g} | {t * 1e3:g} | {paper:.4g} | {true:.4g} | {ratio:.3f} | {rederived:.4g} | "
            f"{'confirmed' if ok else 'NOT confirmed'} |"
        )
    return lines, ratios, confirmed


def _ratio_figure(ratios: list[tuple]):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 4))
    labels = [("IO" if k == "io-aic" else f"b{be:g} g{g:g}") + f" T{t * 1e3:g}" for k, be, g, t, _ in ratios]
    ax.bar(range(len(ratios)), [r[-1] for r in ratios], color=["tab:red" if r[-1] > 1.0 + 1e-6 else "tab:blue" for r in ratios])
    ax.axhline(1.0, color="k", lw=1)
    ax.set_xticks(range(len(ratios)))
    ax.set_xticklabels(labels, rotation=90, fontsize=7)
    ax.set_ylabel("eq. 38 / true boundary")
    fig.suptitle("sigma bound: eq. 38 relative to the true stability boundary (above 1: eq. 38 admits unstable sigma)")
    return fig


def _bound_claims(rep: Report, m: float, b: float, k_e: float, ratios: list[tuple], confirmed: int) -> list[tuple]:
    """The section's four claims; returns the cases where eq. 38 admits an unstable sigma
    (``(beta, gamma, T, ratio)``, on the grid and beyond it)."""
    eq38 = [r for r in ratios if r[0] == "eq. 9"]
    beyond = [r for r in ratios if r[0] == "eq. 9*"]
    unsafe = [(be, g, t, r) for kind, be, g, t, r in eq38 if r > 1.0 + 1e-6]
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
        f"{confirmed} of {len(ratios)} cases decay at 0.97 and grow at 1.03 times the boundary",
        "holds" if confirmed == len(ratios) else "partly",
        "holds if every case is confirmed",
    )
    return unsafe + [(be, g, t, r) for _, be, g, t, r in beyond if r > 1.0 + 1e-6]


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
