"""Arms from example-robot-data (UR5, Panda) as polishing scenes, for MuJoCo and Pinocchio alike.

example-robot-data ships URDFs and meshes only (no Python loader): the files
are found through the installed package's own metadata, never a machine path.
The loader

1. reads the URDF, resolves ``package://NAME/...`` to the package's share
   folder, and drops the ``<visual>`` elements: MuJoCo cannot read their DAE
   meshes, so the collision meshes (STL) stand for the geometry;
2. lets MuJoCo parse it (static links kept as bodies: ``fusestatic`` off) and
   edits the result with ``MjSpec``: the Panda's fingers are REMOVED (a
   polishing tool replaces the gripper; the hand stays, rigid), the same
   polishing tool as the PUMA's (wrist F/T site, accelerometer at its centre of
   mass, ball tip) is mounted on the flange frame, every arm geom is made
   visual only, one motor per joint, and the compliant surface is placed in
   front of the arm;
3. writes that model as one MJCF file, which MuJoCo (the plant) and Pinocchio
   (the controller's model) both load: a single description for both.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import math
import re
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .models import model_path


@dataclass(frozen=True)
class ArmDescription:
    """How one example-robot-data arm becomes a polishing scene."""

    name: str
    urdf: str
    """URDF path inside example-robot-data's ``robots/`` folder."""
    flange: str
    """Link whose frame carries the tool."""
    tool_quat: tuple[float, float, float, float]
    """Tool frame in the flange frame (w, x, y, z): the tool's z is its axis."""
    remove_bodies: tuple[str, ...]
    """Links removed (with their joints), e.g. the Panda's fingers."""
    surface_x_m: float
    """World x of the surface face [m] (normal +x, as for the PUMA)."""
    surface_centre: tuple[float, float]
    """World (y, z) of the surface plate's centre [m]."""
    home: tuple[float, ...]
    """A joint configuration near the stroke start (the IK's seed) [rad]."""


ARMS: dict[str, ArmDescription] = {
    "ur5": ArmDescription(
        name="ur5",
        urdf="ur_description/urdf/ur5_robot.urdf",
        flange="ee_link",  # UR convention: the tool axis is ee_link's x
        tool_quat=(math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),  # Ry(pi/2): z -> x
        remove_bodies=(),
        surface_x_m=0.55,
        surface_centre=(0.1, 0.4),
        # tip at (0.548, 0.0, 0.4), tool along +x: Jacobian condition <= 6.4 over the stroke
        home=(-0.258, 0.188, -1.526, 3.001, -1.907, 1.844),
    ),
    "panda": ArmDescription(
        name="panda",
        urdf="panda_description/urdf/panda.urdf",
        flange="panda_hand_tcp",  # the tool sits where the fingers' centre was
        # an angled (90 deg) polishing head: its axis is the hand's x, so the arm polishes the
        # vertical surface with the hand pointing down, inside joint 6's range
        tool_quat=(math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
        remove_bodies=("panda_leftfinger", "panda_rightfinger"),
        surface_x_m=0.6,
        surface_centre=(0.0, 0.4),
        # tip at (0.598, -0.1, 0.4), tool along +x: condition <= 8.0 over the stroke
        home=(0.057, 0.046, -0.332, -2.403, -0.49, 2.477, 0.11),
    ),
}


def share_dir() -> Path:
    """example-robot-data's share folder, found through the installed distribution."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data)") from None
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "share" in parts:
            share = Path(str(dist.locate_file(Path(*parts[: parts.index("share") + 1]))))
            if (share / "example-robot-data" / "robots").is_dir():
                return share
    raise FileNotFoundError("example-robot-data's robots/ folder was not found in the installed package")


def robots_dir() -> Path:
    return share_dir() / "example-robot-data" / "robots"


def resolve_package_uris(text: str, share: Path) -> str:
    """``package://NAME/rest`` -> ``<share>/NAME/rest`` (ROS's share-folder convention)."""

    def repl(m: re.Match) -> str:
        folder = share / m.group(1)
        if not folder.is_dir():
            raise FileNotFoundError(f"package://{m.group(1)} is not under {share}")
        return f"{folder}/"

    return re.sub(r"package://([^/\"']+)/", repl, text)


def urdf_for_mujoco(arm: ArmDescription) -> str:
    """The arm's URDF with package URIs resolved, visuals dropped and MuJoCo's compiler options."""
    path = robots_dir() / arm.urdf
    if not path.is_file():
        raise FileNotFoundError(f"{arm.urdf} not found in example-robot-data ({path})")
    root = ET.parse(path).getroot()
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)  # DAE meshes: MuJoCo reads STL/OBJ only
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", {"fusestatic": "false", "strippath": "false", "balanceinertia": "false"})
    return resolve_package_uris(ET.tostring(root, encoding="unicode"), share_dir())


_PREFIX = "puma560_tool/"
"""Names of the attached tool's elements while attaching (then stripped, as the plant looks them up)."""


def tool_spec() -> mujoco.MjSpec:
    """``models/puma560.xml``, whose ``tool`` body (wrist F/T site, accelerometer site at the tool's
    centre of mass, shank and ball tip) every arm carries."""
    return mujoco.MjSpec.from_file(str(model_path("puma560.xml")))


