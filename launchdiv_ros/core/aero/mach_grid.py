"""Station loads along a flight: solved once per node of a Mach grid, interpolated between.

A panel solve costs about 0.4 s on the sample at the default mesh, and a flight passes through
every Mach number of its range; the load slopes C_Nα,j(M) and C_mα,j(M) are smooth inside a
method's range (Göthert's rule stretches the same body continuously), so they are solved on a
grid and interpolated.

- **The grid** of each aerodynamic method of :mod:`.methods`: its lowest Mach number, then steps
  of ``mach_step`` (0.1 by default), and its highest; a node is solved the first time a Mach
  number near it is asked for, and never again (``solve_counts``).
- **The interpolation**: cubic Lagrange through the four nodes around M (three or two near the
  ends of a short range), inside one method's range only: nodes of two methods are never mixed,
  and a Mach number exactly at a node gets that node's solve itself. `bench/bench_envelope.py`
  measures its error against direct solves.
- **A Mach number no method covers** (the transonic band, or beyond every registered method) has
  no loads: :meth:`MachLoadsTable.loads_at` raises UnsupportedError naming the band, and
  :meth:`MachLoadsTable.method_at` returns None. Nothing is extrapolated across a band.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from launchdiv_ros.core import limits
from launchdiv_ros.core.aero import methods
from launchdiv_ros.core.aero.methods import AeroMethod
from launchdiv_ros.core.errors import UnsupportedError
from launchdiv_ros.core.loads import StationLoads

if TYPE_CHECKING:
    from launchdiv_ros.core.vehicle import Vehicle

#: The default spacing of the Mach grid.
DEFAULT_MACH_STEP = 0.1
# Nodes and Mach numbers are compared after rounding to this many decimals: a grid built by
# repeated addition (0.1 + 0.1 + 0.1) must find the node 0.3.
_DECIMALS = 12


def _key(mach: float) -> float:
    return round(float(mach), _DECIMALS)


def method_nodes(method: AeroMethod, step: float) -> list[float]:
    """The grid of ``method``: mach_low, mach_low + step, …, and mach_high (a shorter last
    interval when the range is not a whole number of steps)."""
    count = max(math.floor((method.mach_high - method.mach_low) / step + 1e-9), 0)
    nodes = [_key(method.mach_low + k * step) for k in range(count + 1)]
    if nodes[-1] < _key(method.mach_high):
        nodes.append(_key(method.mach_high))
    return nodes


def lagrange_weights(nodes: list[float], x: float) -> list[float]:
    """The Lagrange basis polynomials of ``nodes`` evaluated at ``x``."""
    weights = []
    for i, xi in enumerate(nodes):
        w = 1.0
        for j, xj in enumerate(nodes):
            if j != i:
                w *= (x - xj) / (xi - xj)
        weights.append(w)
    return weights


class MachLoadsTable:
    """The station loads of one vehicle at any covered Mach number, from solves on a grid.

    ``resolution`` is the mesh preset, ``mach_step`` the grid spacing (limits.MACH_GRID_STEP).
    ``solve_counts`` maps each node Mach number to the panel solves made there (1 each: a node
    is never solved twice); ``lookups`` counts the calls of :meth:`loads_at`.

    ``nodes`` seeds the table with node solutions made elsewhere (a Monte Carlo study solves
    them once for every sample of a vehicle whose outline no sample changes; they are not
    counted in ``solve_counts``); they must be this table's nodes for this ``mach_step`` and
    the same outline. ``transform`` is applied to every result of :meth:`loads_at` (a sample's
    perturbation of the loads, applied after the interpolation, as at a single flight point).
    """

    def __init__(self, vehicle: Vehicle, resolution: str = "default",
                 mach_step: float = DEFAULT_MACH_STEP,
                 solver: Callable[..., StationLoads] | None = None, *,
                 nodes: Mapping[float, StationLoads] | None = None,
                 transform: Callable[[StationLoads], StationLoads] | None = None) -> None:
        self.vehicle = vehicle
        self.resolution = resolution
        self.mach_step = limits.MACH_GRID_STEP.check("mach_step", mach_step)
        self._solver = solver
        self._solved: dict[float, StationLoads] = {_key(m): loads
                                                   for m, loads in (nodes or {}).items()}
        self._transform = transform
        self.solve_counts: dict[float, int] = {}
        self.lookups = 0

    @property
    def solved(self) -> dict[float, StationLoads]:
        """Every node solution the table holds (seeded or solved here), by node Mach number."""
        return dict(self._solved)

    @staticmethod
    def method_at(mach: float) -> AeroMethod | None:
        """The registered method that covers ``mach``, or None (a band no method covers)."""
        try:
            return methods.method_for_mach(float(mach))
        except UnsupportedError:
            return None

    def stencil(self, mach: float) -> tuple[AeroMethod, list[float]]:
        """The method covering ``mach`` and the grid nodes its loads are interpolated from (one
        node when ``mach`` is a node). UnsupportedError when no method covers it."""
        method = methods.method_for_mach(float(mach))
        nodes = method_nodes(method, self.mach_step)
        m = _key(mach)
        if m in nodes:
            return method, [m]
        if len(nodes) <= 4:
            return method, nodes
        i = int(np.searchsorted(nodes, m, side="right")) - 1
        low = min(max(i - 1, 0), len(nodes) - 4)
        return method, nodes[low:low + 4]

    def _node(self, method: AeroMethod, mach: float,
              progress: Callable[[int, int], None] | None = None) -> StationLoads:
        if mach not in self._solved:
            if self._solver is not None:
                loads = self._solver(self.vehicle, mach=mach, resolution=self.resolution,
                                     progress=progress)
            else:
                loads = method.station_loads(self.vehicle, mach, self.resolution, progress)
            self._solved[mach] = loads
            self.solve_counts[mach] = self.solve_counts.get(mach, 0) + 1
        return self._solved[mach]

    def prefetch(self, machs: Iterable[float],
                 progress: Callable[[int, int], None] | None = None) -> list[float]:
        """Solve every node the covered Mach numbers among ``machs`` need (uncovered ones are
        skipped); ``progress(done, total)`` counts node solves. Returns the nodes solved now."""
        wanted: list[tuple[AeroMethod, float]] = []
        for mach in machs:
            if self.method_at(mach) is None:
                continue
            method, nodes = self.stencil(mach)
            wanted += [(method, node) for node in nodes
                       if node not in self._solved and (method, node) not in wanted]
        for done, (method, node) in enumerate(wanted, start=1):
            self._node(method, node)
            if progress is not None:
                progress(done, len(wanted))
        return [node for _, node in wanted]

    def loads_at(self, mach: float) -> StationLoads:
        """The station loads at ``mach``: the node's own solve when ``mach`` is a node, else the
        cubic Lagrange interpolation of C_Nα,j and C_mα,j through the stencil's nodes (solved
        on first use), then the table's ``transform``. UnsupportedError when no method covers
        ``mach``."""
        self.lookups += 1
        loads = self._interpolated(mach)
        return loads if self._transform is None else self._transform(loads)

    def _interpolated(self, mach: float) -> StationLoads:
        method, nodes = self.stencil(mach)
        solved = [self._node(method, node) for node in nodes]
        if len(nodes) == 1:
            return solved[0]
        weights = lagrange_weights(nodes, float(mach))
        first = solved[0]
        return StationLoads(
            stations_x=first.stations_x,
            cn_alpha=sum(w * s.cn_alpha for w, s in zip(weights, solved, strict=True)),
            cm_alpha=sum(w * s.cm_alpha for w, s in zip(weights, solved, strict=True)),
            reference_area=first.reference_area, reference_length=first.reference_length,
            mach=float(mach), segment_edges=first.segment_edges)

    @property
    def aero_solves(self) -> int:
        """Panel solves made so far (one per node)."""
        return sum(self.solve_counts.values())
