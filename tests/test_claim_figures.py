"""The figure of a claim's outcome against its deciding key: the hold fraction within each level of
the key (each choice; the quartiles of a numeric key's drawn values) with Wilson intervals, on
constructed samples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzy_foaic.report.claim_figures import (
    claim_figure_name,
    hold_by_level,
    key_levels,
    linked_cell,
    outcome_by_key_figure,
)
from fuzzy_foaic.report.deciding_key import decide
from fuzzy_foaic.report.document import Report
from fuzzy_foaic.study import load_study
from fuzzy_foaic.study.stats import wilson_interval

STUDY = Path(__file__).resolve().parent.parent / "scenarios" / "studies" / "onedof-paper-choices.toml"


@pytest.fixture(scope="module")
def vary():
    return {d.key: d for d in load_study(STUDY).vary}


def test_a_choice_key_has_one_level_per_choice(vary):
    approach = vary["plant.approach"]
    drawn = ["step", "ramp", "ramp", "step", "ramp"]
    held = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    rows = hold_by_level(key_levels(approach, drawn), held)
    assert [r[0] for r in rows] == ['= "step"', '= "ramp"']
    assert rows[0][1:] == (0.0, *wilson_interval(0, 2), 2)
    assert rows[1][1] == pytest.approx(2 / 3) and rows[1][2:4] == wilson_interval(2, 3) and rows[1][4] == 3


def test_a_numeric_key_has_its_quartiles_as_levels(vary):
    kp = vary["plant.kp"]
    drawn = list(np.linspace(10000.0, 60000.0, 8))  # two samples in each quartile
    held = np.array([1, 1, 1, 0, 0, 0, 0, 0], dtype=float)
    levels = key_levels(kp, drawn)
    assert len(levels) == 4 and [int(m.sum()) for _, m in levels] == [2, 2, 2, 2]
    assert np.logical_or.reduce([m for _, m in levels]).all()  # every sample in one level
    rows = hold_by_level(levels, held)
    assert [r[1] for r in rows] == [1.0, 0.5, 0.0, 0.0]
    assert rows[0][0] == "1e+04 .. 2.25e+04"  # the first quartile of an even spread: 1e4 + 0.25 x 5e4


def test_the_figure_is_written_as_a_png_under_its_stable_name(tmp_path, vary):
    rows = hold_by_level(key_levels(vary["plant.approach"], ["step", "ramp"]), np.array([0.0, 1.0]))
    rep = Report(tmp_path)
    name = rep.save(outcome_by_key_figure("a claim", "plant.approach", rows), claim_figure_name("onedof", 3))
    assert name == "fig_claim_onedof_3.png" and rep.figures == [name]
    assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_decided_key_s_cell_links_to_its_figure_which_exists(tmp_path, vary):
    decision = decide({"plant.approach": {"ST": 0.8, "ST_conf": 0.05}, "plant.kp": {"ST": 0.1, "ST_conf": 0.05}}, 256)
    assert decision.decided
    rep = Report(tmp_path)
    drawn, held = ["step", "ramp"] * 4, np.array([0.0, 1.0] * 4)
    cell = linked_cell(rep, decision, vary["plant.approach"], drawn, held, "a claim", claim_figure_name("puma560", 1))
    assert cell == "[`plant.approach` (ST 0.80 +- 0.05)](fig_claim_puma560_1.png)"
    assert (tmp_path / "fig_claim_puma560_1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