def build_spec(arm: ArmDescription) -> mujoco.MjSpec:
    """The polishing scene of ``arm`` as an MjSpec (see the module docstring)."""
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(arm))
    spec.modelname = f"{arm.name} polishing scene"
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for name in arm.remove_bodies:
        spec.delete(spec.body(name))
    for geom in spec.geoms:  # the arm is visual only: the tool tip is the one collider
        geom.contype = 0
        geom.conaffinity = 0
        geom.group = 2
    if spec.body(arm.flange) is None:
        raise ValueError(f"{arm.name}: flange link {arm.flange!r} is not a body of the model")
    # The tool goes on the nearest MOVING body, at the flange's pose composed with the tool's:
    # Pinocchio's MJCF parser misplaces sites under nested fixed bodies.
    carrier, pos, quat = _moving_ancestor_pose(spec, arm.flange, arm.tool_quat)
    # the same polishing tool as the PUMA's, with its wrist sensors, taken from models/puma560.xml
    # (its one description)
    spec.body(carrier).add_frame().attach_body(tool_spec().body("tool"), _PREFIX, "")
    tool = spec.body(_PREFIX + "tool")
    tool.pos, tool.quat = list(pos), list(quat)  # at the flange (the PUMA's 56 mm mount is its own)
    for element in (*spec.bodies, *spec.sites, *spec.geoms, *spec.sensors):
        if element.name.startswith(_PREFIX):  # an empty prefix would make attach() warn
            element.name = element.name.removeprefix(_PREFIX)
    for sensor in spec.sensors:
        sensor.objname = sensor.objname.removeprefix(_PREFIX)
    for joint in spec.joints:
        spec.add_actuator(name=joint.name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    y, z = arm.surface_centre
    mount = spec.worldbody.add_body(name="surface_mount", pos=[arm.surface_x_m + 0.02, y, z])
    mount.add_geom(
        name="surface", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.3, 0.25], contype=0, conaffinity=1,
        condim=1, priority=1, solimp=[0.01, 0.01, 0.001, 0.5, 2], solref=[-4000, 0], rgba=[0.3, 0.5, 0.8, 0.6],
    )  # fmt: skip
    spec.worldbody.add_light(name="key", pos=[0.5, -1, 2], dir=[0, 0.5, -1])
    spec.add_key(name="home", qpos=list(arm.home))
    return spec


def _moving_ancestor_pose(spec: mujoco.MjSpec, flange: str, tool_quat) -> tuple[str, np.ndarray, np.ndarray]:
    """Name of the flange's nearest ancestor with a joint (or itself) and the tool frame's
    pose in it (flange pose composed with ``tool_quat``), from the compiled model at q = 0."""
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    b = model.body(flange).id
    carrier = b
    while model.body_jntnum[carrier] == 0 and carrier != 0:
        carrier = int(model.body_parentid[carrier])
    rot_c = data.xmat[carrier].reshape(3, 3)
    q_tool = np.zeros(4)
    mujoco.mju_mulQuat(q_tool, data.xquat[b], np.asarray(tool_quat, dtype=float))
    q_c_inv = np.zeros(4)
    mujoco.mju_negQuat(q_c_inv, data.xquat[carrier])
    q_rel = np.zeros(4)
    mujoco.mju_mulQuat(q_rel, q_c_inv, q_tool)
    pos_rel = rot_c.T @ (data.xpos[b] - data.xpos[carrier])
    return model.body(carrier).name, pos_rel, q_rel


@functools.cache
def scene_file(name: str) -> Path:
    """Write the scene of arm ``name`` as MJCF (once per process) and return its path."""
    arm = get_arm(name)
    spec = build_spec(arm)
    spec.compile()
    xml = _without_frames(spec.to_xml())
    digest = hashlib.sha256(xml.encode()).hexdigest()[:12]
    folder = Path(tempfile.gettempdir()) / "fuzzy_foaic-scenes"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}-{digest}.xml"
    if not path.is_file():
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp")
        tmp.write_text(xml)
        tmp.replace(path)
    return path


def _without_frames(xml: str) -> str:
    """The MJCF with every identity ``<frame>`` replaced by its children (Pinocchio's parser skips
    frames; ``attach`` leaves the tool in one)."""
    root = ET.fromstring(xml)
    for parent in root.iter():
        for i, child in enumerate(list(parent)):
            if child.tag != "frame":
                continue
            if any(k not in ("pos", "quat") for k in child.attrib) or not _identity(child):
                raise ValueError("an attached <frame> with a pose: expected identity frames only")
            parent.remove(child)
            for j, grandchild in enumerate(list(child)):
                parent.insert(i + j, grandchild)
    return ET.tostring(root, encoding="unicode")


def _identity(frame: ET.Element) -> bool:
    pos = [float(v) for v in frame.get("pos", "0 0 0").split()]
    quat = [float(v) for v in frame.get("quat", "1 0 0 0").split()]
    return pos == [0.0, 0.0, 0.0] and quat == [1.0, 0.0, 0.0, 0.0]


def get_arm(name: str) -> ArmDescription:
    try:
        return ARMS[name]
    except KeyError:
        raise ValueError(f"arm = {name!r} is not known: choose one of {', '.join(ARMS)}") from None
