"""The reproduction report, reduced (short runs): every figure is made, every claim has a verdict."""

import re

import pytest

from fuzzy_foaic.report import build_report

FIGURES = [
    "fig4_bode.png",
    "fig5_ioa_operators.png",
    "fig6_inertia_damping.png",
    "fig9_fuzzy_surface.png",
    "fig10_alpha_sweep.png",
    "fig11_12_onedof.png",
    "fig13_puma560.png",
    "fig_sigma_bound.png",
    "fig_tab2_sweeps.png",
    "fig_output_maps.png",
    "approach_windup.png",
]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return out, build_report(out, size="reduced", jobs=2).read_text()


def test_every_figure_is_written_and_linked(report):
    out, text = report
    for name in FIGURES:
        path = out / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"]({name})" in text, name


def test_the_approach_section_shows_a_ramp_winding_up_beside_a_guarded_approach(report):
    """Fuzzy-FO-AIC from 10 mm at 20 mm/s: on a ramp it integrates the approach and runs away;
    guarded, it hands over at contact and tracks."""
    _, text = report
    section = text.split("## The approach: windup on a ramp, none when guarded", 1)[1].split("\n## ", 1)[0]
    assert re.search(r"^\| ramp \| no \| runaway \|", section, flags=re.M)
    assert re.search(r"^\| guarded \| yes \| - \|", section, flags=re.M)


def test_every_claim_has_a_verdict(report):
    _, text = report
    section = text.split("## Claims of the paper, checked", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if re.match(r"^\| \d+ \|", line)]
    assert len(rows) >= 30
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[4] in ("**holds**", "**partly**", "**does not hold**"), row
        assert cells[3] and cells[5], row  # a measured figure and the rule
    sections = {re.split(r"[ (]", r.strip("|").split("|")[1].strip())[0] for r in rows}
    assert {"3.1.2", "3.3.3", "3.4", "4.1", "4.2", "4.3"} <= sections


def test_report_states_provenance_and_both_variants(report):
    _, text = report
    assert "## Provenance" in text and "scenarios/onedof-constant.toml" in text and "seed 0" in text
    assert "mujoco" in text and "requirements.lock" in text
    assert "affine" in text and "eq. 9" in text and "eq. 6" in text
    assert "Reduced report" in text


def test_claims_under_uncertainty_give_a_fraction_with_an_interval_per_claim(report):
    out, text = report
    section = text.split("## Claims under uncertainty", 1)[1].split("\n## ", 1)[0]
    assert "scenarios/studies/onedof-paper-choices.toml" in section
    assert "scenarios/studies/puma560-paper-choices.toml" in section
    # every claim row: a fraction in [0, 1] (or %) with a 95 % Wilson interval around it
    fractions = re.findall(r"(\d+(?:\.\d+)?) ?%\s*\|?\s*\[(\d+(?:\.\d+)?) ?%, (\d+(?:\.\d+)?) ?%\]", section)
    assert len(fractions) >= 4, section[:2000]
    for value, lo, hi in ((float(a), float(b), float(c)) for a, b, c in fractions):
        assert 0.0 <= lo <= value <= hi <= 100.0
    assert "fig_claims_uncertainty.png" in section and (out / "fig_claims_uncertainty.png").is_file()
    # issue 25: both overshoot readings side by side, the start among the varied keys, the
    # counterfactuals of the failing claims, FO-IC's steady-state lead
    assert section.count("holds in (peak over f_d) | 95 % Wilson | holds in (peak over settled)") >= 4
    assert "`plant.start_offset_m`" in section and "`plant.approach` = \"ramp\"" in section
    assert "What the start condition does to the headline" in section
    assert section.count("**Counterfactuals**") == 2 and "fails at the defaults" in section
    assert section.count("lead is its steady-state error") == 2
    assert "and the smallest peak over its settled force in" in section


def _headline_numbers(out, study: str, reading: str) -> dict:
    """The headline's numbers recomputed from the study's own table and summary in the report's folder."""
    import json

    import numpy as np
    import pyarrow.parquet as pq

    from fuzzy_foaic.report.comparative_claims import HEADLINE, sample_costs
    from fuzzy_foaic.study.sampler import independent_rows
    from fuzzy_foaic.study.stats import wilson_interval

    folder = out / f"study-{study}"
    rows = pq.read_table(folder / "study.parquet").to_pylist()
    summary = json.loads((folder / "summary.json").read_text())
    names = summary["strategies"]
    costs = sample_costs(rows, names, (reading,))
    base = independent_rows("saltelli", len(costs), len(summary["varied"]))
    held = [HEADLINE.holds({"overshoot_pct": costs[i][reading]}) for i in base]
    first = summary["ranking"][reading]["first"]
    instead = max((s for s in names if s != "fuzzy-fo-aic"), key=lambda s: first[s]["p"])
    gaps = [costs[i][reading]["fuzzy-fo-aic"] - costs[i][reading][instead] for i in base]
    gaps = [g for g in gaps if np.isfinite(g)]
    return {"k": sum(held), "n": len(base), "ci": wilson_interval(sum(held), len(base)), "instead": instead,
            "p": first[instead]["p"], "median": float(np.median(gaps)) if gaps else None}  # fmt: skip


