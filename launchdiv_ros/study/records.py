"""The files of a Monte Carlo study, and the replay of one sample from them.

A study's folder (``launchdiv montecarlo --out DIR``) holds:

- ``samples.parquet``: one row per sample, in index order: ``sample``, ``status`` (ok or
  failed), ``error``, one float column per input (named as the summary's ``inputs``: the factor
  of a scale, the offset of a shift), then the outputs (core.montecarlo.OUTPUTS; NaN where none
  was found). Read it with ``pandas.read_parquet(DIR / "samples.parquet")``. The schema's
  ``launchdiv`` metadata (JSON) names the inputs, the outputs, the seed and the version.
- ``summary.json``: the study's summary document (``launchdiv montecarlo --json`` prints the
  same), with the seed, the options and the SHA-256 of the vehicle file in ``settings``;
- ``vehicle.yaml``: the vehicle file as it was read, byte for byte, so the folder is enough to
  recompute any sample (:func:`replay_sample`);
- ``trajectory.csv``: for a study along a flight, the trajectory file as it was read, byte for
  byte (its SHA-256 in the summary's ``settings.envelope``).

Every file is written to a temporary name beside it and renamed into place once all of them
are ready: a refused or failed write leaves no half-written study.

Parquet through pyarrow: a columnar file (a column of 10⁶ margins is read without the rest), typed
(float64 inputs stay float64, bit for bit, which CSV would not promise), compressed, and read by
pandas, polars, DuckDB and Spark alike.
"""

from __future__ import annotations

import json
import math
import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from launchdiv_ros import __version__
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.montecarlo import OUTPUTS, SampleResult, StudyPlan

SAMPLES_FILE = "samples.parquet"
SUMMARY_FILE = "summary.json"
VEHICLE_FILE = "vehicle.yaml"
TRAJECTORY_FILE = "trajectory.csv"
_STRINGS = frozenset({"status", "error", "boundary_kind"})


def sample_table(plan: StudyPlan, results: Sequence[SampleResult]) -> Any:
    """The sample table (a pyarrow Table) of ``results``, in index order."""
    import pyarrow as pa

    ordered = sorted(results, key=lambda r: r.index)
    names = plan.model.names
    columns: dict[str, Any] = {
        "sample": pa.array([r.index for r in ordered], pa.int64()),
        "status": pa.array([r.status for r in ordered], pa.string()),
        "error": pa.array([r.error for r in ordered], pa.string()),
    }
    for j, name in enumerate(names):
        columns[name] = pa.array([r.inputs[j] for r in ordered], pa.float64())
    for name in OUTPUTS:
        kind = pa.string() if name in _STRINGS else pa.float64()
        columns[name] = pa.array([getattr(r, name) for r in ordered], kind)
    meta = {"inputs": list(names), "outputs": list(OUTPUTS), "seed": plan.seed,
            "samples": len(ordered), "launchdiv_ros": __version__}
    return pa.table(columns).replace_schema_metadata({"launchdiv": json.dumps(meta)})


def _parquet_bytes(table: Any) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return bytes(sink.getvalue())


def write_study(folder: Path, *, table: Any, summary_text: str, vehicle_bytes: bytes,
                trajectory_bytes: bytes | None = None,
                extra: dict[str, bytes] | None = None) -> list[Path]:
    """Write the study's files into ``folder`` (created if missing; its parent must exist):
    each to a temporary name first, then all renamed into place. ``trajectory_bytes``: the
    trajectory file of a study along a flight. ``extra`` maps more file names to their bytes
    (a figure). Returns the paths written."""
    contents = {SAMPLES_FILE: _parquet_bytes(table), SUMMARY_FILE: summary_text.encode(),
                VEHICLE_FILE: vehicle_bytes,
                **({} if trajectory_bytes is None else {TRAJECTORY_FILE: trajectory_bytes}),
                **(extra or {})}
    try:
        folder.mkdir(exist_ok=True)
    except OSError as err:
        raise InputError(f"--out {printable(str(folder), 200)}: cannot create the folder "
                         f"({err.strerror or type(err).__name__})") from None
    temporary = []
    try:
        for name, data in contents.items():
            path = folder / f".{name}.{os.getpid()}.tmp"
            path.write_bytes(data)
            temporary.append((path, folder / name))
        for path, final in temporary:
            os.replace(path, final)
    except OSError as err:
        for path, _ in temporary:
            path.unlink(missing_ok=True)
        raise InputError(f"--out {printable(str(folder), 200)}: cannot write the study "
                         f"({err.strerror or type(err).__name__})") from None
    return [final for _, final in temporary]


