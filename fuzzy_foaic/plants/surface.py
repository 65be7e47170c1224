"""A MuJoCo contact whose stiffness is ``k_e(t)`` in N/m, rewritten once per control period.

MuJoCo's direct-mode ``solref = (-K, -B)`` is not a stiffness in N/m: at rest
the constraint force is ``K pen / ((1 - d) A)``, with ``d`` the (constant)
solimp impedance and ``A`` the contact row's ``efc_diagA``, which MuJoCo takes
from ``body_invweight0`` of the two bodies (a model constant, not the
configuration's true inverse inertia). Scaling ``K`` and ``B`` by ``(1 - d) A``
gives ``f = K pen + B pen'`` (``docs/open-points.md``); a test
measures the effective stiffness. The contact is frictionless (``condim = 1``):
with this very soft impedance MuJoCo's friction rows would give almost no
friction, so the polishing friction is modelled apart (:mod:`fuzzy_foaic.plants.friction`).

The normal contact force and the tip's velocity are read from two sensors added to every scene
(:func:`add_contact_sensors`): a ``touch`` sensor whose zone holds the whole surface body (the
sum of its contacts' normal forces, MuJoCo's constraint forces themselves for these one-row
contacts) and a ``framelinvel`` sensor at the tip. Sensors are what MuJoCo's batch API hands back
per world (:mod:`fuzzy_foaic.plants.physics`), and one reading serves the single run and the batch.
"""

from __future__ import annotations

import mujoco

IMPEDANCE = 0.01
"""Constant solimp impedance ``d`` of the surface (``solimp = d d 0.001 0.5 2``)."""
TOUCH_SENSOR = "surface_touch"
"""The ``touch`` sensor of the surface body's contacts (:func:`add_contact_sensors`)."""
VELOCITY_SENSOR = "tip_velocity"
"""The ``framelinvel`` sensor of the tool tip (:func:`add_contact_sensors`)."""
_ZONE_SITE = "surface_touch_zone"
_ZONE_RADIUS_M = 100.0
"""The touch sensor's zone: a sphere about the surface body that holds every point of its contacts."""


def add_contact_sensors(spec: mujoco.MjSpec, surface_geom: str, tip_site: str) -> None:
    """Add the surface's touch sensor (:data:`TOUCH_SENSOR`) and the tip's velocity sensor
    (:data:`VELOCITY_SENSOR`, world frame) to ``spec``, after its own sensors."""
    body = spec.geom(surface_geom).parent
    body.add_site(name=_ZONE_SITE, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[_ZONE_RADIUS_M, 0.0, 0.0], group=5)
    site = mujoco.mjtObj.mjOBJ_SITE
    spec.add_sensor(name=TOUCH_SENSOR, type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=site, objname=_ZONE_SITE)
    spec.add_sensor(name=VELOCITY_SENSOR, type=mujoco.mjtSensor.mjSENS_FRAMELINVEL, objtype=site, objname=tip_site)


class CompliantSurface:
    """Sets the surface geom's ``solref`` so that contact force / penetration = ``k_e`` [N/m].

    Args:
        model: the MuJoCo model (modified in place: the surface geom's solimp/solref), with the
            sensors of :func:`add_contact_sensors`.
        surface_geom: name of the surface geom (must have the highest ``priority``).
        tool_body: name of the body that touches it.
    """

    def __init__(self, model: mujoco.MjModel, surface_geom: str, tool_body: str) -> None:
        self.model = model
        self.geom_id = model.geom(surface_geom).id
        surface_body = int(model.geom_bodyid[self.geom_id])
        tool_id = model.body(tool_body).id
        self.tool_body_id = tool_id
        if int(model.geom_condim[self.geom_id]) != 1:
            raise ValueError(
                f"geom {surface_geom!r}: condim = {int(model.geom_condim[self.geom_id])}, allowed 1 "
                "(a frictionless contact; the polishing friction is modelled apart, fuzzy_foaic.plants.friction)"
            )
        _check_alone_on_body(model, self.geom_id, surface_body, surface_geom)
        model.geom_solimp[self.geom_id, :] = (IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0)
        self.diag_a = float(model.body_invweight0[tool_id, 0] + model.body_invweight0[surface_body, 0])
        self._scale = (1.0 - IMPEDANCE) * self.diag_a
        self._solref = model.geom_solref[self.geom_id]  # view into the model
        self.touch_adr = int(model.sensor_adr[model.sensor(TOUCH_SENSOR).id])
        """Where the touch sensor's reading is in ``sensordata``."""
        self.velocity_adr = int(model.sensor_adr[model.sensor(VELOCITY_SENSOR).id])
        """Where the tip's linear velocity (3,) [m/s, world] is in ``sensordata``."""

    @property
    def solref_scale(self) -> float:
        """``(1 - d) A``: ``solref = -scale (k_e, b_e)`` gives ``f = k_e pen + b_e pen'``."""
        return self._scale

    def set(self, stiffness_n_per_m: float, damping_n_s_per_m: float = 0.0) -> None:
        """Make the contact a spring ``k_e`` [N/m] with damper ``b_e`` [N s/m] from the next step on."""
        s = self._scale
        self._solref[0] = -stiffness_n_per_m * s
        self._solref[1] = -damping_n_s_per_m * s

    def normal_force(self, data: mujoco.MjData) -> float:
        """Sum of the normal contact forces [N] between the surface and anything else, of the last
        physics step (the touch sensor: each frictionless contact's one constraint force)."""
        return float(data.sensordata[self.touch_adr])


def _check_alone_on_body(model: mujoco.MjModel, geom_id: int, body: int, name: str) -> None:
    """The touch sensor counts the contacts of the surface's BODY: no other geom of that body may collide."""
    for g in range(model.ngeom):
        if g != geom_id and model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g]):
            raise ValueError(f"geom {name!r}: the only geom of its body that can collide (another is {model.geom(g).name!r})")