def test_the_report_opens_with_the_answer_from_its_studies_own_numbers(report):
    """Right after the header: under each reading and on each plant, the headline's share with its
    Wilson interval, who is first instead and by how much, and what decides it."""
    out, text = report
    assert text.index("## The answer") < text.index("## Claims of the paper, checked") < text.index("## 1.")
    assert text.index("> **Reduced report**") < text.index("## The answer")
    header = text.split("## The answer", 1)[0]
    assert "its sizes are reduced: the paper-choices studies at base samples 2 (1-DOF) and 2 (PUMA 560)" in header
    assert "The full report (`make report`) uses base samples 256 and 256" in header
    answer = text.split("## The answer", 1)[1].split("\n## ", 1)[0]
    parts = answer.split("**Under the peak over the settled force** (`overshoot_settled_pct`):")
    assert len(parts) == 2 and "**Under the peak over f_d (the paper's reading)** (`overshoot_pct`):" in parts[0]
    for part, reading in zip(parts, ("overshoot_pct", "overshoot_settled_pct")):
        lines = [ln for ln in part.splitlines() if ln.startswith("- On ")]
        assert len(lines) == 2, part
        for line, study, case in zip(lines, ("onedof-paper-choices", "puma560-paper-choices"), ("the 1-DOF case", "the PUMA 560")):
            want = _headline_numbers(out, study, reading)
            lo, hi = want["ci"]
            assert line.startswith(f"- On {case}, the headline holds in {want['k'] / want['n']:.0%} [{lo:.0%}, {hi:.0%}] "
                                   f"of its {want['n']} independent samples."), line  # fmt: skip
            assert f"`{want['instead']}`" in line and f"{want['p']:.0%}" in line, line
            if want["median"] is not None:
                assert f"minus `{want['instead']}`'s: median {want['median']:+.1f} percentage points of" in line, line
            assert "What decides it: " in line, line
            decides = line.split("What decides it: ", 1)[1]
            assert decides.startswith(("undecided", "no varied key", "not measured", "`")), line
            if decides.startswith("undecided"):
                assert re.search(r"would need base sample \d+ \(this one: 2\)|not decidable from this variance", decides), line


def test_each_claim_row_names_a_decided_key_with_its_figure_or_says_undecided(report):
    """A "decides" cell is a decided key linked to a figure that exists, or "undecided" with the base
    sample (a power of two above this one) that would decide it, or why there is no index."""
    out, text = report
    section = text.split("## Claims under uncertainty", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if re.match(r"^\| (4\.[23]|headline) \|", ln)]
    assert len(rows) == 10, rows  # 6 claims and the headline on the 1-DOF, 2 and the headline on the PUMA 560
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        outcome, metric = cells[7], cells[8].split(": ", 1)[1]
        for cell in (outcome, metric):
            if cell.startswith("undecided"):
                need = re.search(r"would need base sample (\d+) \(this one: 2\)$", cell)
                assert need or cell.endswith("not decidable from this variance (the top two indices are equal)"), cell
                if need:
                    assert int(need[1]) > 2 and int(need[1]) & (int(need[1]) - 1) == 0, cell
            else:
                assert cell.startswith(("n/a", "[`")), cell
        link = re.fullmatch(r"\[`[^`]+` \(ST [\d.]+ \+- [\d.]+\)\]\((fig_claim_(onedof|puma560)_\d\.png)\)", outcome)
        if outcome.startswith("["):
            assert link and (out / link[1]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", outcome
    for name in re.findall(r"\]\((fig_claim_[a-z0-9]+_\d\.png)\)", text):
        assert (out / name).is_file(), name


def test_the_equal_budget_section_ranks_every_builtin_before_and_after(report):
    _, text = report
    section = text.split("## Tuned with equal budget", 1)[1].split("\n## ", 1)[0]
    for name in ("io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic"):
        assert name in section
    assert "held-out" in section or "test" in section


@pytest.mark.slow  # the default run checks the reuse on one study stage (tests/test_report_reuse.py)
def test_a_second_report_reuses_its_studies_and_tuning_and_says_so(report):
    """Run last (it rebuilds in the same folder): the studies and the tuning whose recorded inputs
    are unchanged are read back, the document is the same byte for byte, and a study whose record
    differs (an edited input or code) is recomputed."""
    import io
    import json

    from fuzzy_foaic.report.progress import Progress
    from fuzzy_foaic.report.stage_reuse import INPUTS_NAME, reusable

    out, text = report
    record = out / "study-onedof-paper-choices" / INPUTS_NAME
    doc = json.loads(record.read_text())
    assert reusable(record.parent, doc, fresh=False) and not reusable(record.parent, doc, fresh=True)
    doc["code_sha256"] = "0" * 64  # as after an edit of the code
    record.write_text(json.dumps(doc))
    log = io.StringIO()
    again = build_report(out, size="reduced", jobs=2, progress=Progress(stream=log)).read_text()
    assert again == text
    lines = log.getvalue().splitlines()
    stages = [ln for ln in lines if ln.startswith("report [")]
    assert len(stages) == 7 and all(f"[{i}/7]" in ln for i, ln in enumerate(stages, 1)), lines
    assert sum("(reused)" in ln for ln in stages) == 2, lines  # the PUMA study and the tuning
    assert not any("onedof-paper-choices" in ln and "reused" in ln for ln in stages), lines
    assert json.loads(record.read_text())["code_sha256"] != "0" * 64  # recorded again after the rerun
