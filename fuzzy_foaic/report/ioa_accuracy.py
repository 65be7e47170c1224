"""The report's section 4: the IOA's error against Grunwald-Letnikov and Oustaloup, and eq. 6 against eq. 9 (Fig. 5)."""

from __future__ import annotations

import numpy as np

from .document import Report
from .plotting import coincidence_note, force_panels, legend_outside, pyplot
from .runs import Runs


def ioa_section(rep: Report, runs: Runs, onedof) -> None:
    plt = pyplot()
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
        found[p] = force_panels(axes[row, 0], axes[row, 1], res, onedof[p].timing.contact_stage_s)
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
    legend_outside(fig, axes[0, 1])
    fig.suptitle("Fig. 5: FO-AIC through the IOA (both forms), Grunwald-Letnikov and Oustaloup, 1-DOF")
    rep.figure(fig, "fig5_ioa_operators.png", "Fig. 5: IOA effects of FO-AIC." + coincidence_note(found))
    rep.text("IOA error against the true fractional operators on the same runs (rms of the force difference, % of mean f_d):\n\n" + "\n".join(lines) + "\n")
