"""Reading a recording back from code: the ``/signals`` series of an ``.rrd`` as numpy arrays.

rerun-sdk 0.41 has no ``rerun.dataframe``; this walks the file's chunks with
``rerun.chunk.RrdReader`` (Arrow record batches) and reassembles each series in
time order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

TIMELINE = "sim_time"
SIGNALS_ROOT = "/signals/"


def load(path: Path | str) -> dict[str, dict[str, np.ndarray]]:
    """The signals of a recording written by :func:`fuzzy_foaic.viz.recording.write_recording`.

    Returns ``{run label: {signal: values}}`` in the layout of a run's traces
    (:attr:`fuzzy_foaic.bench.records.RunResult.traces`): for each run (strategy
    label) its time ``"t"`` [s] on the ``sim_time`` timeline and every series
    logged under ``/signals/<label>/`` (``f_e``, ``f_obs``, ``f_d`` [N],
    ``force_error`` = ``f_d - f_e`` [N], ``k_e`` [N/m], ``sigma``, ``rho`` [m/s],
    ``u``, ``x_c``, ``x`` [m]), one float64 value per control period, sorted by
    time. Example::

        from fuzzy_foaic.viz import load
        runs = load("recordings/onedof-sine.rrd")
        t, f_e = runs["fuzzy-fo-aic"]["t"], runs["fuzzy-fo-aic"]["f_e"]

    Raises ``FileNotFoundError`` if ``path`` does not exist and ``ValueError`` if a
    series' time stamps differ from its run's others (not a file of this package).
    """
    import pyarrow as pa
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"recording {path} not found")
    parts: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray]]] = {}
    for chunk in RrdReader(path).stream():
        entity = chunk.entity_path
        if not entity.startswith(SIGNALS_ROOT):
            continue
        label, _, signal = entity[len(SIGNALS_ROOT) :].rpartition("/")
        batch = chunk.to_record_batch()
        if TIMELINE not in batch.schema.names or "Scalars:scalars" not in batch.schema.names:
            continue
        t = batch.column(TIMELINE).cast(pa.int64()).to_numpy() * 1e-9  # durations in ns
        values = batch.column("Scalars:scalars").flatten().to_numpy(zero_copy_only=False).astype(float)
        if len(values) != len(t):
            raise ValueError(f"{path}: {entity} holds more than one scalar per time stamp")
        parts.setdefault((label, signal), []).append((t, values))
    out: dict[str, dict[str, np.ndarray]] = {}
    for (label, signal), pieces in parts.items():
        t = np.concatenate([p[0] for p in pieces])
        v = np.concatenate([p[1] for p in pieces])
        order = np.argsort(t, kind="stable")
        run = out.setdefault(label, {})
        if "t" in run:
            if len(run["t"]) != len(t) or np.max(np.abs(run["t"] - t[order]), initial=0.0) > 1e-9:
                raise ValueError(f"{path}: /signals/{label}/{signal} is not on its run's time stamps")
        else:
            run["t"] = t[order]
        run[signal] = v[order]
    return out
