"""A history's records as a table: CSV (always), Parquet (with pyarrow), written atomically."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ishm.errors import IshmError
from ishm.history.record import format_utc, refers_label

__all__ = ["EXPORT_COLUMNS", "export_records", "check_export_path", "records_table"]

#: The exported columns: frequencies and uncertainties in Hz (1σ), speeds in km/h, temperatures in °C.
EXPORT_COLUMNS = ("id", "bridge_id", "start_utc", "end_utc", "frequency_hz", "uncertainty_hz", "reason", "refers_to",
                  "method", "ishm_version", "n_evidence", "n_consistent", "n_runs", "trains", "speeds_kmh",
                  "temperature_c", "temperature_from")


def records_table(records) -> list:
    """One dict per record with :data:`EXPORT_COLUMNS` (lists joined by ``;``, ``refers_to`` as loaded/unloaded)."""
    return [{"id": r.record_id, "bridge_id": r.bridge_id, "start_utc": format_utc(r.start_utc),
             "end_utc": format_utc(r.end_utc), "frequency_hz": r.frequency_hz, "uncertainty_hz": r.uncertainty_hz,
             "reason": r.reason, "refers_to": refers_label(r.refers_to), "method": r.method,
             "ishm_version": r.ishm_version, "n_evidence": r.n_evidence, "n_consistent": r.n_consistent,
             "n_runs": r.n_runs, "trains": ";".join(r.trains), "speeds_kmh": ";".join(f"{v:g}" for v in r.speeds_kmh),
             "temperature_c": r.temperature_c, "temperature_from": r.temperature_from} for r in records]


def check_export_path(path) -> str:
    """The format of ``path`` (``"csv"`` or ``"parquet"``), refusing others and Parquet without pyarrow."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise IshmError(f"--out {path}: Parquet needs pyarrow (pip install 'ishm[parquet]'), or write a .csv") from None
        return "parquet"
    raise IshmError(f"--out {path} must end in .csv or .parquet")


def export_records(records, path) -> int:
    """Write ``records`` to ``path`` (.csv or .parquet) under a temporary name, renamed when complete; the row count."""
    from ishm.io.atomic import atomic_write

    kind = check_export_path(path)
    rows = records_table(records)
    if kind == "csv":
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=EXPORT_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in rows)
        with atomic_write(path, "w", encoding="utf-8", newline="") as f:
            f.write(text.getvalue())
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(rows) if rows else pa.table({c: [] for c in EXPORT_COLUMNS})
        with atomic_write(path, "wb") as f:
            pq.write_table(table, f)
    return len(rows)
