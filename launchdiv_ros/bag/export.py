"""Writing a bag's tables (:mod:`.tables`) as files: Parquet or CSV, and a manifest.

``samples``, ``verdicts`` and ``sweeps`` (``.parquet`` or ``.csv``) and ``export.json`` (the
bag, each table's file, rows, columns with their units, and the notes on what was not read).
Each file is whole or absent: everything is written to temporary files in the folder first and
renamed only once all of them are written. CSV needs nothing beyond the standard library (every
float written as Python's ``repr``, which reads back exactly); Parquet needs pyarrow, the
``export`` extra (``pip install -e ".[export]"``).
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from launchdiv_ros.bag.tables import BagTables, Table, kind_of
from launchdiv_ros.core.errors import InputError, printable

FORMATS = ("parquet", "csv")
MANIFEST = "export.json"
#: The extra that brings pyarrow and pandas, as the install line says it.
EXTRA_HINT = 'pip install -e ".[export]"'

# The unit of each column (SI; "" for a count, a name or a flag).
UNITS = {"lambda_N": "N", "alpha_deg": "deg", "time_s": "s", "x_m": "m", "deflection_m": "m",
         "velocity_m_s": "m/s", "slope_rad": "rad", "local_incidence_rad": "rad",
         "compare_time_s": "s", "phi_nose_rad": "rad", "phi_tail_rad": "rad",
         "delta_phi_rad": "rad", "lambda_div_N": "N", "margin_percent": "%",
         "reference_lambda_N": "N"}


def require_pyarrow() -> Any:
    """pyarrow's parquet module, or an InputError saying in one line what to install."""
    try:
        import pyarrow
        import pyarrow.parquet as parquet
    except ImportError:
        raise InputError(f"--format parquet needs pyarrow, an optional extra: {EXTRA_HINT} "
                         "(or export with --format csv)") from None
    del pyarrow
    return parquet


def _arrow_table(table: Table) -> Any:
    import pyarrow as pa

    types = {"text": pa.string(), "int": pa.int64(), "bool": pa.bool_(), "float": pa.float64()}
    fields, arrays = [], []
    for name, values in table.columns.items():
        kind = kind_of(name)
        data = values.tolist()
        arrays.append(pa.array(data, type=types[kind]))
        meta = {"unit": UNITS.get(name, "")} if UNITS.get(name) else None
        fields.append(pa.field(name, types[kind], metadata=meta))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def _csv_cell(value: Any, kind: str) -> str:
    if kind == "float":
        return repr(float(value))
    if kind == "bool":
        return "True" if bool(value) else "False"
    return str(value)


def _write_csv(table: Table, path: Path) -> None:
    names = list(table.columns)
    kinds = [kind_of(n) for n in names]
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(names)
        columns = [table.columns[n] for n in names]
        for row in zip(*columns, strict=True):
            writer.writerow([_csv_cell(v, k) for v, k in zip(row, kinds, strict=True)])


def manifest(tables: BagTables, fmt: str) -> dict[str, Any]:
    """What ``export.json`` holds."""
    return {
        "bag": tables.bag,
        "format": fmt,
        "tables": {t.name: {"file": f"{t.name}.{fmt}", "rows": t.rows,
                            "columns": {n: {"unit": UNITS.get(n, ""), "kind": kind_of(n)}
                                        for n in t.columns}}
                   for t in tables.tables()},
        "notes": list(tables.notes),
    }


def write_tables(tables: BagTables, out_dir: str | Path, fmt: str) -> list[Path]:
    """Write the tables and the manifest into ``out_dir`` (created if missing; its parent must
    exist) in ``fmt`` ("parquet" or "csv"); the paths written."""
    if fmt not in FORMATS:
        raise InputError(f"--format = {fmt!r}: must be one of {', '.join(FORMATS)}")
    parquet = require_pyarrow() if fmt == "parquet" else None
    folder = Path(out_dir)
    shown = printable(str(folder), 200)
    try:
        folder.mkdir(exist_ok=True)
    except OSError as err:
        raise InputError(f"{shown}: cannot create the folder ({err.strerror})") from None
    if not folder.is_dir():
        raise InputError(f"{shown}: is not a folder")
    text = json.dumps(manifest(tables, fmt), indent=2, allow_nan=False) + "\n"
    staged: list[tuple[Path, Path]] = []
    try:
        for table in tables.tables():
            handle, name = tempfile.mkstemp(prefix=f".{table.name}.", dir=folder)
            os.close(handle)
            temporary = Path(name)
            staged.append((temporary, folder / f"{table.name}.{fmt}"))
            if parquet is not None:
                parquet.write_table(_arrow_table(table), str(temporary))
            else:
                _write_csv(table, temporary)
        handle, name = tempfile.mkstemp(prefix=f".{MANIFEST}.", dir=folder)
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        staged.append((Path(name), folder / MANIFEST))
        for temporary, _ in staged:
            os.chmod(temporary, 0o644)
    except BaseException as err:
        for temporary, _ in staged:
            temporary.unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise InputError(f"{shown}: cannot write the tables ({err.strerror})") from None
        raise
    for temporary, target in staged:
        os.replace(temporary, target)
    return [target for _, target in staged]

