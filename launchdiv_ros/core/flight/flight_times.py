"""Which flight times an envelope is evaluated at.

Two kinds of time:

- **characteristic times**, always included: the first sample with q at least
  ``START_FRACTION`` (0.1 %) of the flight's maximum, the sample of maximum dynamic pressure,
  burn-out (the first sample where the propellant fraction reaches 0), the sample of maximum
  Mach number, every crossing of the edge of an aerodynamic method's Mach range (the last
  covered point before a band no method covers, and the first after it), and the last sample;
- **fill times**, the rest of the requested count, spread evenly in a measure of how much the
  flight changes: s(t) = ∫ (|dq/dt|/q_max + |dM/dt|/M_max + |df/dt| + 1/T) dt. Each of the
  four terms adds about one to two units over a flight (q and M rise and fall, f falls once, the
  last spreads a share of the points uniformly in time), so the points crowd into the boost,
  where q, M and the mass change fastest, and thin out in the coast.

Nothing before that first time is evaluated: on the rail and just after, λ is so small that
the margin λ_div/λ − 1 is thousands of times the flight's smallest (λ_div varies by tens of per
cent along a flight, λ by orders of magnitude), and at q = 0 there is no margin to speak of.
Times in s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.flight.trajectory import Trajectory

FloatArray = NDArray[np.float64]

#: Two times closer than this fraction of the flight are one point.
MERGE_FRACTION = 1e-6
#: The evaluated span starts at the first sample whose q is this fraction of the maximum q.
START_FRACTION = 1e-3


@dataclass(frozen=True)
class FlightTime:
    """A flight time to evaluate (s) and why it was chosen ("" for a fill time)."""

    time_s: float
    reason: str = ""


def edge_crossings(time: FloatArray, mach: FloatArray, edge: float) -> list[float]:
    """Times (s) where the Mach column, linear between rows, meets ``edge`` while crossing it
    or touching it at a row."""
    found: list[float] = []
    above = mach - edge
    for i in range(time.size - 1):
        a, b = float(above[i]), float(above[i + 1])
        if a == 0.0:
            found.append(float(time[i]))
        elif a * b < 0.0:
            found.append(float(time[i] + (-a) / (b - a) * (time[i + 1] - time[i])))
    if float(above[-1]) == 0.0:
        found.append(float(time[-1]))
    return found


def characteristic_times(trajectory: Trajectory, fractions: FloatArray,
                         mach_edges: Sequence[float]) -> list[FlightTime]:
    """The times an envelope always evaluates (see the module docstring), q > 0 at each and none
    before the first sample with q ≥ START_FRACTION × the maximum."""
    t, q, mach = trajectory.time, trajectory.dynamic_pressure, trajectory.mach
    if not float(np.max(q)) > 0.0:
        raise InputError(f"{trajectory.source or 'trajectory'}: the dynamic pressure is 0 in "
                         "every row (λ = 0 throughout: nothing to assess)")
    flying = np.flatnonzero(q >= START_FRACTION * float(np.max(q)))
    start = float(t[flying[0]])
    chosen = [FlightTime(start, f"first q ≥ {100 * START_FRACTION:g} % of the maximum"),
              FlightTime(float(t[int(np.argmax(q))]), "maximum q"),
              FlightTime(float(t[int(np.argmax(mach))]), "maximum Mach")]
    burnt = np.flatnonzero(fractions <= 0.0)
    if burnt.size and fractions[0] > 0.0:
        chosen.append(FlightTime(float(t[burnt[0]]), "burn-out"))
    for edge in sorted(set(mach_edges)):
        chosen += [FlightTime(time, f"M = {edge:g}, edge of an aerodynamic method's range")
                   for time in edge_crossings(t, mach, edge)]
    chosen.append(FlightTime(float(t[-1]), "last sample"))
    return [c for c in chosen if c.time_s >= start and float(np.interp(c.time_s, t, q)) > 0.0]


def change_measure(trajectory: Trajectory, fractions: FloatArray) -> FloatArray:
    """s(t) at every row (see the module docstring): 0 at the first row, increasing."""
    t, q, mach = trajectory.time, trajectory.dynamic_pressure, trajectory.mach
    span = float(t[-1] - t[0])
    q_max = max(float(np.max(q)), 1e-300)
    m_max = max(float(np.max(mach)), 1e-300)
    steps = (np.abs(np.diff(q)) / q_max + np.abs(np.diff(mach)) / m_max
             + np.abs(np.diff(fractions)) + np.diff(t) / span)
    return np.concatenate([[0.0], np.cumsum(steps)])


def flight_times(trajectory: Trajectory, fractions: FloatArray, count: int,
                 mach_edges: Sequence[float] = ()) -> tuple[FlightTime, ...]:
    """About ``count`` flight times (s, increasing): every characteristic time, then fill times
    evenly in the change measure between the first and the last characteristic time. ``fractions``
    is the propellant fraction at every row of the trajectory; ``mach_edges`` the ends of the
    aerodynamic methods' Mach ranges. The characteristic times are kept even past ``count``."""
    if count < 2:
        raise InputError(f"points = {count}: must be ≥ 2")
    must = characteristic_times(trajectory, np.asarray(fractions, dtype=float), mach_edges)
    t = trajectory.time
    gap = MERGE_FRACTION * float(t[-1] - t[0])
    start = min(m.time_s for m in must)
    end = max(m.time_s for m in must)
    measure = change_measure(trajectory, np.asarray(fractions, dtype=float))
    fill = max(count - len({round(m.time_s / gap) for m in must}), 0)
    s0, s1 = np.interp([start, end], t, measure)
    targets = np.linspace(s0, s1, fill + 2)[1:-1] if fill else np.zeros(0)
    fills = [FlightTime(float(time)) for time in np.interp(targets, measure, t)]
    merged: list[FlightTime] = []
    for item in sorted(must, key=lambda m: m.time_s):  # characteristic times keep their own
        if merged and item.time_s - merged[-1].time_s <= gap:
            last = merged[-1]
            if item.reason not in last.reason:
                merged[-1] = FlightTime(last.time_s, f"{last.reason}; {item.reason}")
            continue
        merged.append(item)
    kept = np.array([m.time_s for m in merged])
    for item in fills:
        if np.min(np.abs(kept - item.time_s)) > gap:
            merged.append(item)
            kept = np.append(kept, item.time_s)
    return tuple(sorted(merged, key=lambda m: m.time_s))
