"""The report's section 3: frequency responses of FO-AIC and its IOA, and of falling inertia and damping (Figs. 4, 6)."""

from __future__ import annotations

import math

import numpy as np

from ..scenario import Scenario
from .document import Report
from .plotting import pyplot


def bode_section(rep: Report, base: Scenario) -> None:
    plt = pyplot()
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


def fig6_section(rep: Report, base: Scenario) -> None:
    plt = pyplot()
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
