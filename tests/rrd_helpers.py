"""Reading .rrd recordings back in tests (rerun.chunk.RrdReader)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from rerun.chunk import RrdReader

__all__ = ["blueprint_rows", "latest_at", "static_rows", "temporal_rows", "unpack_rgba"]


def temporal_rows(path: Path) -> dict[str, list[tuple[int, dict]]]:
    """Entity path -> [(iteration, row as a dict of columns)], over every temporal chunk."""
    rows: dict[str, list[tuple[int, dict]]] = defaultdict(list)
    for chunk in RrdReader(path).stream().filter(has_timeline="iteration"):
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if ":" in n]
        iterations = batch.column("iteration").to_pylist()
        columns = {n: batch.column(n).to_pylist() for n in names}
        for k, it in enumerate(iterations):
            rows[chunk.entity_path].append((it, {n: columns[n][k] for n in names}))
    return rows


def static_rows(path: Path) -> dict[str, dict]:
    """Entity path -> its static row as a dict of columns."""
    out = {}
    for chunk in RrdReader(path).stream().filter(is_static=True):
        batch = chunk.to_record_batch()
        out[chunk.entity_path] = {
            n: batch.column(n).to_pylist()[-1] for n in batch.schema.names if ":" in n
        }
    return out


def blueprint_rows(path: Path) -> dict[str, dict]:
    """Entity path -> last row of the file's (last) blueprint store, as a dict of columns."""
    reader = RrdReader(path)
    stores = reader.blueprints()
    assert stores, f"{path}: no blueprint"
    out: dict[str, dict] = defaultdict(dict)
    for chunk in reader.stream(store=stores[-1]):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name:
                values = [v for v in batch.column(name).to_pylist() if v is not None]
                if values:
                    out[chunk.entity_path][name] = values[-1]
    return dict(out)


def latest_at(rows: list[tuple[int, dict]], time: int) -> dict | None:
    """The last of an entity's ``(iteration, row)`` at or before ``time`` (None if none)."""
    before = [row for it, row in sorted(rows, key=lambda r: r[0]) if it <= time]
    return before[-1] if before else None


def unpack_rgba(packed: int) -> tuple[int, int, int]:
    """rerun's packed 0xRRGGBBAA colour as (r, g, b)."""
    return (packed >> 24) & 0xFF, (packed >> 16) & 0xFF, (packed >> 8) & 0xFF
