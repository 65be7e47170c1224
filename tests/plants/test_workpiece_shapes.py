"""Curved workpieces: the shapes' normals (analytic, finite differences, MuJoCo's contact
normal), the N/m compliance along the LOCAL normal for every shape, the pose error."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from fuzzy_foaic.assets import scenarios_dir
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.plants import make_plant
from fuzzy_foaic.plants.shapes import CylinderShape, FreeformShape, SphereShape, Workpiece, rotation_z
from fuzzy_foaic.scenario import ScenarioError, load_scenario

PUMA = scenarios_dir() / "puma560-constant.toml"


def quadratic_heights(ny=7, nz=7, y_range=(-0.1, 0.2), z_range=(-0.15, 0.15)):
    """A convex cubic patch: h = 0.8 y^2 + 0.6 z^2 + 0.3 y z + 0.02 y + 1.5 y^3 (a bicubic
    spline reproduces a cubic exactly)."""
    ys, zs = np.linspace(*y_range, ny), np.linspace(*z_range, nz)
    y, z = np.meshgrid(ys, zs, indexing="ij")
    return (0.8 * y**2 + 0.6 * z**2 + 0.3 * y * z + 0.02 * y + 1.5 * y**3).tolist()


def exact_height(y, z):
    return 0.8 * y**2 + 0.6 * z**2 + 0.3 * y * z + 0.02 * y + 1.5 * y**3


SHAPES = {
    "cylinder": {"surface.shape": "cylinder", "surface.radius_m": 0.2},
    "sphere": {"surface.shape": "sphere", "surface.radius_m": 0.25},
    "freeform": {"surface.shape": "freeform", "surface.freeform_heights_m": quadratic_heights()},
    "tilted-plane": {"surface.tilt_error_deg": 4.0},
}


def scenario(shape: str, **extra):
    return load_scenario(PUMA, {**SHAPES[shape], "path.stroke_length_m": 0.1, **extra})


# ---------------------------------------------------------------- geometry alone


def test_cylinder_and_sphere_normals_are_the_analytic_ones():
    rng = np.random.default_rng(0)
    cyl, sph = CylinderShape(0.2, 0.5), SphereShape(0.25)
    for s, v in rng.uniform(-0.15, 0.15, size=(20, 2)):
        p, n = cyl.point(s, v), cyl.normal(s, v)
        radial = np.array([0.2, 0.0, 0.0]) - np.array([p[0], p[1], 0.0])  # to the axis, into the solid
        np.testing.assert_allclose(n, radial / np.linalg.norm(radial), atol=1e-12)
        assert np.hypot(p[0] - 0.2, p[1]) == pytest.approx(0.2, abs=1e-12)  # on the cylinder
        # s is the arc length: |dp/ds| = 1
        dp = (cyl.point(s + 1e-6, v) - cyl.point(s - 1e-6, v)) / 2e-6
        assert np.linalg.norm(dp) == pytest.approx(1.0, abs=1e-8) and abs(dp @ n) < 1e-8
        p, n = sph.point(s, v), sph.normal(s, v)
        np.testing.assert_allclose(n, (sph.centre - p) / 0.25, atol=1e-12)
        assert np.linalg.norm(p - sph.centre) == pytest.approx(0.25, abs=1e-12)
    # depth of a point: the radius minus its distance to the axis / centre
    assert cyl.depth(np.array([0.01, 0.0, 0.3]))[0] == pytest.approx(0.01, abs=1e-12)
    assert sph.depth(np.array([-0.02, 0.0, 0.0]))[0] == pytest.approx(-0.02, abs=1e-12)


def test_freeform_is_the_patch_and_its_normal_the_finite_difference_one():
    ff = FreeformShape(quadratic_heights(), (-0.1, 0.2), (-0.15, 0.15))
    h0 = exact_height(0.0, 0.0)
    rng = np.random.default_rng(1)
    eps = 1e-5
    for y, z in zip(rng.uniform(-0.09, 0.19, 25), rng.uniform(-0.14, 0.14, 25)):
        assert ff.height(y, z) == pytest.approx(exact_height(y, z) - h0, abs=1e-9)
        # the normal from central finite differences of the height: (1, -h_y, -h_z) / |.|
        hy = (ff.height(y + eps, z) - ff.height(y - eps, z)) / (2 * eps)
        hz = (ff.height(y, z + eps) - ff.height(y, z - eps)) / (2 * eps)
        n_fd = np.array([1.0, -hy, -hz]) / math.sqrt(1 + hy * hy + hz * hz)
        np.testing.assert_allclose(ff.normal(y, z), n_fd, atol=1e-7)
        # depth: a point a known distance along the normal
        p = ff.point(y, z)
        n = ff.normal(y, z)
        for d in (-0.02, 0.003):
            got, n_got = ff.depth(p + d * n)
            assert got == pytest.approx(d, abs=1e-7)
            np.testing.assert_allclose(n_got, n, atol=1e-5)


def test_a_non_convex_patch_is_refused():
    heights = (-np.array(quadratic_heights())).tolist()
    with pytest.raises(ScenarioError, match=r"surface\.freeform_heights_m: not convex"):
        load_scenario(PUMA, {"surface.shape": "freeform", "surface.freeform_heights_m": heights})
    with pytest.raises(ScenarioError, match=r"surface\.freeform_heights_m: expected a grid"):
        load_scenario(PUMA, {"surface.shape": "freeform", "surface.freeform_heights_m": [[0.0, 0.0], [0.0, 0.0]]})
    with pytest.raises(ScenarioError, match=r"surface\.shape = 'sphere'.*1-DOF"):
        load_scenario(scenarios_dir() / "onedof-constant.toml", {"surface.shape": "sphere"})


def test_pose_error_moves_the_true_workpiece_only():
    from fuzzy_foaic.plants.shapes import PlaneShape

    sc = scenario("tilted-plane", **{"surface.location_error_m": -0.003})
    start = np.array([0.75, -0.25, 0.6])
    true, nominal = Workpiece.true_and_nominal(PlaneShape(), start, sc.surface)
    np.testing.assert_allclose(nominal.point(0.0, 0.0), start + [-0.003, 0.0, 0.0])
    np.testing.assert_allclose(true.normal(0.0, 0.0), rotation_z(math.radians(4.0)) @ [1.0, 0.0, 0.0])
    np.testing.assert_allclose(nominal.normal(0.1, 0.0), [1.0, 0.0, 0.0])


# ---------------------------------------------------------------- in MuJoCo


def _press(sc, seconds=2.0):
    """Command the tip 4 mm into the surface while the strokes run; rows per contact period:
    time, MuJoCo's force, its penetration, k_e, the analytic penetration along the local normal,
    the angle between MuJoCo's contact normal and the true workpiece's analytic normal."""
    plant = make_plant(sc)
    m, d = plant.model, plant.data
    ball = m.geom("tool_tip").id
    r_ball = float(m.geom_size[ball, 0])
    rows = []
    for _ in range(int(round(seconds / plant.period_s))):
        plant.command(0.004)
        plant.advance()
        if d.ncon:
            assert d.ncon == 1
            c = d.contact[0]
            depth, n_true = plant._workpiece.depth(d.geom_xpos[ball])
            n_mj = np.array(c.frame[:3])
            if c.geom1 == ball:  # MuJoCo's normal points from geom1 to geom2
                n_mj = -n_mj
            angle = math.degrees(math.acos(min(1.0, abs(float(n_mj @ n_true)))))
            k = sc.surface.stiffness(plant.time_s - sc.timing.physics_dt_s)
            rows.append((plant.time_s, plant.contact_force(), -c.dist, k, r_ball + depth, angle))
    return plant, np.array(rows)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_compliance_along_the_local_normal(shape):
    sc = scenario(shape)
    plant, r = _press(sc)
    steady = r[:, 0] > 1.2  # in contact and along the stroke
    assert steady.sum() > 100
    # f / pen = k_e(t): with MuJoCo's penetration and with the analytic one along the local normal
    assert np.max(np.abs(r[steady, 1] / r[steady, 2] / r[steady, 3] - 1.0)) < 0.01
    assert np.max(np.abs(r[steady, 1] / r[steady, 4] / r[steady, 3] - 1.0)) < 0.01
    # MuJoCo's contact normal is the analytic one (the mesh's facets: within a degree)
    assert np.max(r[steady, 5]) < (1.0 if shape == "freeform" else 1e-4)
    # the stroke really went round the curve: the normal turned
    if shape in ("cylinder", "sphere"):
        n_end = plant._workpiece.depth(plant._tip_xpos)[1]  # 5 cm of stroke: 14 deg (R = 0.2 m)
        assert math.degrees(math.acos(n_end[0])) > 10.0


def test_runs_follow_the_normal_and_the_tilt_shows_in_the_tool_axis():
    cyl = run(RunSpec("fo-aic", "fo-aic", scenario("cylinder", **{"timing.duration_s": 3.0})))
    m = cyl.metrics
    assert m["stable"] and cyl.warnings == {}
    assert m["rms_error_n"] < 0.5 and m["tool_axis_error_rms_deg"] < 2.0 and m["path_error_rms_m"] < 0.005
    tilted = run(RunSpec("fo-aic", "fo-aic", scenario("tilted-plane", **{"timing.duration_s": 3.0})))
    # the tool follows the nominal normal: it is off the true one by the unknown tilt
    assert tilted.metrics["tool_axis_error_rms_deg"] == pytest.approx(4.0, abs=0.5)


def test_force_normal_estimate_finds_the_true_normal():
    sc = scenario(
        "sphere",
        **{
            "surface.normal_estimate": "force",
            "surface.friction": 0.0,
            "surface.tilt_error_deg": 5.0,
            "timing.duration_s": 2.5,
        },
    )
    r = run(RunSpec("fo-aic", "fo-aic", sc))
    assert r.metrics["stable"]
    # the tool axis follows the measured force direction, i.e. the TRUE normal, not the nominal
    # one (5 degrees off); the smoothing lags the turning normal by a fraction of a degree
    assert r.metrics["tool_axis_error_rms_deg"] < 2.0
    nominal = run(
        RunSpec("fo-aic", "fo-aic", scenario("sphere", **{"surface.tilt_error_deg": 5.0, "timing.duration_s": 2.5}))
    )
    assert nominal.metrics["tool_axis_error_rms_deg"] > 4.0


def test_the_friction_compensated_estimate_removes_the_sliding_friction_tilt():
    """With polishing friction the measured force leans against the motion by up to atan(mu)
    (16.7 degrees at mu = 0.3): the raw force estimate is worse than the nominal normal's 5-degree
    pose error. Taking off the component along the tip's velocity (the sliding friction; the true
    normal is orthogonal to that velocity; held while the tip is not clearly sliding) brings the
    tool axis within a third of the pose error."""

    def axis_error(estimate: str) -> float:
        extra = {"surface.normal_estimate": estimate, "surface.friction": 0.3, "surface.tilt_error_deg": 5.0}
        r = run(RunSpec("fo-aic", "fo-aic", scenario("sphere", **extra, **{"timing.duration_s": 2.5})))
        assert r.metrics["stable"]
        return r.metrics["tool_axis_error_rms_deg"]

    nominal, raw, compensated = (axis_error(e) for e in ("nominal", "force", "force_compensated"))
    assert raw > nominal > 4.0
    assert compensated < nominal / 3.0 and compensated < 0.2 * raw


def test_default_scenarios_keep_the_mjcf_surface():
    plant = make_plant(load_scenario(PUMA))
    assert plant._workpiece is None
    g = plant.model.geom("surface")
    assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX


def test_plants_of_one_workpiece_have_their_own_models():
    sc = scenario("freeform")
    a, b = make_plant(sc), make_plant(sc)  # the second copies the process's compiled scene
    assert a.model is not b.model
    a.surface.set(1234.0)
    assert b.model.geom_solref[b.surface.geom_id, 0] != a.model.geom_solref[a.surface.geom_id, 0]
    np.testing.assert_array_equal(a.model.mesh_vert, b.model.mesh_vert)


@pytest.mark.parametrize(
    "ny, nz, y_range, z_range", [(7, 7, (-0.1, 0.2), (-0.15, 0.15)), (5, 9, (-0.12, 0.25), (-0.05, 0.3))]
)
def test_freeform_fast_evaluator_is_scipys_spline_inside_and_outside_the_patch(ny, nz, y_range, z_range):
    ff = FreeformShape(quadratic_heights(ny, nz, y_range, z_range), y_range, z_range)
    spl = ff._spline
    rng = np.random.default_rng(7)
    (y0, y1), (z0, z1) = y_range, z_range
    # random points over the patch and 20 % beyond each edge, plus every knot / node pair
    ys = rng.uniform(y0 - 0.2 * (y1 - y0), y1 + 0.2 * (y1 - y0), 3000)
    zs = rng.uniform(z0 - 0.2 * (z1 - z0), z1 + 0.2 * (z1 - z0), 3000)
    ky, kz = np.meshgrid(np.union1d(spl.tck[0], ff.y_nodes), np.union1d(spl.tck[1], ff.z_nodes), indexing="ij")
    ys, zs = np.concatenate([ys, ky.ravel()]), np.concatenate([zs, kz.ravel()])
    got = np.array([ff.evaluate(y, z) for y, z in zip(ys.tolist(), zs.tolist())])
    want = np.column_stack(
        [spl(ys, zs, grid=False) - ff._h0, spl(ys, zs, dx=1, grid=False), spl(ys, zs, dy=1, grid=False)]
    )
    # a sum of 16 (12) coefficients times B-spline weights summing to 1: rounding is a few ulp of
    # the largest term; 1e-12 of the value scale leaves room for another FITPACK build (FMA) and
    # is far below any wrong span, basis or clamping (>= 1e-6 here)
    scale = np.max(np.abs(want), axis=0)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12 * float(scale.max()))
    for i in range(3):
        np.testing.assert_allclose(got[:, i], want[:, i], rtol=0.0, atol=1e-12 * float(scale[i]))
    # outside the knot range FITPACK clamps the point: h and its slopes are those of the nearest edge point
    outside = (ys < y0) | (ys > y1) | (zs < z0) | (zs > z1)
    assert outside.sum() > 1000
    edge = np.array([ff.evaluate(y, z) for y, z in zip(np.clip(ys, y0, y1).tolist(), np.clip(zs, z0, z1).tolist())])
    np.testing.assert_array_equal(got[outside], edge[outside])
    # height / gradient / point / normal are the same evaluation
    for y, z, (h, hy, hz) in zip(ys[:50].tolist(), zs[:50].tolist(), got[:50]):
        assert ff.height(y, z) == h and ff.gradient(y, z) == (hy, hz)
        np.testing.assert_array_equal(ff.point(y, z), [h, y, z])
        k = 1.0 / math.sqrt(1.0 + hy * hy + hz * hz)
        np.testing.assert_array_equal(ff.normal(y, z), [k, -hy * k, -hz * k])
