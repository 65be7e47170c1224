"""Rerun recordings: read back with Rerun's own reader and compared with the run in memory."""

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from fuzzy_foaic.cli import main
from fuzzy_foaic.viz.recording import write_recording
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.bench.loop import RunSpec, run

SHORT = {"timing.duration_s": 1.2, "timing.contact_stage_s": 0.5}


def _series(path, entity):
    """(sim_time [s], values) of a scalar entity, from every chunk of the file."""
    times, values = [], []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        t = batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9
        v = np.array([row[0] for row in batch.column("Scalars:scalars").to_pylist()])
        times.append(t)
        values.append(v)
    t, v = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _entities(path):
    return {chunk.entity_path for chunk in RrdReader(path).stream()}


@pytest.fixture(scope="module")
def onedof_recording(tmp_path_factory):
    sc = load_scenario("scenarios/onedof-sine.toml", SHORT)
    results = [run(RunSpec(n, n, sc), capture_scene=True) for n in ("io-aic", "fuzzy-fo-aic")]
    path = tmp_path_factory.mktemp("rrd") / "onedof.rrd"
    write_recording(path, results)
    return path, results


def test_logged_force_equals_the_run_sample_for_sample(onedof_recording):
    path, results = onedof_recording
    for r in results:
        t, f_e = _series(path, f"/signals/{r.spec.label}/f_e")
        np.testing.assert_array_equal(f_e, r.traces["f_e"])
        np.testing.assert_allclose(t, r.traces["t"], atol=1e-9)
        _, sigma = _series(path, f"/signals/{r.spec.label}/sigma")
        np.testing.assert_array_equal(sigma, r.traces["sigma"])


def test_recording_has_a_blueprint_scene_and_metrics(onedof_recording):
    path, results = onedof_recording
    reader = RrdReader(path)
    assert reader.blueprints(), "no blueprint in the file"
    entities = _entities(path)
    for r in results:
        label = r.spec.label
        assert {f"/scene/{label}/slider", f"/scene/{label}/tool", f"/scene/{label}/contact_force"} <= entities
        assert f"/metrics/{label}" in entities
        for name in ("f_d", "force_error", "k_e", "rho", "u", "x_c", "x"):
            assert f"/signals/{label}/{name}" in entities
    assert "/scene/surface" in entities


def test_puma_recording_poses_every_link(tmp_path):
    sc = load_scenario("scenarios/puma560-constant.toml", {"timing.duration_s": 1.1, "timing.contact_stage_s": 1.0})
    path = tmp_path / "puma.rrd"
    write_recording(path, [run(RunSpec("fo-aic", "fo-aic", sc), capture_scene=True)])
    entities = _entities(path)
    assert {f"/scene/fo-aic/link{i}" for i in range(1, 7)} <= entities
    assert "/scene/fo-aic/tool/tool_tip" in entities


def test_cli_run_writes_a_recording(tmp_path, capsys):
    rrd = tmp_path / "run.rrd"
    args = ["run", "onedof-constant", "--strategy", "fo-ic", "--out", str(tmp_path / "o"), "--rerun", str(rrd)]
    assert main(args + ["--set", "timing.duration_s=1.2"]) == 0
    assert rrd.is_file() and RrdReader(rrd).blueprints()
    assert "rerun " in capsys.readouterr().out


def test_unwritable_recording_path_fails_before_the_run(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["run", "onedof-constant", "--out", str(out), "--rerun", str(tmp_path / "missing" / "x.rrd")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error: --rerun") and "\n" not in err
    assert not out.exists()


def test_bench_writes_one_recording_per_scenario(tmp_path):
    rec_dir = tmp_path / "recordings"
    args = ["bench", "onedof-constant", "onedof-slope", "--strategy", "io-ic", "--strategy", "fuzzy-fo-aic"]
    assert main(args + ["--out", str(tmp_path / "o"), "--rerun", str(rec_dir), "--jobs", "2", "--set", "timing.duration_s=1.2"]) == 0
    assert sorted(p.name for p in rec_dir.iterdir()) == ["onedof-constant.rrd", "onedof-slope.rrd"]
    entities = _entities(rec_dir / "onedof-slope.rrd")
    assert {"/signals/io-ic/f_e", "/signals/fuzzy-fo-aic/f_e"} <= entities


def test_spawn_without_a_viewer_is_a_clear_error(tmp_path, capsys, monkeypatch):
    import fuzzy_foaic.cli as cli

    monkeypatch.setattr(cli, "viewer_available", lambda: False)
    code = main(["run", "onedof-constant", "--out", str(tmp_path / "o"), "--rerun", "spawn"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "no Rerun viewer can open here" in err and "rerun FILE.rrd" in err
    assert not (tmp_path / "o").exists()
