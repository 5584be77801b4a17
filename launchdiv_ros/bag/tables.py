"""A recorded bag as tidy tables: the response histories, the verdicts and the sweeps.

Read through :func:`launchdiv_ros.bag.history.read_bag`, so the trust rule applies (only what
the graph announced is read) and the message order does not matter. Three tables, each a
mapping of column name to a numpy array (strings as objects), SI units, the unit in the name:

- **samples**, one row per (run, time, station): ``run_id``, ``sweep_id``, ``lambda_N``,
  ``alpha_deg``, ``time_s`` (t = i·Δt, the step grid the monitor and ``launchdiv analyze``
  read, from the stamp), ``station`` (0 at the nose), ``x_m``, ``deflection_m``,
  ``velocity_m_s``, ``slope_rad`` (when derivable, below) and ``local_incidence_rad``;
- **verdicts**, one row per run the monitor judged: ``run_id``, ``sweep_id``, ``lambda_N``,
  ``alpha_deg``, ``compare_time_s``, ``phi_nose_rad``, ``phi_tail_rad``, ``delta_phi_rad``,
  ``state``, ``samples``, ``lost_samples``;
- **sweeps**, one row per sweep: ``sweep_id``, ``lambda_div_N``, ``margin_percent``,
  ``bracketed``, ``reference_lambda_N``, ``alpha_deg``, ``runs_done``, ``run_count``,
  ``complete``, ``state`` (λ_div and the margin NaN until bracketed).

**The slope.** The stream carries y, ẏ and α per station, not ψ. With the aerodynamic damping
α = α0 − ψ − ẏ/U∞, and the bag does not say whether the damping was on, so ψ is not read from
α. It is rebuilt from the recorded modal basis instead: the response's deflection is y = Φq
exactly (Φ the modes' deflections, N × K), so when the K retained modes' deflections are
independent (K ≤ N, well conditioned) q = Φ⁺y and ψ = Ψq, and the reconstruction must give y
back. When the bag lacks the basis, or Φ cannot be inverted, or y is not Φq, the column is
left out and :attr:`BagTables.notes` says why.

A sample off the step grid, outside its run's steps, repeated, or without one value per
station is not a row (noted); a run announced twice with other parameters is left out (noted).
"""

from __future__ import annotations

import contextlib
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.bag.history import UNREADABLE, RecordedBag, read_bag, why
from launchdiv_ros.bag.reader import BagReader
from launchdiv_ros.core.response import step_count
from launchdiv_ros.interfaces import messages, topics

FloatArray = NDArray[np.float64]

SAMPLE_COLUMNS = ("run_id", "sweep_id", "lambda_N", "alpha_deg", "time_s", "station", "x_m",
                  "deflection_m", "velocity_m_s", "slope_rad", "local_incidence_rad")
VERDICT_COLUMNS = ("run_id", "sweep_id", "lambda_N", "alpha_deg", "compare_time_s",
                   "phi_nose_rad", "phi_tail_rad", "delta_phi_rad", "state", "samples",
                   "lost_samples")
SWEEP_COLUMNS = ("sweep_id", "lambda_div_N", "margin_percent", "bracketed",
                 "reference_lambda_N", "alpha_deg", "runs_done", "run_count", "complete",
                 "state")
#: Each column's kind: "text", "int", "float" or "bool".
KINDS = {"run_id": "text", "sweep_id": "text", "state": "text", "station": "int",
         "samples": "int", "lost_samples": "int", "runs_done": "int", "run_count": "int",
         "bracketed": "bool", "complete": "bool"}
# A stamp is on the step grid when within this fraction of Δt of i·Δt (the monitor's rule).
GRID_TOLERANCE = 1e-3
# The modes' deflections must be this well conditioned for q = Φ⁺y, and Φq must give y back
# to this (relative to the run's largest |y|): the stepper computes y = Φq in floating point.
MAX_CONDITION = 1e8
RECONSTRUCTION_RTOL = 1e-8


def kind_of(column: str) -> str:
    return KINDS.get(column, "float")


