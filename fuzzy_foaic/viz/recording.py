"""Rerun recordings of runs: one ``.rrd`` per scenario, its strategies side by side.

Everything is on the timeline ``sim_time`` (seconds). Entity paths:

* ``/scene/surface``: the compliant surface (static).
* ``/scene/<strategy>/<body>``: every MuJoCo body of the plant, posed each control
  period (world frame; a body welded to the world once, statically), with its
  geoms as static children ``/scene/<strategy>/<body>/<geom>``: the MJCF's
  capsules, cylinders, spheres and boxes, and for the example-robot-data arms
  (UR5, Panda) each link's mesh (the URDF's collision STL, as MuJoCo compiles
  it) as a ``Mesh3D``, and the polishing tool (shank and ball tip).
  ``/scene/<strategy>/contact`` is the contact point and
  ``/scene/<strategy>/contact_force`` the force the tool exerts on the surface
  (5 mm per N).
* ``/signals/<strategy>/<name>``: ``f_e``, ``f_obs``, ``f_d``, ``force_error``
  (``c = f_d - f_e``, the convention of :mod:`fuzzy_foaic.control.interface`),
  ``k_e``, ``sigma``, ``rho``, ``u``, ``x_c`` and ``x`` (commanded and actual
  tip position along the normal), then every signal the strategy's ``signals()`` gave
  (a plug-in's own names too, e.g. ``integral_n_s``); read them back with
  :func:`fuzzy_foaic.viz.load`.
* ``/metrics/<strategy>``: the run's metrics as a Markdown document.

A default blueprint lays out the 3D view, the force plot, the adaptation
plots and (when a strategy gives names of its own) a plot of the strategy's own signals. Logging is buffered: each run's columns are sent at once with
``send_columns`` after the run, never row by row inside the loop. The static
geometry of a plant is built once per process (:func:`scene_geometry`).

The viewer is the one installed with the package (:func:`viewer_command`), so
``rerun`` need not be on ``PATH``; :func:`open_hint` is a command line that
opens a file as written.
"""

from __future__ import annotations

import functools
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..bench.metrics import METRIC_NAMES
from ..bench.records import TRACE_NAMES, RunResult
from ..bench.results import atomic_path, check_output_path, ensure_writable, format_value, probe_writable
from ..plants import mujoco_model_file

APP_ID = "fuzzy_foaic"
TIMELINE = "sim_time"
FORCE_ARROW_M_PER_N = 0.005
SIGNALS = {
    "f_e": "true normal contact force [N]",
    "f_obs": "wrist-sensor normal force the strategy sees [N]",
    "f_d": "desired force [N]",
    "force_error": "force error c = f_d - f_e [N]",
    "k_e": "surface stiffness [N/m]",
    "sigma": "update rate sigma",
    "rho": "adaptive term rho [m/s]",
    "u": "admittance offset u [m]",
    "x_c": "commanded tip position along n, from the true surface [m]",
    "x": "actual tip position along n, from the true surface [m]",
}


# --------------------------------------------------------------------------- the viewer


def _viewer_script(python: str) -> Path:
    """The ``rerun`` console script pip installs beside the interpreter ``python``."""
    return Path(python).parent / ("rerun.exe" if os.name == "nt" else "rerun")


def viewer_command(python: str | None = None) -> list[str]:
    """The command that starts the Rerun viewer installed with this package.

    The ``rerun`` script beside the interpreter (``python``, default
    ``sys.executable``; in a virtual environment ``.venv/bin/rerun``) when it is
    there, else ``[python, "-m", "rerun"]``. Neither needs ``rerun`` on ``PATH``
    nor an activated environment. The interpreter path is not resolved (a venv's
    ``python`` is a link to the base interpreter, which has no rerun beside it).
    """
    python = python or sys.executable
    script = _viewer_script(python)
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [python, "-m", "rerun"]


def _shown(arg: str) -> str:
    """``arg`` relative to the working directory when it lies beneath it (shorter, still exact)."""
    try:
        rel = os.path.relpath(arg)
    except ValueError:  # another drive (Windows)
        return arg
    if rel.startswith(os.pardir) or not os.path.isabs(arg):
        return arg
    return rel if os.sep in rel else os.path.join(os.curdir, rel)


def open_hint(path: Path | str) -> str:
    """A shell command line that opens the recording ``path`` in the viewer, as written
    (from the current working directory), e.g. ``.venv/bin/rerun recordings/x.rrd``."""
    cmd = viewer_command()
    return shlex.join([_shown(cmd[0]), *cmd[1:], str(path)])


