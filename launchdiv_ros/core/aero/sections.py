"""Sectional load slopes for the structure from the panel solution (docs/conventions.md §3).

The panel solution is linear in incidence: the per-panel slopes ∂Cp/∂α at α = 0 (Eq. 2,
isentropic, exact derivative) are integrated over each structural segment [ξ_j, ξ_{j+1}]
(ξ: midpoints between stations, ξ_0 = 0, ξ_N = vehicle length) exactly: a panel an edge cuts is
split along it (:mod:`.segments`), and the vehicle meshes put a ring of panel edges on every ξ,
so only swept fin panels are ever split. The segments sum to the vehicle totals.

Units: x in m from the nose tip, z up; C_Nα,j per rad on λ = q∞·A_ref; C_mα,j per rad on
λ·d_ref about x_j, nose-up positive.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.aero.mesh import PanelMesh, Resolution, mesh_vehicle
from launchdiv_ros.core.aero.segments import segment_edges, segment_transfer
from launchdiv_ros.core.aero.solver import FlowSolution, solve_flow
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import StationLoads

if TYPE_CHECKING:
    from launchdiv_ros.core.tmm import StructureLike
    from launchdiv_ros.core.vehicle import Geometry, Vehicle

FloatArray = NDArray[np.float64]

_MESH_CACHE: OrderedDict[tuple[str, str, str, tuple[float, ...]], PanelMesh] = OrderedDict()
_MESH_CACHE_SIZE = 8


def _geometry_key(geometry: Geometry) -> str:
    profile = (None if geometry.profile_x is None
               else (tuple(np.asarray(geometry.profile_x).tolist()),
                     tuple(np.asarray(geometry.profile_radius).tolist())))
    return repr((geometry.nose, geometry.sections, profile, geometry.base, geometry.fins))


def structure_cuts(structure: StructureLike, length: float) -> tuple[float, ...]:
    """The interior structural segment edges ξ_1 … ξ_{N−1} (m): where the loads' meshes put a
    ring, so that no body panel straddles a segment edge."""
    return tuple(float(v) for v in segment_edges(np.asarray(structure.x, dtype=float),
                                                 length)[1:-1])


def vehicle_mesh(geometry: Geometry, resolution: str | Resolution = "default", *,
                 fin_section: str = "naca00xx", cuts: Sequence[float] = ()) -> PanelMesh:
    """The panel mesh of a vehicle geometry at a preset resolution (or an explicit
    :class:`Resolution`), with a ring at every axial position of ``cuts`` (m), cached by value
    (``fin_section``: see mesh.FIN_SECTIONS)."""
    wanted = tuple(float(c) for c in cuts)
    key = (_geometry_key(geometry), repr(resolution), fin_section, wanted)
    mesh = _MESH_CACHE.get(key)
    if mesh is None:
        counts = resolution if isinstance(resolution, Resolution) else \
            Resolution.preset(resolution)
        mesh = mesh_vehicle(geometry, counts, fin_section=fin_section, cuts=wanted)
        _MESH_CACHE[key] = mesh
        while len(_MESH_CACHE) > _MESH_CACHE_SIZE:
            _MESH_CACHE.popitem(last=False)
    else:
        _MESH_CACHE.move_to_end(key)
    return mesh


def loads_mesh(vehicle: Vehicle, resolution: str | Resolution = "default", *,
               fin_section: str = "naca00xx") -> PanelMesh:
    """The mesh the station loads of ``vehicle`` are solved on: its geometry at ``resolution``
    with a ring on every segment edge of its structure (cached)."""
    return vehicle_mesh(vehicle.geometry, resolution, fin_section=fin_section,
                        cuts=structure_cuts(vehicle.structure, vehicle.geometry.length))


@dataclass(frozen=True, eq=False)
class SectionalSlopes:
    """Per-segment slopes and the panel solution they come from (see module docstring)."""

    loads: StationLoads
    flow: FlowSolution
    segment_of_panel: NDArray[np.int64]


def sectional_slopes(mesh: PanelMesh, stations_x: FloatArray, length: float, mach: float,
                     reference_area: float, reference_length: float,
                     *, pressure_rule: str = "isentropic",
                     progress: Callable[[int, int], None] | None = None) -> SectionalSlopes:
    """C_Nα,j and C_mα,j of every structural segment (module docstring for units and signs).

    ``pressure_rule``: ``isentropic`` (paper Eq. 2, the default) or ``linear`` (−2u/U).
    """
    if pressure_rule not in ("isentropic", "linear"):
        raise InputError(f"pressure_rule = {pressure_rule!r}: must be isentropic or linear")
    flow = solve_flow(mesh, mach, 0.0, progress=progress)
    dcp = flow.dcp_dalpha if pressure_rule == "isentropic" else flow.dcp_dalpha_linear
    loads, segment = integrate_slopes(mesh, dcp, stations_x, length, mach, reference_area,
                                      reference_length)
    return SectionalSlopes(loads, flow, segment)


def integrate_slopes(mesh: PanelMesh, dcp: FloatArray, stations_x: FloatArray, length: float,
                     mach: float, reference_area: float, reference_length: float
                     ) -> tuple[StationLoads, NDArray[np.int64]]:
    """Station loads from per-panel ∂Cp/∂α (per rad, P values) and the segment holding each
    panel's centroid.

    Each segment gets exactly the load of the panel area inside it (:mod:`.segments`), so the
    segments sum to the totals; any aerodynamic method hands its slopes over through here
    (module docstring for the units).
    """
    x = np.asarray(stations_x, dtype=float)
    transfer = segment_transfer(mesh, x, length)
    loads = StationLoads(
        stations_x=x,
        cn_alpha=transfer.normal_force(dcp) / reference_area,
        cm_alpha=transfer.pitching_moment(dcp) / (reference_area * reference_length),
        reference_area=reference_area,
        reference_length=reference_length,
        mach=float(mach),
        segment_edges=transfer.edges,
    )
    return loads, transfer.segment_of_panel


def station_loads(vehicle: Vehicle, mach: float | None = None, resolution: str = "default",
                  progress: Callable[[int, int], None] | None = None) -> StationLoads:
    """Per-station aerodynamic load slopes of ``vehicle`` from the panel method.

    Returns C_Nα,j (per rad, on λ = q∞·A_ref; normal force +z, up) and C_mα,j (per rad, on
    λ·d_ref, about x_j, nose-up +) over the segments between station midpoints (docs/conventions.md
    §3).

    ``mach``: free-stream Mach number (default ``vehicle.flight.mach``; M ≥ 1 raises
    UnsupportedError); ``resolution``: ``coarse`` | ``default`` | ``fine``. Cached: repeated
    calls with the same geometry, resolution and Mach do not solve again. ``progress(done,
    total)``: influence-matrix rows assembled during a solve.
    """
    mesh = loads_mesh(vehicle, resolution)
    m = float(vehicle.flight.mach if mach is None else mach)
    slopes = sectional_slopes(mesh, vehicle.structure.x, vehicle.geometry.length, m,
                              float(vehicle.reference.area), float(vehicle.reference.diameter),
                              progress=progress)
    return slopes.loads


def surface_flow(vehicle: Vehicle, mach: float, resolution: str = "default",
                 alpha_rad: float = 0.0) -> FlowSolution:
    """The panel solution of ``vehicle`` at ``mach`` (M < 1) and incidence ``alpha_rad`` on its
    cached mesh (``flow.mesh``; ``flow.cp`` per panel, Eq. 2): the loads' mesh."""
    return solve_flow(loads_mesh(vehicle, resolution), float(mach), float(alpha_rad))
