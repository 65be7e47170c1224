"""The plants of a batch: every world's MuJoCo truth and Pinocchio inner loop, a period at a time.

:class:`PlantBatch` holds one :class:`~fuzzy_foaic.plants.base.Plant` per world (built as a
single run builds it: the same model, the same start) and steps the worlds it is given per
control period. The worlds of one plant kind and one MuJoCo model structure
(:func:`~fuzzy_foaic.plants.world_group.group_key`) are stepped in a :class:`~fuzzy_foaic.plants.world_group.VectorGroup`:
the arithmetic between the physics calls array operations over the worlds, the physics through the
provider the backend names (:class:`~fuzzy_foaic.plants.provider.Physics`): one MuJoCo batch and
Pinocchio world by world (:class:`~fuzzy_foaic.plants.physics.BatchPhysics`), or MuJoCo Warp on a
device (:class:`~fuzzy_foaic.plants.warp.WarpPhysics`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..scenario import Scenario, ScenarioError
from .base import Plant
from .factory import make_plant
from .inner_loop import torques_ok
from .physics import BatchPhysics
from .provider import Physics
from .world_group import VectorGroup, group_key

MAX_VALUE = Plant.MAX_VALUE
BACKENDS = ("mujoco", "warp")
"""The physics of a batch: MuJoCo's C library world by world, or MuJoCo Warp on a device (``docs/warp.md``)."""
DEVICES = ("cpu", "cuda")


def parse_backend(text: str) -> tuple[str, str | None]:
    """``"mujoco"``, ``"warp"`` or ``"warp:DEVICE"`` as ``(backend, device)`` (``device`` ``None``: the default)."""
    backend, _, device = text.partition(":")
    if backend not in BACKENDS:
        raise ScenarioError(f"--backend {backend!r} is not allowed: choose {' or '.join(BACKENDS)}")
    if device and (backend != "warp" or device not in DEVICES):
        raise ScenarioError(f"--device {device!r} is not allowed: choose {' or '.join(DEVICES)} (with --backend warp)")
    return backend, device or None


def check_backend(text: str) -> str:
    """``text`` checked before any run (:func:`parse_backend`; for Warp: installed, and the device
    present); returns it with the device resolved (``"warp"`` -> ``"warp:cuda"`` or ``"warp:cpu"``)."""
    backend, device = parse_backend(text)
    if backend != "warp":
        return backend
    from .warp import resolve_device

    return f"warp:{resolve_device(device)}"


def backend_name(backend: str, device: str | None) -> str:
    """The one string :func:`parse_backend` reads for ``--backend`` and ``--device``."""
    if backend == "warp" and device:
        return f"warp:{device}"
    if device:
        raise ScenarioError(f"--device {device}: only with --backend warp")
    return parse_backend(backend)[0]


def physics_provider(plants: Sequence[Plant], backend: str, device: str | None, threads: int) -> Physics:
    """The physics of one group's ``plants`` on ``backend``: MuJoCo's batch on ``threads`` threads
    (``"mujoco"``), or MuJoCo Warp on the resolved ``device`` (``"warp"``)."""
    if backend == "warp":
        from .warp import WarpPhysics

        return WarpPhysics(plants, device)
    return BatchPhysics(plants, threads)


