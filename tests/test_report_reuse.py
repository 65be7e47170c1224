"""The report's reuse of a finished study stage (``fuzzy_foaic.report.stage_reuse``) on a tiny study:
read back while its recorded inputs hold, recomputed after an edit of the code or with
``fresh``, never taken from an interrupted stage; and the stage lines of the progress, with the
stage's expected time (the runs' or a read-back's)."""

import io
import json
from pathlib import Path

import pyarrow.parquet as pq

from fuzzy_foaic.report.document import Report
from fuzzy_foaic.report.progress import Progress
from fuzzy_foaic.report.sizes import READ_BACK, SIZES
from fuzzy_foaic.report.stage_reuse import INPUTS_NAME, study_stage
from fuzzy_foaic.study import load_study

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "scenarios" / "onedof-constant.toml"


def _tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(
        f'[scenario]\nextends = "{BASE}"\nname = "tiny"\n[timing]\nduration_s = 0.4\ncontact_stage_s = 0.2\n'
        '[study]\nsamples = 2\nseed = 3\nsampler = "sobol"\nstrategies = ["io-ic", "fo-aic"]\n'
        '[study.vary]\n"surface.location_error_m" = { uniform = [-0.004, -0.001] }\n'
    )
    return path


def _stage(tmp_path: Path, out: Path, fresh: bool = False):
    log = io.StringIO()
    rep = Report(tmp_path, SIZES["reduced"], fresh=fresh, progress=Progress(stages=1, stream=log))
    plan, table = study_stage(rep, load_study(_tiny(tmp_path)), out, jobs=1, expected_s=lambda runs: 0.5 * runs)
    return plan, table, log.getvalue().strip()


def test_a_study_stage_is_reused_while_its_inputs_hold(tmp_path):
    out = tmp_path / "study-tiny"
    out.mkdir()
    plan, first, line = _stage(tmp_path, out)
    assert plan.ran == 4 and first.num_rows == 4
    assert line.startswith("report [1/1] study tiny: 4 runs, expected about 2 s ...") and "reused" not in line, line
    record = json.loads((out / INPUTS_NAME).read_text())
    assert record["kind"] == "study" and record["fingerprint"] == plan.fingerprint and len(record["code_sha256"]) == 64

    plan, again, line = _stage(tmp_path, out)  # unchanged: read back, nothing run
    assert plan.ran == 0 and again.equals(first) and line.endswith("(reused)"), line
    assert line.startswith(f"report [1/1] study tiny: 4 runs, expected {READ_BACK} ..."), line

    record["code_sha256"] = "0" * 64  # as after an edit of the code
    (out / INPUTS_NAME).write_text(json.dumps(record))
    plan, redone, line = _stage(tmp_path, out)
    assert plan.ran == 4 and redone.equals(first) and "reused" not in line, line

    plan, _, line = _stage(tmp_path, out, fresh=True)  # --fresh: recomputed although it matches
    assert plan.ran == 4 and "reused" not in line, line


def test_an_interrupted_stage_is_not_reused(tmp_path):
    """The record is removed before a stage recomputes and written after it ends, so a stage
    stopped half-way (its table short of rows, no record) is recomputed, never taken as finished."""
    out = tmp_path / "study-tiny"
    out.mkdir()
    _stage(tmp_path, out)
    table = pq.read_table(out / "study.parquet")
    pq.write_table(table.slice(0, 2), out / "study.parquet")  # as if stopped after two rows
    (out / INPUTS_NAME).unlink()
    plan, full, line = _stage(tmp_path, out)
    assert plan.ran == 4 and full.equals(table) and "reused" not in line, line
