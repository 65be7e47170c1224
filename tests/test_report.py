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
]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return out, build_report(out, reduced=True, jobs=2).read_text()


def test_every_figure_is_written_and_linked(report):
    out, text = report
    for name in FIGURES:
        path = out / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"]({name})" in text, name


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
