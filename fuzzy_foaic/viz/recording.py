"""Rerun recordings of runs: one ``.rrd`` per scenario, its strategies side by side.

Everything is on the timeline ``sim_time`` (seconds). Entity paths:

* ``/scene/surface``: the compliant surface (static).
* ``/scene/<strategy>/<body>``: each MuJoCo body posed every control period, its
  geoms (from the MJCF) as static children; ``/scene/<strategy>/contact``, the
  contact point, and ``/scene/<strategy>/contact_force``, the force the tool
  exerts on the surface (5 mm per N).
* ``/signals/<strategy>/<name>``: ``f_e``, ``f_obs``, ``f_d``, ``force_error``
  (``f_e - f_d``), ``k_e``, ``sigma``, ``rho``, ``u``, ``x_c`` and ``x`` (commanded
  and actual tip position along the normal).
* ``/metrics/<strategy>``: the run's metrics as a Markdown document.

A default blueprint lays out the 3D view, the force plot and the adaptation
plots. Logging is buffered: each run's columns are sent at once with
``send_columns`` after the run, never row by row inside the loop.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from ..bench.metrics import METRIC_NAMES
from ..plants import mujoco_model_file
from ..bench.results import probe_writable, temporary_beside
from ..bench.loop import RunResult

APP_ID = "fuzzy_foaic"
TIMELINE = "sim_time"
FORCE_ARROW_M_PER_N = 0.005
SIGNALS = {
    "f_e": "true normal contact force [N]",
    "f_obs": "wrist-sensor normal force the strategy sees [N]",
    "f_d": "desired force [N]",
    "force_error": "f_e - f_d [N]",
    "k_e": "surface stiffness [N/m]",
    "sigma": "update rate sigma",
    "rho": "adaptive term rho [m/s]",
    "u": "admittance offset u [m]",
    "x_c": "commanded tip position along n, from the true surface [m]",
    "x": "actual tip position along n, from the true surface [m]",
}


def check_rrd_path(path: Path) -> Path:
    """Refuse an ``.rrd`` path that cannot be written, before any run starts."""
    probe_writable(path.parent if str(path.parent) else Path("."), f"--rerun {path}", create=False)
    return path


def check_rrd_dir(folder: Path) -> Path:
    """Create the recordings folder and prove it can be written, before any run starts."""
    return probe_writable(folder, f"--rerun {folder}")


def viewer_available() -> bool:
    """Whether a Rerun viewer window can open here (a display and the viewer binary)."""
    if os.name == "posix" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    import shutil

    return shutil.which("rerun") is not None


def blueprint(strategies: list[str]):
    """Default layout: 3D scene (a tab per strategy) | forces / adaptation / position plots | metrics."""
    import rerun.blueprint as rrb

    scenes = [rrb.Spatial3DView(name=s, origin="/scene", contents=["/scene/surface/**", f"/scene/{s}/**"]) for s in strategies]
    forces = rrb.TimeSeriesView(
        name="contact force",
        origin="/signals",
        contents=[f"/signals/{s}/f_e" for s in strategies] + [f"/signals/{strategies[0]}/f_d"],
    )
    errors = rrb.TimeSeriesView(name="force error", origin="/signals", contents=[f"/signals/{s}/force_error" for s in strategies])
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
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Tabs(*scenes), rrb.Tabs(*metrics), row_shares=[3, 1]),
            rrb.Vertical(forces, errors, adaptation, position),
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
    fd, tmp = temporary_beside(path)
    os.close(fd)
    try:
        rec = rr.RecordingStream(APP_ID, recording_id=f"{scenario.name}")
        rec.save(tmp, default_blueprint=blueprint(labels))
        model = mujoco.MjModel.from_xml_path(str(mujoco_model_file(scenario)))
        _log_surface(rec, model)
        for result in results:
            _log_run(rec, model, result)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def spawn_viewer(results: list[RunResult]) -> None:
    """Open a live Rerun viewer and send the runs to it."""
    import rerun as rr

    scenario = results[0].spec.scenario
    rec = rr.RecordingStream(APP_ID, recording_id=f"{scenario.name}")
    rec.spawn(default_blueprint=blueprint([r.spec.label for r in results]))
    model = mujoco.MjModel.from_xml_path(str(mujoco_model_file(scenario)))
    _log_surface(rec, model)
    for result in results:
        _log_run(rec, model, result)
    rec.flush()


# --------------------------------------------------------------------------- content


def _xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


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
    return None  # planes, meshes: not drawn


def _log_geoms(rec, model: mujoco.MjModel, body: int, prefix: str) -> None:
    import rerun as rr

    for g in range(model.ngeom):
        if int(model.geom_bodyid[g]) != body:
            continue
        arch = _geom_archetype(model, g)
        if arch is None:
            continue
        name = model.geom(g).name or f"geom{g}"
        path = f"{prefix}/{name}"
        rec.log(path, rr.Transform3D(translation=model.geom_pos[g], quaternion=_xyzw(model.geom_quat[g])), static=True)
        rec.log(path, arch, static=True)


def _log_surface(rec, model: mujoco.MjModel) -> None:
    import rerun as rr

    g = model.geom("surface").id
    body = int(model.geom_bodyid[g])
    pos = model.body_pos[body] + model.geom_pos[g] if body else model.geom_pos[g]
    rec.log("/scene/surface", rr.Transform3D(translation=pos), static=True)
    rec.log("/scene/surface", _geom_archetype(model, g), static=True)


def _log_run(rec, model: mujoco.MjModel, result: RunResult) -> None:
    import rerun as rr

    label = result.spec.label
    tr = result.traces
    t = tr["t"]
    index = [rr.TimeColumn(TIMELINE, duration=t)]
    # 3D: bodies posed each period (world frame), their geoms static beneath them
    scene = result.scene
    if scene is not None:
        for b in range(1, model.nbody):
            if model.body_rootid[b] == b and model.body_weldid[b] == 0:
                continue  # a static body (the surface mount): drawn with the surface
            name = model.body(b).name or f"body{b}"
            path = f"/scene/{label}/{name}"
            rec.send_columns(
                path,
                indexes=index,
                columns=rr.Transform3D.columns(
                    translation=scene["body_pos"][:, b], quaternion=_xyzw(scene["body_quat"][:, b])
                ),
            )
            _log_geoms(rec, model, b, path)
        contact = scene["contact_pos"]
        normal = scene["normal"]
        vectors = (FORCE_ARROW_M_PER_N * np.nan_to_num(tr["f_e"]))[:, None] * normal[None, :]
        rec.send_columns(f"/scene/{label}/contact", indexes=index, columns=rr.Points3D.columns(positions=contact))
        rec.send_columns(
            f"/scene/{label}/contact_force",
            indexes=index,
            columns=rr.Arrows3D.columns(origins=contact, vectors=vectors),
        )
    signals = {name: tr[name] for name in SIGNALS if name in tr}
    signals["force_error"] = tr["f_e"] - tr["f_d"]
    for name, values in signals.items():
        rec.send_columns(f"/signals/{label}/{name}", indexes=index, columns=rr.Scalars.columns(scalars=values))
    rec.log(f"/metrics/{label}", rr.TextDocument(_metrics_markdown(result), media_type=rr.MediaType.MARKDOWN), static=True)


def _metrics_markdown(result: RunResult) -> str:
    spec = result.spec
    lines = [f"# {spec.scenario.name}: {spec.label}", "", "| metric | value |", "|---|---:|"]
    for name in METRIC_NAMES:
        v = result.metrics[name]
        lines.append(f"| {name} | {'-' if v is None else (f'{v:.4g}' if isinstance(v, float) else v)} |")
    return "\n".join(lines) + "\n"