def read_table(folder: Path) -> Any:
    """The sample table of a study folder (a pyarrow Table); InputError when it is missing or
    not a launchdiv sample table."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(folder) / SAMPLES_FILE
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as err:
        raise InputError(f"{printable(str(path), 200)}: cannot read the sample table "
                         f"({printable(str(err), 200)})") from None
    if b"launchdiv" not in (table.schema.metadata or {}):
        raise InputError(f"{printable(str(path), 200)}: not a launchdiv sample table")
    return table


def read_summary(folder: Path) -> dict[str, Any]:
    """The summary document of a study folder; InputError when missing or unreadable."""
    path = Path(folder) / SUMMARY_FILE
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise InputError(f"{printable(str(path), 200)}: cannot read the study summary "
                         f"({printable(str(err), 200)})") from None
    if not isinstance(document, dict) or "seed" not in document or "settings" not in document:
        raise InputError(f"{printable(str(path), 200)}: not a launchdiv study summary")
    return document


@dataclass(frozen=True)
class Replay:
    """Sample ``index`` recomputed from a study folder: the ``recorded`` row (column → value),
    the ``recomputed`` result and the columns whose values differ (floats by their bits)."""

    index: int
    recorded: dict[str, Any]
    recomputed: SampleResult
    differences: tuple[str, ...]

    @property
    def identical(self) -> bool:
        return not self.differences


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


def result_columns(plan: StudyPlan, result: SampleResult) -> dict[str, Any]:
    """A result as the sample table's row holds it (column → value)."""
    row = result.row()
    inputs = dict(zip(plan.model.names, result.inputs, strict=True))
    return {"sample": row["sample"], "status": row["status"], "error": row["error"], **inputs,
            **{name: row[name] for name in OUTPUTS}}


def replay_plan(folder: Path) -> StudyPlan:
    """The study's plan rebuilt from its folder: ``vehicle.yaml`` (checked against the SHA-256
    the summary recorded) and the summary's seed and options."""
    import hashlib

    from launchdiv_ros.core.io import load_vehicle
    from launchdiv_ros.core.montecarlo import make_plan

    folder = Path(folder)
    summary = read_summary(folder)
    settings = summary["settings"]
    vehicle_path = folder / VEHICLE_FILE
    try:
        digest = hashlib.sha256(vehicle_path.read_bytes()).hexdigest()
    except OSError as err:
        raise InputError(f"{printable(str(vehicle_path), 200)}: cannot read the study's vehicle "
                         f"file ({err.strerror or type(err).__name__})") from None
    if settings.get("source_sha256") not in (None, digest):
        raise InputError(f"{printable(str(vehicle_path), 200)}: is not the vehicle file the "
                         "study read (its SHA-256 differs from summary.json's)")
    vehicle = load_vehicle(str(vehicle_path))
    flight = settings.get("envelope")
    if not flight:
        return make_plan(vehicle, int(summary["seed"]), resolution=settings["resolution"],
                         method=settings["method"], aero_damping=bool(settings["aero_damping"]))
    from launchdiv_ros.core.flight.trajectory import read_trajectory_bytes

    trajectory, data = read_trajectory_bytes(folder / TRAJECTORY_FILE)
    digest = hashlib.sha256(data).hexdigest()
    if flight.get("trajectory_sha256") not in (None, digest):
        raise InputError(f"{printable(str(folder / TRAJECTORY_FILE), 200)}: is not the "
                         "trajectory the study read (its SHA-256 differs from summary.json's)")
    plan = make_plan(vehicle, int(summary["seed"]), resolution=settings["resolution"],
                     method=settings["method"], aero_damping=bool(settings["aero_damping"]),
                     trajectory=trajectory, points=int(flight["points_requested"]),
                     refine=int(flight["refine_evaluations"]),
                     mach_step=float(flight["mach_step"]), trajectory_sha256=digest)
    assert plan.envelope is not None
    if list(plan.envelope.times) != list(flight["times_s"]):
        raise InputError(f"{printable(str(folder / SUMMARY_FILE), 200)}: the flight times of "
                         "the study differ from those its trajectory gives now")
    return plan


def replay_sample(folder: Path, index: int) -> Replay:
    """Recompute sample ``index`` of the study in ``folder`` and compare it with its row of the
    sample table, column by column, floats bit for bit."""
    from launchdiv_ros.core.montecarlo import analyse_sample

    folder = Path(folder)
    table = read_table(folder)
    if isinstance(index, bool) or not isinstance(index, int) or \
            not 0 <= index < table.num_rows:
        raise InputError(f"--replay-sample = {index!r}: must be a sample index in "
                         f"[0, {table.num_rows - 1}]")
    plan = replay_plan(folder)
    recorded = {name: table.column(name)[index].as_py() for name in table.column_names}
    recomputed = analyse_sample(plan, index)
    now = result_columns(plan, recomputed)
    differences = tuple(name for name in sorted(set(recorded) | set(now))
                        if name not in recorded or name not in now
                        or not _same(_nan_none(recorded[name]), _nan_none(now[name])))
    return Replay(index, recorded, recomputed, differences)


def _nan_none(value: Any) -> Any:
    """NaN as the table reads it back: pyarrow gives a stored NaN back as a float NaN."""
    return value if not (isinstance(value, float) and math.isnan(value)) else math.nan
