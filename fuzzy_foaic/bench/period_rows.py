"""The lockstep engine's bookkeeping of a period as compiled loops over its worlds.

:class:`~fuzzy_foaic.bench.batch.Lockstep` keeps one entry per world in arrays; each function
here does, world by world in one compiled loop (numba, no fast-math: IEEE operations in the order
written), what the single run does for its one world, so that a period costs a few calls whatever
the batch's size. The per-world arithmetic is the single run's own: the force law and the
stiffness at ``t = k T`` are the laws' own values, tabulated once per distinct law
(:func:`law_table`); the checks' loop is :func:`~fuzzy_foaic.bench.stops.checks_rows`, beside the
function it compiles (numba renews a cached function when its own file changes, not another).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def law_table(value, steps: int, period_s: float) -> np.ndarray:
    """``value(k T)`` for ``k = 0 .. steps - 1`` (a force law's ``f_d`` or a surface's ``k_e`` at
    each period's start): the law's own floats, computed once for the worlds that share it."""
    return np.array([value(k * period_s) for k in range(steps)])


@njit(cache=True, nogil=True)
def laws_rows(k, done, desired, law_of, f_d_table, surface_of, k_e_table, f_d, k_e):  # pragma: no cover - compiled
    """Every world's ``k_e`` [N/m] and, where ``desired``, its ``f_d`` [N] at its period ``k[j]``
    (from its law's table row); a world that is ``done`` gets ``f_d = 0`` (a zero force error for
    its strategy's lanes)."""
    for j in range(k.shape[0]):
        k_e[j] = k_e_table[surface_of[j], k[j]]
        if done[j]:
            f_d[j] = 0.0
        elif desired:
            f_d[j] = f_d_table[law_of[j], k[j]]


@njit(cache=True, nogil=True)
def refills_due(alive, k, noise_std, block, due):  # pragma: no cover - compiled
    """The worlds of ``alive`` whose block of noise is used up (``k`` a multiple of ``block``) and
    that have noise: into ``due``; returns their count."""
    count = 0
    for i in range(alive.shape[0]):
        j = alive[i]
        if k[j] % block == 0 and noise_std[j] != 0.0:
            due[count] = j
            count += 1
    return count


@njit(cache=True, nogil=True)
def noisy_rows(alive, k, block, noise_std, noise, raw, obs):  # pragma: no cover - compiled
    """The wrist readings ``raw`` of ``alive`` with each world's seeded noise of its period added:
    ``raw + sigma n_k`` into ``obs``."""
    for i in range(alive.shape[0]):
        j = alive[i]
        obs[i] = raw[i] + noise_std[j] * noise[j, k[j] % block]


@njit(cache=True, nogil=True)
def record_rows(alive, k, table, sources, t, f_e, f_obs, f_d, k_e, x, x_c, u, reached):  # pragma: no cover - compiled
    """Each world's row of its period ``k[i]`` in ``table[j, k]``: the trace columns chosen by
    ``sources`` (their indices in :data:`~fuzzy_foaic.bench.records.TRACE_NAMES`, whose order the
    arguments ``t .. u`` follow; all in ``alive``'s order but ``f_d``, by world); ``reached[j]`` the
    periods recorded."""
    for i in range(alive.shape[0]):
        j = alive[i]
        row = table[j, k[i]]
        for c in range(sources.shape[0]):
            s = sources[c]
            if s == 0:
                row[c] = t[i]
            elif s == 1:
                row[c] = f_e[i]
            elif s == 2:
                row[c] = f_obs[i]
            elif s == 3:
                row[c] = f_d[j]
            elif s == 4:
                row[c] = k_e[i]
            elif s == 5:
                row[c] = x[i]
            elif s == 6:
                row[c] = x_c[i]
            else:
                row[c] = u[i]
        reached[j] = k[i] + 1


@njit(cache=True, nogil=True)
def finish_rows(alive, k, steps, stop, done, go):  # pragma: no cover - compiled
    """After the checks: a world at its last period (``k[i] = steps[j] - 1``) is ``done``; ``go[i]``
    the worlds neither stopped nor done, to command and advance. Returns their count."""
    count = 0
    for i in range(alive.shape[0]):
        j = alive[i]
        last = k[i] == steps[j] - 1
        if last:
            done[j] = True
        go[i] = not stop[i] and not last
        count += go[i]
    return count


class LawRows:
    """Each distinct law's values at every period's start (:func:`law_table`), one row per law in
    use by a batch's worlds, and each world's row (:attr:`of`): what :func:`laws_rows` reads. A
    world given another law (its next run) takes the row of an equal law, or a row no world uses
    any more, or a new one: a law's values are computed once while some world uses it.

    Args:
        worlds: the batch's worlds.
        steps: the periods tabulated (one more than the longest run's: a finished world's clock).
        period_s: the control period [s].
    """

    def __init__(self, worlds: int, steps: int, period_s: float) -> None:
        self.steps, self.period_s = steps, period_s
        self.table = np.empty((0, steps))
        """The laws' values, one row per law (rows of no law are left as they were)."""
        self.of = np.zeros(worlds, dtype=np.intp)
        self._keys: list = [None] * worlds
        self._row: dict = {}
        self._users: list[int] = []
        self._free: list[int] = []

    def assign(self, j: int, key, value) -> None:
        """World ``j`` follows the law ``key`` (hashable), whose value at ``t`` [s] is ``value(t)``."""
        old = self._keys[j]
        if old is not None:
            if old == key:
                return
            r = self._row[old]
            self._users[r] -= 1
            if not self._users[r]:
                del self._row[old]
                self._free.append(r)
        r = self._row.get(key)
        if r is None:
            r = self._free.pop() if self._free else self._grow()
            self.table[r] = law_table(value, self.steps, self.period_s)
            self._row[key] = r
        self._users[r] += 1
        self.of[j] = r
        self._keys[j] = key

    def _grow(self) -> int:
        """A new row (the table's capacity doubled when full); its index."""
        used = len(self._users)
        if used == self.table.shape[0]:
            grown = np.empty((max(1, 2 * used), self.steps))
            grown[:used] = self.table
            self.table = grown
        self._users.append(0)
        return used


@njit(cache=True, nogil=True)
def nonfinite_rows(alive, u, f_obs, f_d, bad):  # pragma: no cover - compiled
    """The worlds of ``alive`` whose offset ``u[j]`` is not finite for finite forces ``f_obs[j]``,
    ``f_d[j]`` (a strategy's error, as the single run's check): into ``bad``; returns their count."""
    count = 0
    for i in range(alive.shape[0]):
        j = alive[i]
        if not np.isfinite(u[j]) and np.isfinite(f_obs[j]) and np.isfinite(f_d[j]):
            bad[count] = j
            count += 1
    return count
