"""Rerun recordings: read back with Rerun's own reader and compared with the run in memory."""

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.cli import main
from fuzzy_foaic.scenario import load_scenario
from fuzzy_foaic.viz.recording import write_recording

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


def test_force_error_is_desired_minus_measured(onedof_recording):
    """The docs' convention c = f_d - f_e: positive before contact (f_e = 0 < f_d)."""
    path, results = onedof_recording
    for r in results:
        _, c = _series(path, f"/signals/{r.spec.label}/force_error")
        np.testing.assert_array_equal(c, r.traces["f_d"] - r.traces["f_e"])
        assert r.traces["f_e"][0] == 0.0 and c[0] == r.traces["f_d"][0] > 0.0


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


# --------------------------------------------------------------------------- arm meshes


def _quat_rotate(q_xyzw, v):
    """Rotate the vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4, x y z w)."""
    q, w = q_xyzw[..., :3], q_xyzw[..., 3:]
    t = 2.0 * np.cross(q, v)
    return v + w * t + np.cross(q, t)


def _rpy_matrix(r, p, y):
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])  # fmt: skip


def _stl_vertices(path):
    """Vertices of an STL file (binary or ASCII), read with numpy alone."""
    data = path.read_bytes()
    n = int(np.frombuffer(data, "<u4", 1, 80)[0]) if len(data) >= 84 else -1
    if len(data) == 84 + 50 * n:
        rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
        return np.frombuffer(data, rec, n, 84)["v"].reshape(-1, 3).astype(float)
    words = data.decode().split()
    return np.array([[float(w) for w in words[i + 1 : i + 4]] for i, w in enumerate(words) if w == "vertex"])


def _urdf_collision_meshes(arm):
    """{link: (vertices in the link frame [m])} for every URDF link with a collision mesh."""
    import xml.etree.ElementTree as ET

    from fuzzy_foaic.plants import robots

    root = ET.parse(robots.robots_dir() / arm.urdf).getroot()
    share = robots.share_dir()
    out = {}
    for link in root.iter("link"):
        name = link.get("name")
        if name in arm.remove_bodies:
            continue
        for col in link.findall("collision"):
            mesh = col.find("geometry/mesh")
            if mesh is None:
                continue
            file = mesh.get("filename").replace("package://", f"{share}/")
            v = _stl_vertices(Path(file)) * np.array([float(x) for x in (mesh.get("scale") or "1 1 1").split()])
            origin = col.find("origin")
            xyz = np.array([float(x) for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
            rpy = [float(x) for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            out.setdefault(name, []).append(v @ _rpy_matrix(*rpy).T + xyz)
    return out


def _static(path, entity, column):
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path == entity and column in batch.schema.names:
            return np.array(batch.column(column).to_pylist()[0], dtype=float)
    raise AssertionError(f"{entity}: no {column}")


def _transform_rows(path, entity):
    """(sim_time [s], translation (n, 3), quaternion (n, 4, xyzw)) of a posed entity."""
    rows = []
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path == entity and "sim_time" in batch.schema.names and "Transform3D:translation" in batch.schema.names:
            t = batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9
            tr = np.array([r[0] for r in batch.column("Transform3D:translation").to_pylist()])
            q = np.array([r[0] for r in batch.column("Transform3D:quaternion").to_pylist()])
            rows.append((t, tr, q))
    t = np.concatenate([r[0] for r in rows])
    order = np.argsort(t, kind="stable")
    return t[order], np.concatenate([r[1] for r in rows])[order], np.concatenate([r[2] for r in rows])[order]


@pytest.mark.parametrize("arm_name", ["ur5", "panda"])
def test_arm_recording_holds_every_link_mesh_posed_each_period(tmp_path, arm_name):
    """Every URDF link with a collision mesh is drawn with that mesh (the STL read here with
    numpy, placed by the URDF's collision origin: the same extent in the link frame), and
    the logged poses put the tool tip where the run measured it (trace ``x``)."""
    from fuzzy_foaic.plants import robots

    arm = robots.get_arm(arm_name)
    sc = load_scenario(f"scenarios/{arm_name}-constant.toml", {"timing.duration_s": 0.3, "timing.contact_stage_s": 0.2})
    result = run(RunSpec("io-aic", "io-aic", sc), capture_scene=True)
    path = tmp_path / f"{arm_name}.rrd"
    write_recording(path, [result])
    entities = _entities(path)
    expected = _urdf_collision_meshes(arm)
    assert len(expected) >= 7
    for link, meshes in expected.items():
        drawn = sorted(e for e in entities if e.startswith(f"/scene/io-aic/{link}/mesh_"))
        assert len(drawn) == len(meshes), (link, drawn)
        for entity, stl in zip(drawn, meshes):
            v = _static(path, entity, "Mesh3D:vertex_positions").reshape(-1, 3)
            faces = _static(path, entity, "Mesh3D:triangle_indices").reshape(-1, 3)
            assert faces.max() < len(v) and len(faces) >= 4
            t = _static(path, entity, "Transform3D:translation").reshape(3)
            q = _static(path, entity, "Transform3D:quaternion").reshape(4)
            in_link = _quat_rotate(q, v) + t
            for reduce in (np.min, np.max):  # float32 vertices: 1 um
                np.testing.assert_allclose(reduce(in_link, axis=0), reduce(stl, axis=0), atol=1e-6)
        assert f"/scene/io-aic/{link}" in entities
    # the tool (shank and ball) and its pose every period: tip along n = the run's x
    assert {"/scene/io-aic/tool/tool_shank", "/scene/io-aic/tool/tool_tip"} <= entities
    t, pos, quat = _transform_rows(path, "/scene/io-aic/tool")
    np.testing.assert_allclose(t, result.traces["t"], atol=1e-9)
    tip = pos + _quat_rotate(quat, np.array([0.0, 0.0, 0.12]))
    # Rerun stores poses as float32: ~6e-8 relative on coordinates under 1 m
    np.testing.assert_allclose(tip[:, 0] - arm.surface_x_m, result.traces["x"], atol=1e-7)
