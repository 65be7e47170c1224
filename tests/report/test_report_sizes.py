"""The report's three sizes (full, quick, reduced), the options that choose one, what the report
says of a reduced size, and the expected time of each stage from the table of measured costs
(pure arithmetic; nothing is timed)."""

from __future__ import annotations

import io
import math

import pytest
from conftest import one_error_line

from fuzzy_foaic.report.progress import Progress
from fuzzy_foaic.report.sizes import (
    COSTS,
    FULL,
    SIZES,
    about,
    expected_s,
    size_named,
    size_note,
    stage_s,
    study_s,
    total_s,
    workers,
)
from fuzzy_foaic.report.uncertainty import study_runs


def test_the_three_sizes_and_their_samples():
    assert FULL is SIZES["full"] and FULL.command == "make report"
    assert (FULL.onedof_samples, FULL.puma_samples, FULL.short_runs) == (256, 256, False)
    quick = SIZES["quick"]
    assert (quick.command, quick.onedof_samples, quick.puma_samples, quick.short_runs) == ("make report-quick", 32, 16, False)
    reduced = SIZES["reduced"]
    assert (reduced.onedof_samples, reduced.puma_samples, reduced.short_runs) == (2, 2, True)
    with pytest.raises(ValueError, match="report size 'huge': allowed: full, quick, reduced"):
        size_named("huge")


def test_the_full_size_gives_each_claim_512_independent_samples():
    """A Saltelli design of base sample N has N (D + 2) samples a strategy, 2 N of them independent."""
    runs = study_runs(FULL)
    assert runs == {"onedof": 256 * (14 + 2) * 6, "puma560": 256 * (13 + 2) * 6}
    assert study_runs(SIZES["quick"]) == {"onedof": 32 * 16 * 6, "puma560": 16 * 15 * 6}


def test_a_reduced_size_says_so_and_names_the_full_sizes():
    assert size_note(FULL) == ""
    for name in ("quick", "reduced"):
        note = size_note(SIZES[name])
        s = SIZES[name]
        assert f"**{name.capitalize()} report**" in note and "its sizes are reduced" in note
        assert f"base samples {s.onedof_samples} (1-DOF) and {s.puma_samples} (PUMA 560)" in note
        assert "(`make report`) uses base samples 256 and 256 (512 and 512 independent samples)" in note
    assert "short runs (1.5 s, contact stage 0.5 s)" in size_note(SIZES["reduced"])


def test_a_study_s_expected_time_is_runs_times_the_cost_per_run_over_the_processes():
    paper = COSTS[False]
    assert expected_s(24576, 0.042, 2) == pytest.approx(24576 * 0.042 / 2)  # 516 s
    assert study_s(paper, "onedof", 24576, jobs=2, cores=2) == pytest.approx(24576 * paper.onedof_run_s / 2)
    assert study_s(paper, "puma560", 23040, jobs=2, cores=2) == pytest.approx(23040 * paper.puma_run_s / 2)
    assert study_s(paper, "onedof", 1000, jobs=8, cores=2) == study_s(paper, "onedof", 1000, jobs=2, cores=2)
    assert study_s(paper, "onedof", 1000, jobs=1, cores=2) == pytest.approx(1000 * paper.onedof_run_s)
    assert workers(4, cores=16) == 4 and workers(4, cores=2) == 2
    # a stage measured on 2 processes takes twice as long on one
    assert stage_s(paper.tuning_s, jobs=1, cores=2) == pytest.approx(2 * paper.tuning_s)
    total = total_s(paper, {"onedof": 24576, "puma560": 23040}, jobs=2, cores=2)
    assert total == pytest.approx((24576 * paper.onedof_run_s + 23040 * paper.puma_run_s) / 2 + paper.runs_s + paper.tuning_s + paper.figures_s + paper.stability_s)
    with pytest.raises(ValueError, match="processes = 0"):
        expected_s(10, 0.1, 0)
    with pytest.raises(ValueError, match="plant 'ur5'"):
        paper.study_run_s("ur5")


def test_a_duration_is_said_in_seconds_below_90_and_in_minutes_above():
    assert about(0.2) == "about 1 s" and about(40.4) == "about 40 s" and about(89.0) == "about 89 s"
    assert about(516.096) == "about 9 min" and about(1152.0) == "about 19 min"
    with pytest.raises(ValueError, match="seconds = nan"):
        about(math.nan)


def test_a_stage_line_says_its_expected_time_before_it_runs():
    log = io.StringIO()
    progress = Progress(stages=2, stream=log)
    with progress.stage("study onedof-paper-choices", 24576, expected=about(516.096)):
        assert log.getvalue() == "report [1/2] study onedof-paper-choices: 24576 runs, expected about 9 min ..."
    with progress.stage("REPORT.md", expected="about 1 s"):
        pass
    assert log.getvalue().splitlines()[1].startswith("report [2/2] REPORT.md: expected about 1 s ...")


def test_quick_and_reduced_are_exclusive_in_one_line(capsys, tmp_path):
    from fuzzy_foaic.cli import build_parser, main

    with pytest.raises(SystemExit) as info:
        main(["report", "--quick", "--reduced", "--out", str(tmp_path / "r")])
    assert info.value.code == 2
    err = one_error_line(capsys.readouterr().err)
    assert "--reduced: not allowed with argument --quick" in err
    assert not (tmp_path / "r").exists()
    parser = build_parser()
    assert parser.parse_args(["report"]).size == "full"
    assert parser.parse_args(["report", "--quick"]).size == "quick"
    assert parser.parse_args(["report", "--reduced"]).size == "reduced"