@dataclass(frozen=True, eq=False)
class Table:
    """One table: ``columns`` name -> array, all of one length."""

    name: str
    columns: dict[str, np.ndarray]

    @property
    def rows(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


@dataclass(frozen=True, eq=False)
class BagTables:
    """The three tables of a bag, and the notes on what was not read and why."""

    bag: str
    samples: Table
    verdicts: Table
    sweeps: Table
    notes: tuple[str, ...] = field(default=())

    def tables(self) -> tuple[Table, Table, Table]:
        return self.samples, self.verdicts, self.sweeps


def _empty(names: tuple[str, ...]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name in names:
        kind = kind_of(name)
        out[name] = np.array([], dtype=object if kind == "text" else
                             {"int": np.int64, "bool": bool, "float": float}[kind])
    return out


def _latest(recorded: RecordedBag, topic: str, reader: Any, notes: list[str]) -> Any:
    msg = recorded.latest.get(topic)
    if msg is None:
        return None
    try:
        return reader(msg)
    except UNREADABLE as err:
        notes.append(f"{topic}: not read ({why(err)})")
        return None


def _stations(recorded: RecordedBag, count: int, notes: list[str]) -> FloatArray | None:
    """x_j (m) of ``count`` stations: from the structure, else the loads' or the modes' x."""
    structure = _latest(recorded, topics.STRUCTURE, messages.structure_from_message, notes)
    candidates = [] if structure is None else [np.asarray(structure.x, dtype=float)]
    loads = recorded.latest.get(topics.LOADS)
    if loads is not None:
        with contextlib.suppress(*UNREADABLE):
            candidates.append(messages.loads_from_message(loads, 1.0, 1.0).stations_x)
    modes = recorded.latest.get(topics.MODES)
    if modes is not None:
        with contextlib.suppress(*UNREADABLE):
            candidates.append(messages.modes_from_message(modes)[0])
    for x in candidates:
        if x.size == count:
            return np.asarray(x, dtype=float)
    notes.append(f"x_m: NaN, the bag holds no station positions for {count} stations "
                 f"({topics.STRUCTURE}, {topics.LOADS} or {topics.MODES})")
    return None


def _basis(recorded: RecordedBag, count: int) -> tuple[Any, str]:
    """The recorded modal basis when ψ can be rebuilt from y with it, else (None, why)."""
    frequencies = recorded.latest.get(topics.FREQUENCIES)
    modes = recorded.latest.get(topics.MODES)
    if frequencies is None or modes is None:
        return None, (f"the bag holds no modal basis ({topics.FREQUENCIES} and {topics.MODES})")
    try:
        basis = messages.basis_from_messages(frequencies, modes)
    except UNREADABLE as err:
        return None, f"the recorded modal basis does not read ({why(err)})"
    k, n = basis.deflection.shape
    if n != count:
        return None, f"the recorded modes have {n} stations, the samples {count}"
    if k > n:
        return None, (f"{k} modes on {n} stations: their deflections cannot be independent, so "
                      "q is not determined by y")
    condition = np.linalg.cond(basis.deflection.T)
    if not condition < MAX_CONDITION:
        return None, (f"the modes' deflections are not independent enough to rebuild q from y "
                      f"(condition number {condition:.3g})")
    return basis, ""


@dataclass
class _Run:
    info: messages.RunInfo
    times: FloatArray
    deflection: FloatArray
    velocity: FloatArray
    incidence: FloatArray


def _runs(recorded: RecordedBag, notes: list[str]) -> list[_Run]:
    runs = []
    for run_id in recorded.order:
        if run_id in recorded.conflicts:
            notes.append(f"run {run_id!r}: left out ({recorded.conflicts[run_id]})")
            continue
        info = recorded.infos[run_id]
        found = [s for s in recorded.samples.get(run_id, []) if s is not None]
        if not found:
            continue
        sizes = Counter(s.local_incidence.size for s in found)
        width = info.station_count or sizes.most_common(1)[0][0]
        last = step_count(info.time_step_s, info.end_time_s)
        by_index: dict[int, messages.StateSample] = {}
        skipped: Counter[str] = Counter()
        for sample in found:
            index = round(sample.t / info.time_step_s)
            if not (sample.local_incidence.size == width and sample.deflection.size == width
                    and sample.velocity.size == width):
                skipped["without one value per station"] += 1
            elif abs(sample.t - index * info.time_step_s) > GRID_TOLERANCE * info.time_step_s:
                skipped["off the step grid"] += 1
            elif not 0 <= index <= last:
                skipped["outside the run's steps"] += 1
            elif index in by_index:
                skipped["repeating a step"] += 1
            else:
                by_index[index] = sample  # the first recorded of a step is the one kept
        for reason, count in skipped.items():
            notes.append(f"run {run_id!r}: {count} samples {reason}, not exported")
        order = sorted(by_index)
        rows = [by_index[i] for i in order]
        runs.append(_Run(info, np.array(order, dtype=float) * info.time_step_s,
                         np.array([s.deflection for s in rows]),
                         np.array([s.velocity for s in rows]),
                         np.array([s.local_incidence for s in rows])))
    return runs


def _slopes(runs: list[_Run], basis: Any) -> tuple[list[FloatArray] | None, str]:
    phi = basis.deflection.T  # (N, K)
    pseudo = np.linalg.pinv(phi)
    out = []
    for run in runs:
        q = run.deflection @ pseudo.T  # (T, K)
        rebuilt = q @ phi.T
        scale = float(np.max(np.abs(run.deflection), initial=0.0))
        error = float(np.max(np.abs(rebuilt - run.deflection), initial=0.0))
        if error > RECONSTRUCTION_RTOL * max(scale, 1e-300) and error > 0.0:
            return None, (f"run {run.info.run_id!r}: its deflections are not a combination of "
                          f"the recorded modes (residual {error:.3g} m of {scale:.3g} m)")
        out.append(q @ basis.slope)  # (T, N)
    return out, ""


def _sample_table(runs: list[_Run], x: FloatArray | None, slopes: list[FloatArray] | None
                  ) -> Table:
    if not runs:
        names = tuple(c for c in SAMPLE_COLUMNS if slopes is not None or c != "slope_rad")
        return Table("samples", _empty(names))
    parts: dict[str, list[np.ndarray]] = {name: [] for name in SAMPLE_COLUMNS}
    for k, run in enumerate(runs):
        steps, width = run.incidence.shape
        size = steps * width
        info = run.info
        parts["run_id"].append(np.full(size, info.run_id, dtype=object))
        parts["sweep_id"].append(np.full(size, info.sweep_id, dtype=object))
        parts["lambda_N"].append(np.full(size, float(info.lambda_N)))
        parts["alpha_deg"].append(np.full(size, float(info.alpha_deg)))
        parts["time_s"].append(np.repeat(run.times, width))
        parts["station"].append(np.tile(np.arange(width, dtype=np.int64), steps))
        parts["x_m"].append(np.tile(x if x is not None and x.size == width
                                    else np.full(width, math.nan), steps))
        parts["deflection_m"].append(run.deflection.reshape(-1))
        parts["velocity_m_s"].append(run.velocity.reshape(-1))
        if slopes is not None:
            parts["slope_rad"].append(slopes[k].reshape(-1))
        parts["local_incidence_rad"].append(run.incidence.reshape(-1))
    columns = {name: np.concatenate(values) for name, values in parts.items() if values}
    return Table("samples", columns)


def _verdict_table(recorded: RecordedBag) -> Table:
    rows = [(sweep.sweep_id, v) for sweep in recorded.sweeps.values() for v in sweep.runs]
    if not rows:
        return Table("verdicts", _empty(VERDICT_COLUMNS))
    columns: dict[str, np.ndarray] = {}
    for name in VERDICT_COLUMNS:
        values = [sweep_id if name == "sweep_id" else getattr(v, name) for sweep_id, v in rows]
        columns[name] = _array(name, values)
    return Table("verdicts", columns)


def _sweep_table(recorded: RecordedBag) -> Table:
    sweeps = list(recorded.sweeps.values())
    if not sweeps:
        return Table("sweeps", _empty(SWEEP_COLUMNS))
    return Table("sweeps", {name: _array(name, [getattr(s, name) for s in sweeps])
                            for name in SWEEP_COLUMNS})


def _array(name: str, values: list[Any]) -> np.ndarray:
    kind = kind_of(name)
    if kind == "text":
        return np.array([str(v) for v in values], dtype=object)
    if kind == "int":
        return np.array([int(v) for v in values], dtype=np.int64)
    if kind == "bool":
        return np.array([bool(v) for v in values], dtype=bool)
    return np.array([float(v) for v in values], dtype=float)


def bag_tables(bag: str | Path | BagReader) -> BagTables:
    """The tables of a bag (a folder, an .mcap file or an open reader; see the module
    docstring). BagError when the bag cannot be read at all."""
    reader = bag if isinstance(bag, BagReader) else BagReader(str(bag))
    recorded = read_bag(reader)
    notes: list[str] = list(reader.notes)
    if not reader.complete and not reader.notes:
        notes.append("the bag was not closed cleanly: read up to its last flush")
    notes.extend(recorded.notes)
    runs = _runs(recorded, notes)
    width = Counter(run.incidence.shape[1] for run in runs).most_common(1)[0][0] if runs else 0
    x = _stations(recorded, width, notes) if runs else None
    slopes = None
    if runs:
        basis, reason = _basis(recorded, width)
        if basis is not None:
            slopes, reason = _slopes(runs, basis)
        if slopes is None:
            notes.append(f"slope_rad: left out, {reason} (ψ cannot be read from α alone: with "
                         "the aerodynamic damping α = α0 − ψ − ẏ/U∞)")
    return BagTables(str(bag if not isinstance(bag, BagReader) else reader.path),
                     _sample_table(runs, x, slopes), _verdict_table(recorded),
                     _sweep_table(recorded), tuple(notes))
