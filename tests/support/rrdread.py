"""Test helper: read an .rrd back with rerun's own API (rerun.chunk.RrdReader) into per-entity rows."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

from plant.runtime import rrnames as rn


@dataclass
class EntityRows:
    """The non-static rows of one entity on `sim_time`: times (ns) and each component's values."""

    t_ns: np.ndarray
    columns: dict[str, list]


def read_rows(path: str | Path) -> tuple[dict[str, EntityRows], set[str], list]:
    """({entity: rows sorted by sim_time}, static entity paths, the file's recordings)."""
    reader = RrdReader(str(path))
    acc: dict[str, tuple[list, dict[str, list]]] = {}
    static: set[str] = set()
    for ch in reader.stream():
        if ch.is_static:
            static.add(ch.entity_path)
            continue
        if rn.TIMELINE not in ch.timeline_names:
            continue
        rb = ch.to_record_batch()
        ts, cols = acc.setdefault(ch.entity_path, ([], {}))
        before, n = len(ts), rb.num_rows
        ts.extend(rb.column(rn.TIMELINE).cast("int64").to_pylist())          # duration[ns]
        names = [k for k in rb.schema.names if ":" in k]                   # components, e.g. Scalars:scalars
        for k in names:
            cols.setdefault(k, [None] * before).extend(rb.column(k).to_pylist())
        for k, v in cols.items():
            if k not in names:
                v.extend([None] * n)
    out = {}
    for e, (ts, cols) in acc.items():
        order = np.argsort(np.array(ts), kind="stable")
        out[e] = EntityRows(np.array(ts, dtype=np.int64)[order], {k: [v[i] for i in order] for k, v in cols.items()})
    return out, static, reader.recordings()


def scalars(rows: EntityRows) -> np.ndarray:
    """The `Scalars:scalars` column as a (rows, width) float array."""
    return np.array(rows.columns["Scalars:scalars"], dtype=float)