class PlantBatch:
    """Plants of many worlds, stepped together (module docstring).

    Args:
        scenarios: one validated scenario per world.
        vectorise: step the worlds that allow it as arrays (``False``: every world through its
            plant's methods, the single run's own code; for tests).
        threads: the threads of each group's MuJoCo batch (the ``mujoco`` backend).
        backend: ``"mujoco"`` (C MuJoCo's batch API, float64) or ``"warp"`` (MuJoCo Warp, every
            group's worlds in one device call, float32: :mod:`~fuzzy_foaic.plants.warp`), with the
            Warp device after a colon (``"warp:cpu"``, ``"warp:cuda"``; ``"warp"``: CUDA where present).
    """

    def __init__(
        self, scenarios: Sequence[Scenario], vectorise: bool = True, backend: str = "mujoco", threads: int = 1
    ) -> None:
        backend, device = parse_backend(backend)
        self.backend = backend
        self._vectorise = vectorise = vectorise or backend == "warp"
        self._shared = vectorise and backend == "mujoco"
        """The worlds' plants compute their rest state in their scene's shared ``MjData`` (:attr:`Plant.shares_data`)."""
        self.plants: list[Plant] = [self._plant(sc) for sc in scenarios]
        self.x_r = np.array([p.reference_position for p in self.plants])
        """Each world's reference ``x_r`` [m along its normal]."""
        self._ramp = np.zeros((len(self.plants), 2))
        """Each world's ramp approach: ``(start_offset_m, approach_speed_m_s)``, zeros for a step."""
        for i, p in enumerate(self.plants):
            self._set_approach(i, p)
        keys: dict[tuple, list[int]] = {}
        grouping = group_key
        if backend == "warp":
            from .warp import resolve_device, warp_key

            grouping = warp_key
            device = resolve_device(device)
        for i, p in enumerate(self.plants):
            key = grouping(p) if vectorise else None
            if key is not None:  # else stepped through its plant's own methods
                keys.setdefault(key, []).append(i)
            elif backend == "warp":
                raise ValueError(f"--backend warp: world {i}'s plant ({type(p).__name__}) has no batched form")
        self.groups = []
        for members in keys.values():
            plants = [self.plants[i] for i in members]
            self.groups.append(VectorGroup(plants, physics_provider(plants, backend, device, threads)))
        self._group_of = np.full(len(self.plants), -1, dtype=np.intp)
        """Each world's group (-1: stepped through its plant's methods)."""
        self._row_of = np.zeros(len(self.plants), dtype=np.intp)
        for g, members in enumerate(keys.values()):
            for row, i in enumerate(members):
                self._group_of[i] = g
                self._row_of[i] = row
        self._pending: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._split_key, self._split_memo = None, None

    def _plant(self, scenario: Scenario) -> Plant:
        """The plant of a world of this batch, at rest: sharing its scene's data where its world joins a
        group (the batch holds its state), its own where it is stepped through its own methods."""
        plant = make_plant(scenario, shared_data=self._shared)
        if plant.shares_data and group_key(plant) is None:
            plant = make_plant(scenario)
        return plant

    def _place(self, i: int) -> tuple[int, int] | None:
        """World ``i``'s ``(group, row)``, or ``None`` for a world stepped through its plant."""
        g = int(self._group_of[i])
        return None if g < 0 else (g, int(self._row_of[i]))

    def __len__(self) -> int:
        return len(self.plants)

    def _split(self, worlds: np.ndarray) -> tuple[list[tuple[int, np.ndarray, np.ndarray]], list[int]]:
        """``worlds`` by group: ``[(group, rows in it, positions in worlds)]`` and the positions of the
        worlds stepped through their plants. A period asks it of the same worlds several times
        (observe, the resets, the command): the last answer is kept for the same worlds."""
        worlds = np.asarray(worlds, dtype=np.intp)
        key = worlds.tobytes()
        if key == self._split_key:
            return self._split_memo
        groups = self._group_of[worlds]
        split = []
        for g in range(len(self.groups)):
            pos = np.nonzero(groups == g)[0]
            if pos.size:
                split.append((g, self._row_of[worlds[pos]], pos))
        self._split_key, self._split_memo = key, (split, np.nonzero(groups < 0)[0].tolist())
        return self._split_memo

    def rest_force(self, i: int) -> float:
        """World ``i``'s wrist reading at rest, before the first period [N] (what a tare zeroes)."""
        return self.plants[i].rest.observed_force_n

    def last_command(self, i: int) -> float:
        """The tip command world ``i`` was sent last [m along n] (its start, ``x_r - plant.start_offset_m``, before the first)."""
        where = self._place(i)
        if where is None:
            return self.plants[i].x_c
        return float(self.groups[where[0]].x_c[where[1]])

    def observe(self, worlds: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f_e, x, f_raw)`` of ``worlds``: the true normal contact force [N], the tip's position
        along the normal from the true surface [m] and the wrist sensor's normal force [N] (tool
        weight and inertia removed, before noise and the sensor stages); arrays valid until the
        next period (they may be views of the groups' own)."""
        count = len(worlds)
        split, scalar = self._split(worlds)
        if len(split) == 1 and not scalar:  # one group: its answer in the worlds' order
            return self.groups[split[0][0]].observe(split[0][1])
        f_e, x, f_raw = np.empty(count), np.empty(count), np.empty(count)
        for g, rows, pos in split:
            f_e[pos], x[pos], f_raw[pos] = self.groups[g].observe(rows)
        for pos in scalar:
            plant = self.plants[int(worlds[pos])]
            f_e[pos] = plant.contact_force()
            x[pos] = plant.tip_normal_position()
            f_raw[pos] = plant.observed_force()
        return f_e, x, f_raw

    def diverged(self, i: int) -> bool:
        """MuJoCo reset world ``i``'s state (an instability it detected)."""
        where = self._place(i)
        if where is None:
            return self.plants[i].diverged()
        return bool(self.groups[where[0]].reset_flag[where[1]])

    def resets(self, worlds: np.ndarray) -> np.ndarray:
        """:meth:`diverged` of every world of ``worlds``."""
        split, scalar = self._split(worlds)
        if len(split) == 1 and not scalar:
            return self.groups[split[0][0]].reset_flag[split[0][1]]
        out = np.zeros(len(worlds), dtype=bool)
        for g, rows, pos in split:
            out[pos] = self.groups[g].reset_flag[rows]
        for pos in scalar:
            out[pos] = self.plants[int(worlds[pos])].diverged()
        return out

    def faults(self, worlds: np.ndarray) -> dict[int, str]:
        """The positions in ``worlds`` of the worlds that a device group stopped (its buffers
        overflowed: :meth:`~fuzzy_foaic.plants.warp.WarpPhysics.faults`), with why."""
        out: dict[int, str] = {}
        for g, rows, pos in self._split(worlds)[0]:  # the period's split (resets asked it already)
            for k, why in self.groups[g].physics.faults(rows).items():
                out[int(pos[k])] = why
        return out

    def command(self, worlds: Sequence[int], x_c: np.ndarray) -> list[int]:
        """The inner loop of ``worlds`` towards their tip commands ``x_c`` [m along n] (held for
        :meth:`advance`); returns the worlds whose joint torque is beyond MuJoCo's limit or not finite
        (:meth:`Plant.command_is_finite`'s test: the largest magnitude, a NaN after the first ignored)."""
        bad = []
        split, scalar = self._split(worlds)
        self._pending = {}
        for g, rows, pos in split:
            tau = self.groups[g].command(rows, x_c if len(split) == 1 and not scalar else x_c[pos])
            ok = np.empty(len(rows), dtype=bool)
            fine = torques_ok(tau, MAX_VALUE, ok)
            self._pending[g] = (rows, tau) if fine == len(rows) else (rows[ok], tau[ok])
            bad += [int(worlds[p]) for p in pos[~ok]]
        for pos in scalar:
            plant = self.plants[int(worlds[pos])]
            plant.command(float(x_c[pos]))
            if not plant.command_is_finite():
                bad.append(int(worlds[pos]))
        return bad

    def advance(self, worlds: Sequence[int]) -> None:
        """The physics of ``worlds`` over one control period (the commands :meth:`command` held)."""
        split, scalar = self._split(worlds)
        for g, rows, _ in split:
            held_rows, tau = self._pending[g]
            if held_rows is not rows and not np.array_equal(held_rows, rows):  # some stopped after their command
                keep = np.isin(held_rows, rows)
                held_rows, tau = held_rows[keep], tau[keep]
            self.groups[g].advance(held_rows, tau)
        for pos in scalar:
            self.plants[int(worlds[pos])].advance()
        self._pending = {}

    def finish(self, i: int) -> None:
        """After world ``i``'s last period: what its plant's own metrics read (an arm's path log)."""
        where = self._place(i)
        if where is not None:
            self.groups[where[0]].finish(where[1])

    def replace(self, i: int, scenario: Scenario) -> None:
        """World ``i`` takes a new plant for ``scenario`` (built as a single run builds it), at rest:
        its next run. The plant must be of the world's kind (:func:`~fuzzy_foaic.plants.world_group.group_key`)."""
        plant = self._plant(scenario)
        where = self._place(i)
        if where is None:
            if group_key(plant) is not None and self._vectorise:
                raise ValueError(f"world {i}: a {type(plant).__name__} cannot take the place of a world of another kind")
            self.plants[i] = plant
        else:
            self.groups[where[0]].load(where[1], plant)
            self.plants[i] = plant
        self.x_r[i] = plant.reference_position
        self._set_approach(i, plant)

    def _set_approach(self, i: int, plant: Plant) -> None:
        pp = plant.scenario.plant
        self._ramp[i] = (pp.start_offset_m, pp.approach_speed_m_s) if pp.ramped else (0.0, 0.0)
        self._ramped = bool(self._ramp[:, 0].any())
        """Some world approaches on a ramp (its reference moves)."""

    def references(self, worlds: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The references of ``worlds`` at their times ``t`` [s] that the strategies' offsets add to
        [m along n]: :meth:`Plant.reference_at` of each (the same float operations, bit for bit)."""
        x_r = self.x_r[worlds]
        if not self._ramped:
            return x_r
        ramp = self._ramp[worlds]
        return x_r - np.maximum(0.0, ramp[:, 0] - ramp[:, 1] * t)

    def path_metrics(self, i: int, t: np.ndarray, contact_stage_s: float) -> dict:
        return self.plants[i].path_metrics(t, contact_stage_s)

    def warnings(self, i: int) -> dict[str, int]:
        """World ``i``'s MuJoCo warnings so far, by name (:meth:`Plant.warnings`)."""
        where = self._place(i)
        return self.plants[i].warnings() if where is None else self.groups[where[0]].physics.warnings(where[1])