def _viewer_executable() -> str | None:
    """One executable file that is the viewer (for ``spawn``): the script beside the
    interpreter, else the binary inside the ``rerun_cli`` package; None if neither exists."""
    cmd = viewer_command()
    if len(cmd) == 1:
        return cmd[0]
    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or not spec.submodule_search_locations:
        return None
    binary = Path(next(iter(spec.submodule_search_locations))) / ("rerun.exe" if os.name == "nt" else "rerun")
    return str(binary) if binary.is_file() else None


def viewer_available() -> bool:
    """Whether a Rerun viewer window can open here: a display, and the viewer installed
    with the package (:func:`viewer_command`; ``PATH`` is not consulted)."""
    if os.name == "posix" and sys.platform != "darwin" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    return _viewer_executable() is not None


def check_rrd_path(path: Path) -> Path:
    """Refuse an ``.rrd`` path that cannot be written (a folder there, a name over the file
    system's limit, a folder that is not writable), before any run starts."""
    check_output_path(path, f"--rerun {path}")
    probe_writable(path.parent if str(path.parent) else Path("."), f"--rerun {path}", create=False)
    return path


def check_rrd_dir(folder: Path, names: tuple[str, ...] = ()) -> Path:
    """Create the recordings folder and prove the recordings ``names`` can be written there,
    before any run starts."""
    return ensure_writable(folder, names, option="--rerun")


# --------------------------------------------------------------------------- writing


def signal_series(result: RunResult) -> dict[str, np.ndarray]:
    """The series a run records under ``/signals/<label>/``: the loop's traces of :data:`SIGNALS`,
    ``force_error`` and every name of the strategy's ``signals()`` (its own names included)."""
    tr = result.traces
    series = {name: tr[name] for name in SIGNALS if name in tr}
    series["force_error"] = tr["f_d"] - tr["f_e"]  # c = f_d - f_e
    for name in (*result.signal_names, *tr):  # the batched engine's results hold them in traces only
        if name not in series and name not in TRACE_NAMES:
            series[name] = tr[name]
    return series


def blueprint(strategies: list[str], own: dict[str, tuple[str, ...]] | None = None):
    """Default layout: 3D scene (a tab per strategy) | forces / adaptation / position plots (and
    the strategies' own signals, ``own``: label to names beyond :data:`SIGNALS`) | metrics."""
    import rerun.blueprint as rrb

    scenes = [rrb.Spatial3DView(name=s, origin="/scene", contents=["/scene/surface/**", f"/scene/{s}/**"]) for s in strategies]
    forces = rrb.TimeSeriesView(
        name="contact force",
        origin="/signals",
        contents=[f"/signals/{s}/f_e" for s in strategies] + [f"/signals/{strategies[0]}/f_d"],
    )
    errors = rrb.TimeSeriesView(name="force error c = f_d - f_e", origin="/signals", contents=[f"/signals/{s}/force_error" for s in strategies])
    adaptation = rrb.TimeSeriesView(
        name="adaptation (sigma, rho)",
        origin="/signals",
        contents=[f"/signals/{s}/sigma" for s in strategies] + [f"/signals/{s}/rho" for s in strategies],
    )
    position = rrb.TimeSeriesView(
        name="position along n",
        origin="/signals",
        contents=[f"/signals/{s}/x_c" for s in strategies] + [f"/signals/{s}/x" for s in strategies],
    )
    metrics = [rrb.TextDocumentView(name=f"metrics {s}", origin=f"/metrics/{s}") for s in strategies]
    plots = [forces, errors, adaptation, position]
    extra = [f"/signals/{s}/{name}" for s, names in (own or {}).items() for name in names]
    if extra:
        plots.append(rrb.TimeSeriesView(name="strategy signals", origin="/signals", contents=extra))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Tabs(*scenes), rrb.Tabs(*metrics), row_shares=[3, 1]),
            rrb.Vertical(*plots),
            column_shares=[1, 1],
        ),
        collapse_panels=True,
    )


def write_recording(path: Path, results: list[RunResult]) -> None:
    """Write one recording holding every run of ``results`` (one scenario), atomically."""
    import rerun as rr

    if not results:
        raise ValueError("write_recording: no runs")
    scenario = results[0].spec.scenario
    labels = [r.spec.label for r in results]
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(APP_ID, recording_id=f"{scenario.name}")
        own = {r.spec.label: tuple(n for n in signal_series(r) if n not in SIGNALS) for r in results}
        rec.save(tmp, default_blueprint=blueprint(labels, own))
        _log_all(rec, results)
        rec.flush()
        rec.disconnect()


