"""A device group's traffic with its device: many arrays read in one copy, written in one upload; the graph.

Each read of a device array waits for the device's queue and copies across the bus; each upload is
a copy from the host (:func:`assign_rows`: some rows of one array, when a world is loaded).
:class:`Gather` copies the arrays it reads into one staging buffer on the device (device-to-device
copies, queued without a wait) and reads that buffer once; :class:`Scatter` uploads the host's
values in one buffer and copies them into their arrays on the device. The
values are the arrays' own, bit for bit: the staging buffers hold their 4-byte scalars as they are
(``float32`` and ``int32`` alike), viewed back as each array's ``numpy()`` would give them.
:func:`capture` records a CUDA graph, or says in one line why it could not.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence

import numpy as np


def _flat(wp, arr):
    """``arr`` (contiguous, of 4-byte scalars) as a 1-D array of its scalars on the same memory,
    with its ``numpy()`` dtype and shape."""
    scalar = wp.dtype_to_numpy(getattr(arr.dtype, "_wp_scalar_type_", arr.dtype))
    per = wp.types.type_size_in_bytes(arr.dtype) // np.dtype(scalar).itemsize
    if np.dtype(scalar).itemsize != 4 or not arr.is_contiguous:
        raise ValueError(f"warp_io: {arr.dtype} arrays (non-contiguous or not of 4-byte scalars) cannot be staged")
    shape = tuple(arr.shape) + tuple(getattr(arr.dtype, "_shape_", ()))
    flat = wp.array(ptr=arr.ptr, dtype=wp.float32, shape=(arr.size * per,), device=arr.device, copy=False)
    return flat, np.dtype(scalar), shape


class Gather:
    """The arrays of ``arrays`` (name -> device array, the same every call) read in one copy."""

    def __init__(self, wp, arrays: Mapping[str, object]) -> None:
        self._wp = wp
        self._parts = []
        offset = 0
        for name, arr in arrays.items():
            flat, dtype, shape = _flat(wp, arr)
            self._parts.append((name, flat, offset, dtype, shape))
            offset += flat.size
        self._buffer = wp.empty(offset, dtype=wp.float32, device=next(iter(arrays.values())).device)

    def read(self) -> dict[str, np.ndarray]:
        """Every array's values now (copies: the next read does not change them)."""
        wp = self._wp
        for _, flat, offset, _, _ in self._parts:
            wp.copy(self._buffer, flat, dest_offset=offset, count=flat.size)
        host = self._buffer.numpy().copy()  # the one wait and copy (on the CPU device a view: copied)
        return {name: host[o : o + flat.size].view(dtype).reshape(shape) for name, flat, o, dtype, shape in self._parts}


class Scatter:
    """Host values for ``arrays`` (device arrays of ``float32`` scalars, the same every call) sent in one upload."""

    def __init__(self, wp, arrays: Sequence[object]) -> None:
        self._wp = wp
        self._parts = []
        offset = 0
        for arr in arrays:
            flat, dtype, _ = _flat(wp, arr)
            if dtype != np.float32:
                raise ValueError(f"warp_io: a Scatter writes float32 arrays, not {dtype}")
            self._parts.append((flat, offset))
            offset += flat.size
        self._host = np.zeros(offset, dtype=np.float32)
        self._buffer = wp.empty(offset, dtype=wp.float32, device=arrays[0].device)

    def write(self, values: Sequence[np.ndarray]) -> None:
        """Each array takes its values (``numpy()``'s shape, cast to ``float32`` as ``assign`` casts)."""
        wp = self._wp
        for (flat, offset), value in zip(self._parts, values):
            self._host[offset : offset + flat.size] = np.asarray(value, dtype=np.float32).ravel()
        self._buffer.assign(self._host)  # the one upload
        for flat, offset in self._parts:
            wp.copy(flat, self._buffer, src_offset=offset, count=flat.size)


def assign_rows(arr, rows, values: np.ndarray) -> None:
    """Rows ``rows`` (indices or a mask) of the device array ``arr`` take ``values``; the others keep theirs."""
    host = arr.numpy().copy()  # a copy: on the CPU device ``numpy()`` is a view of the array
    host[rows] = values
    arr.assign(host)


def capture(wp, body):
    """``body()`` captured as a CUDA graph, or ``None`` where the capture fails (one warning line on stderr
    says why; the caller then steps without a graph)."""
    try:
        with wp.ScopedCapture() as capture:
            body()
    except Exception as exc:  # Warp and CUDA raise their own types (an allocation inside a conditional body)
        why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        print(f"warning: --backend warp: CUDA graph capture failed ({type(exc).__name__}: {why}); "
              "stepping without a graph", file=sys.stderr, flush=True)  # fmt: skip
        return None
    return capture.graph


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The ``[start, stop)`` runs of consecutive true entries of ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0].tolist(), np.nonzero(edges == -1)[0].tolist()))
