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
"""

from __future__ import annotations

import mujoco

IMPEDANCE = 0.01
"""Constant solimp impedance ``d`` of the surface (``solimp = d d 0.001 0.5 2``)."""


class CompliantSurface:
    """Sets the surface geom's ``solref`` so that contact force / penetration = ``k_e`` [N/m].

    Args:
        model: the MuJoCo model (modified in place: the surface geom's solimp/solref).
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
        model.geom_solimp[self.geom_id, :] = (IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0)
        self.diag_a = float(model.body_invweight0[tool_id, 0] + model.body_invweight0[surface_body, 0])
        self._scale = (1.0 - IMPEDANCE) * self.diag_a
        self._solref = model.geom_solref[self.geom_id]  # view into the model
        self.only_contact = _only_pairs_with(model, self.geom_id)
        """Every geom pair that can collide includes the surface: then every contact is one of its
        frictionless (one-row) contacts, and MuJoCo puts contact rows last in the constraint arrays."""

    def set(self, stiffness_n_per_m: float, damping_n_s_per_m: float = 0.0) -> None:
        """Make the contact a spring ``k_e`` [N/m] with damper ``b_e`` [N s/m] from the next step on."""
        s = self._scale
        self._solref[0] = -stiffness_n_per_m * s
        self._solref[1] = -damping_n_s_per_m * s

    def normal_force(self, data: mujoco.MjData) -> float:
        """Sum of the normal contact forces [N] between the surface geom and anything else.

        The surface's contacts are frictionless (``condim = 1``): each has one
        constraint row, whose force is the normal force.
        """
        ncon = data.ncon
        if ncon == 0:
            return 0.0
        if self.only_contact:  # the last ncon constraint rows, one per contact (no per-contact look-up)
            efc = data.efc_force
            return float(efc[-1]) if ncon == 1 else float(efc[-ncon:].sum())
        con = data.contact
        g = self.geom_id
        efc = data.efc_force
        total = 0.0
        # plain Python over the (few) contacts: cheaper than numpy masks at this size
        for g1, g2, adr in zip(con.geom1.tolist(), con.geom2.tolist(), con.efc_address.tolist()):
            if g1 == g or g2 == g:
                total += efc[adr]
        return float(total)


def _only_pairs_with(model: mujoco.MjModel, geom_id: int) -> bool:
    """No geom pair without ``geom_id`` can collide (contype/conaffinity filter, no explicit ``<pair>``),
    and every geom that can touch it makes a one-row (``condim = 1``) contact with it."""
    if model.npair:
        return False
    contype, conaff = model.geom_contype, model.geom_conaffinity
    others = [g for g in range(model.ngeom) if g != geom_id and (contype[g] or conaff[g])]
    for i, a in enumerate(others):
        for b in others[i + 1 :]:
            if (contype[a] & conaff[b]) or (contype[b] & conaff[a]):
                return False
    return True