def spawn_viewer(results: list[RunResult]) -> None:
    """Open a live Rerun viewer (the one installed with the package) and send the runs to it."""
    import rerun as rr

    executable = _viewer_executable()
    if executable is None:
        raise RuntimeError("no Rerun viewer is installed with this package (pip install rerun-sdk)")
    scenario = results[0].spec.scenario
    rec = rr.RecordingStream(APP_ID, recording_id=f"{scenario.name}")
    rr.spawn(executable_path=executable, recording=rec, default_blueprint=blueprint([r.spec.label for r in results]))
    _log_all(rec, results)
    rec.flush()


# --------------------------------------------------------------------------- static geometry


@dataclass(frozen=True)
class SceneGeometry:
    """What a plant looks like, built once per model: per body name, its geoms as
    ``(name, position [m], quaternion (x, y, z, w), Rerun archetype)`` in the body frame,
    and the surface (position in the world [m], archetype)."""

    bodies: dict[str, tuple[tuple[str, np.ndarray, np.ndarray, object], ...]]
    surface: tuple[np.ndarray, object]


def _xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals: the area-weighted sum of the adjacent faces' normals."""
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    face_n = np.cross(v1 - v0, v2 - v0)  # length = twice the area
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, faces[:, i], face_n)
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(norm > 0, norm, 1.0)


def _geom_archetype(model: mujoco.MjModel, g: int):
    import rerun as rr

    kind = int(model.geom_type[g])
    size = model.geom_size[g]
    color = (np.clip(model.geom_rgba[g], 0, 1) * 255).astype(np.uint8)
    gt = mujoco.mjtGeom
    if kind == gt.mjGEOM_CAPSULE:  # Rerun's capsule starts at the origin along +z
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
    if kind == gt.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color])
    if kind == gt.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode=rr.components.FillMode.Solid)
    if kind == gt.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode=rr.components.FillMode.Solid)
    if kind == gt.mjGEOM_MESH:  # vertices in the geom frame (MuJoCo re-centres each mesh)
        m = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        vertices = np.array(model.mesh_vert[v0 : v0 + nv], dtype=np.float32)
        faces = np.array(model.mesh_face[f0 : f0 + nf], dtype=np.uint32)
        return rr.Mesh3D(
            vertex_positions=vertices,
            triangle_indices=faces,
            vertex_normals=_vertex_normals(vertices.astype(float), faces).astype(np.float32),
            albedo_factor=color,
        )
    return None  # planes (the arms' floor), height fields: not drawn


def _geometry_models(plant_model: str, model_file: str) -> list[mujoco.MjModel]:
    """MuJoCo models holding every geom of the plant's scene, visual-only ones included.

    The plant's own model drops geoms that neither collide nor carry mass (MuJoCo's
    ``discardvisual``, on by default for a URDF): for the example-robot-data arms that is
    every link mesh and the tool shank. They are compiled here with ``discardvisual`` off:
    the scene as :func:`fuzzy_foaic.plants.robots.build_spec` makes it (the tool), plus the
    arm's URDF (its links' collision meshes) if the scene lost them.
    """
    from ..plants import robots

    if plant_model not in robots.ARMS:
        spec = mujoco.MjSpec.from_file(model_file)
        spec.compiler.discardvisual = False
        return [spec.compile()]
    arm = robots.get_arm(plant_model)
    scene = robots.build_spec(arm)
    scene.compiler.discardvisual = False
    models = [scene.compile()]
    if not np.any(models[0].geom_type == mujoco.mjtGeom.mjGEOM_MESH):
        links = mujoco.MjSpec.from_string(robots.urdf_for_mujoco(arm))
        links.compiler.discardvisual = False
        for name in arm.remove_bodies:
            links.delete(links.body(name))
        models.append(links.compile())
    return models


def _unnamed_geom(model: mujoco.MjModel, g: int) -> str:
    """A name for a geom the model leaves unnamed: its mesh's (``mesh_shoulder``), else its index."""
    if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_MESH:
        return f"mesh_{model.mesh(int(model.geom_dataid[g])).name}"
    return f"geom{g}"


