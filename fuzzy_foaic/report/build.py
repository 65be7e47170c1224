"""Assembles the paper reproduction report: runs every section in order and writes ``REPORT.md``.

``make report`` -> ``report/REPORT.md`` and PNG figures; ``make report-quick`` and
``fuzzy-foaic report --reduced`` the same at smaller sizes (:mod:`.sizes`).

Everything comes from this project's own runs, with the parameters of the
scenario files in ``scenarios/`` (the same for every claim; sweeps vary one key
at a time). The report regenerates the paper's Figs. 4, 5, 6, 9, 10, 11, 12 and
13, checks its claims (a verdict per claim, with the rule that decides it),
finds the true stability boundary of sigma against eq. (38), measures the
IOA's error against Grunwald-Letnikov and Oustaloup, checks Tab. 2 by sweeps,
and shows both sigma output maps and both IOA forms. Wall-clock figures are
left out, so re-running gives the same report.

Each section is a module of its own (:mod:`.comparisons`, :mod:`.alpha_sweep`, :mod:`.frequency`,
:mod:`.ioa_accuracy`, :mod:`.fuzzy`, :mod:`.parameter_trends`, :mod:`.stability`, :mod:`.uncertainty`, :mod:`.tuning`,
:mod:`.claims`, :mod:`.provenance`, :mod:`.approach`) adding to one :class:`~.document.Report`; this module plans
the runs (:mod:`.runs`), calls the sections and writes the file. The section modules never import it.
The report opens with "The answer" (:mod:`.answer`), computed from the studies of
:mod:`.uncertainty`, which run later: it is placed right after the header when the file is written.
"""

from __future__ import annotations

from pathlib import Path

from ..assets import scenarios_dir
from ..bench.results import write_atomic
from ..control.builtin_laws import BUILTINS
from ..scenario import Scenario, load_scenario, with_override
from .alpha_sweep import alpha_section
from .answer import answer_section
from .approach import approach_runs, approach_section
from .claims import claims_table
from .comparisons import IO_COLORS as IO_COLORS
from .comparisons import REPORT_METRICS as REPORT_METRICS
from .comparisons import comparisons_section
from .document import Claim as Claim
from .document import Report
from .frequency import bode_section, fig6_section
from .fuzzy import fuzzy_section
from .ioa_accuracy import ioa_section
from .parameter_trends import tab2_section
from .plotting import COINCIDE_N as COINCIDE_N
from .plotting import OVERLAP_FRACTION as OVERLAP_FRACTION
from .plotting import OVERLAP_SHARE as OVERLAP_SHARE
from .plotting import OVERLAY_STYLES as OVERLAY_STYLES
from .plotting import overlapping as overlapping
from .progress import Progress
from .provenance import provenance
from .runs import ALPHAS, BETA_SWEEP, KP_SWEEP, PROFILES, SIGMA_SWEEP, Runs
from .sizes import COSTS, SHORT_RUNS, ReportSize, about, size_named, size_note, stage_s, total_s
from .stability import BOUND_GRID as BOUND_GRID
from .stability import bound_section


def _scenario(name: str, short_runs: bool, overrides: dict | None = None) -> Scenario:
    extra = dict(overrides or {})
    if short_runs:
        extra.update(SHORT_RUNS)
    return load_scenario(scenarios_dir() / f"{name}.toml", extra)


def _variant(sc: Scenario, **keys) -> Scenario:
    for key, value in keys.items():
        sc = with_override(sc, key.replace("__", "."), value)
    return sc


def build_report(out_dir: Path, size: str | ReportSize = "full", jobs: int = 2, fresh: bool = False,
                 progress: Progress | None = None) -> Path:
    """Run everything, write the figures and ``REPORT.md`` into ``out_dir``; return its path.
    ``size``: ``full``, ``quick`` or ``reduced`` (:mod:`.sizes`). Studies and tuning already in
    ``out_dir`` with the same inputs are reused unless ``fresh`` (:mod:`.stage_reuse`);
    ``progress`` shows the stages and their expected times (default: silent)."""
    from .tuning import tuning_section  # every built-in tuned with the same budget, judged on held-out scenarios
    from .uncertainty import study_runs, uncertainty_section  # the comparative claims over the paper-choices studies

    size = size if isinstance(size, ReportSize) else size_named(size)
    out_dir.mkdir(parents=True, exist_ok=True)
    rep = Report(out_dir, size, fresh, progress or Progress(enabled=False))
    costs = COSTS[size.short_runs]
    rep.progress.announce(
        f"report: {size.name} size ({size.command}; base samples {size.onedof_samples} and {size.puma_samples}), "
        f"expected {about(total_s(costs, study_runs(size), jobs))} in all with --jobs {jobs}, less where stages are reused"
    )
    runs, onedof, puma = _plan_runs(size.short_runs)
    with rep.progress.stage("runs of the figures and sweeps", len(runs.specs), expected=about(stage_s(costs.runs_s, jobs))) as stage:
        runs.execute(jobs, lambda _: stage.advance())

    base = onedof["constant"]
    rep.text(_header(size))
    with rep.progress.stage("figures and tables of the runs", expected=about(costs.figures_s)):
        comparisons_section(rep, runs, onedof, puma, NAMES)
        alpha_section(rep, runs, onedof)
        bode_section(rep, base)
        ioa_section(rep, runs, onedof)
        fig6_section(rep, base)
        fuzzy_section(rep, runs, onedof)
        tab2_section(rep, runs, base)
        approach_section(rep, runs, base)
    with rep.progress.stage("stability boundary of sigma", expected=about(costs.stability_s)):
        bound_section(rep, base, size.short_runs)
    rep.opening.append(answer_section(uncertainty_section(rep, jobs)))  # computed here, placed first
    tuning_section(rep, size.short_runs, jobs)
    with rep.progress.stage("REPORT.md", expected=about(1.0)):
        _write(rep, onedof, puma)
    return out_dir / "REPORT.md"


NAMES = [b.name for b in BUILTINS]


def _plan_runs(short_runs: bool) -> tuple[Runs, dict[str, Scenario], dict[str, Scenario]]:
    """Every run of the figures and sweeps (not yet run), and the 1-DOF and PUMA 560 base scenarios
    by force profile."""
    runs = Runs()
    names = NAMES
    onedof = {p: _scenario(f"onedof-{p}", short_runs) for p in PROFILES}
    puma = {p: _scenario(f"puma560-{p}", short_runs) for p in PROFILES}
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
    approach_runs(runs, base)
    return runs, onedof, puma


def _header(size: ReportSize) -> str:
    note = f"\n> {size_note(size)}\n" if size_note(size) else ""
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



def _write(rep: Report, onedof, puma) -> None:
    claims_md = claims_table(rep)
    body = [rep.sections[0], *rep.opening, claims_md, *rep.sections[1:], provenance(onedof, puma)]
    write_atomic(rep.out_dir / "REPORT.md", "\n".join(body))


__all__ = ["build_report"]