@functools.lru_cache(maxsize=16)
def scene_geometry(plant_model: str, model_file: str) -> SceneGeometry:
    """The static geometry of a plant (``plant.model``, its MuJoCo file), built once per process."""
    bodies: dict[str, list] = {}
    surface = None
    for model in _geometry_models(plant_model, model_file):
        for g in range(model.ngeom):
            name = model.geom(g).name or _unnamed_geom(model, g)
            arch = _geom_archetype(model, g)
            if arch is None:
                continue
            b = int(model.geom_bodyid[g])
            if name == "surface":
                pos = model.geom_pos[g] + (model.body_pos[b] if b else 0.0)
                surface = (np.array(pos, dtype=float), arch)
                continue
            body = model.body(b).name or f"body{b}"
            bodies.setdefault(body, []).append((name, model.geom_pos[g].copy(), _xyzw(model.geom_quat[g]), arch))
    if surface is None:
        raise ValueError(f"{model_file}: no geom named 'surface'")
    return SceneGeometry({b: tuple(gs) for b, gs in bodies.items()}, surface)


# --------------------------------------------------------------------------- content


def _log_all(rec, results: list[RunResult]) -> None:
    import rerun as rr

    scenario = results[0].spec.scenario
    model_file = mujoco_model_file(scenario)
    geometry = scene_geometry(scenario.plant.model, str(model_file))
    if scenario.surface.shape == "plane":
        pos, arch = geometry.surface
        rec.log("/scene/surface", rr.Transform3D(translation=pos), arch, static=True)
    else:  # a curved workpiece lives in the plant's model only (built from the scenario)
        rec.log("/scene/surface", *_workpiece(scenario), static=True)
    model = _pose_model(str(model_file)) if any(r.scene is not None for r in results) else None
    for result in results:
        _log_run(rec, model, geometry, result)


def _workpiece(scenario) -> tuple:
    """The pose and geometry of the scenario's (curved) surface geom, from the plant's own model."""
    import rerun as rr

    from ..plants import make_plant

    model = make_plant(scenario).model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    g = model.geom("surface").id
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
    transform = rr.Transform3D(translation=data.geom_xpos[g].copy(), quaternion=_xyzw(quat))
    arch = _geom_archetype(model, g)
    return (transform, arch) if arch is not None else (transform,)


@functools.lru_cache(maxsize=16)
def _pose_model(model_file: str) -> mujoco.MjModel:
    """The plant's model (its body indices are those of the captured scene)."""
    return mujoco.MjModel.from_xml_path(model_file)


def _log_run(rec, model: mujoco.MjModel | None, geometry: SceneGeometry, result: RunResult) -> None:
    import rerun as rr

    label = result.spec.label
    tr = result.traces
    t = tr["t"]
    index = [rr.TimeColumn(TIMELINE, duration=t)]
    scene = result.scene
    if scene is not None and model is not None and len(t):
        surface_body = int(model.geom_bodyid[model.geom("surface").id])
        for b in range(1, model.nbody):
            if b == surface_body:
                continue  # drawn once, at /scene/surface
            name = model.body(b).name or f"body{b}"
            path = f"/scene/{label}/{name}"
            pos, quat = scene["body_pos"][:, b], _xyzw(scene["body_quat"][:, b])
            if int(model.body_weldid[b]) == 0:  # welded to the world: one static pose
                rec.log(path, rr.Transform3D(translation=pos[0], quaternion=quat[0]), static=True)
            else:
                rec.send_columns(path, indexes=index, columns=rr.Transform3D.columns(translation=pos, quaternion=quat))
            for geom, g_pos, g_quat, arch in geometry.bodies.get(name, ()):
                rec.log(f"{path}/{geom}", rr.Transform3D(translation=g_pos, quaternion=g_quat), arch, static=True)
        contact = scene["contact_pos"]
        normals = scene.get("contact_normal")
        if normals is None:
            normals = np.broadcast_to(scene["normal"], contact.shape)
        vectors = (FORCE_ARROW_M_PER_N * np.nan_to_num(tr["f_e"]))[:, None] * np.nan_to_num(normals)
        rec.send_columns(f"/scene/{label}/contact", indexes=index, columns=rr.Points3D.columns(positions=contact))
        rec.send_columns(f"/scene/{label}/contact_force", indexes=index, columns=rr.Arrows3D.columns(origins=contact, vectors=vectors))
    for name, values in signal_series(result).items():
        rec.send_columns(f"/signals/{label}/{name}", indexes=index, columns=rr.Scalars.columns(scalars=values))
    rec.log(f"/metrics/{label}", rr.TextDocument(_metrics_markdown(result), media_type=rr.MediaType.MARKDOWN), static=True)


def _metrics_markdown(result: RunResult) -> str:
    spec = result.spec
    lines = [f"# {spec.scenario.name}: {spec.label}", "", "| metric | value |", "|---|---:|"]
    lines += [f"| {name} | {format_value(result.metrics[name])} |" for name in METRIC_NAMES]
    return "\n".join(lines) + "\n"
