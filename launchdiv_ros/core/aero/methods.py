"""The aerodynamic methods that give station loads, each with the Mach range it is valid for.

Every method is called the same way, ``station_loads(vehicle, mach, resolution, progress)``
returning :class:`~launchdiv_ros.core.loads.StationLoads`, and ``surface(vehicle, mach,
resolution, alpha_rad)`` returning the panel solution (a FlowSolution: the method's mesh of the
vehicle and Cp per panel at that incidence, for the Cp-coloured views), and declares its own
Mach range here. A method that can solve the deformed shape's normal wash cheaply (more
right-hand sides for its factorisation) also gives ``modal_matrices(vehicle, basis, mach,
resolution)``, the panel coupling's generalised aerodynamic matrices
(:mod:`launchdiv_ros.core.aero.coupling`); the others refuse ``aero_coupling: panel``.
Nothing else in the package states a Mach limit: the CLI, the nodes' parameter descriptors and
``launchdiv validate`` ask :func:`method_for_mach` / :func:`check_mach`.

Mach ranges are closed intervals. Between methods there may be a band no method covers (linear
theory fails in transonic flow); a Mach number there is refused with the band and the nearest
valid Mach numbers named.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from launchdiv_ros.core.errors import UnsupportedError
from launchdiv_ros.core.limits import MACH

if TYPE_CHECKING:
    from launchdiv_ros.core.aero.mesh import PanelMesh
    from launchdiv_ros.core.aero.solver import FlowSolution
    from launchdiv_ros.core.loads import ModalAeroMatrices, StationLoads
    from launchdiv_ros.core.modal import ModeShapesLike
    from launchdiv_ros.core.vehicle import Vehicle

StationLoadsFunction = Callable[..., "StationLoads"]
SurfaceFunction = Callable[..., "FlowSolution"]
MeshFunction = Callable[..., "PanelMesh"]
ModalFunction = Callable[..., "ModalAeroMatrices"]


@dataclass(frozen=True)
class AeroMethod:
    """One way to compute station loads and the surface flow: its name, valid Mach range and
    the two functions."""

    name: str
    mach_low: float
    mach_high: float
    description: str
    function: Callable[[], StationLoadsFunction]  # imported on first use
    surface_function: Callable[[], SurfaceFunction]  # imported on first use
    mesh_function: Callable[[], MeshFunction]  # imported on first use
    # imported on first use; None: the method cannot couple the deformed shape (see below)
    modal_function: Callable[[], ModalFunction] | None = None
    # why not, when modal_function is None (the rule a refusal names)
    modal_refusal: str = ""

    def covers(self, mach: float) -> bool:
        return self.mach_low <= mach <= self.mach_high

    def _check(self, mach: float) -> None:
        if not self.covers(mach):
            raise UnsupportedError(f"mach = {mach:g}: the {self.name} method is valid for "
                                   f"{self.mach_low:g} ≤ M ≤ {self.mach_high:g}")

    def station_loads(self, vehicle: Vehicle, mach: float, resolution: str = "default",
                      progress: Callable[[int, int], None] | None = None) -> StationLoads:
        """The method's station loads of ``vehicle`` at ``mach`` (checked against its range)."""
        self._check(mach)
        return self.function()(vehicle, mach=mach, resolution=resolution, progress=progress)

    def surface(self, vehicle: Vehicle, mach: float, resolution: str = "default",
                alpha_rad: float = 0.0) -> FlowSolution:
        """The method's panel solution of ``vehicle`` at ``mach`` and incidence ``alpha_rad``
        (rad) on its own mesh of the vehicle (``flow.mesh``; ``flow.cp`` per panel)."""
        self._check(mach)
        return self.surface_function()(vehicle, mach=mach, resolution=resolution,
                                       alpha_rad=alpha_rad)

    def panel_coupling_refusal(self, mach: float) -> str | None:
        """Why the panel coupling is not available at ``mach`` from this method (the rule a
        refusal states), or None when it is."""
        if self.modal_function is None:
            return f"not available at mach = {mach:g} ({self.name}): {self.modal_refusal}"
        return None

    def check_panel_coupling(self, mach: float, field: str = "analysis.aero_coupling") -> None:
        """UnsupportedError naming ``field`` when this method cannot give the panel coupling."""
        self._check(mach)
        refusal = self.panel_coupling_refusal(mach)
        if refusal is not None:
            raise UnsupportedError(f"{field} = panel: {refusal}")

    def modal_matrices(self, vehicle: Vehicle, basis: ModeShapesLike, mach: float,
                       resolution: str = "default", field: str = "analysis.aero_coupling"
                       ) -> ModalAeroMatrices:
        """The panel coupling's generalised aerodynamic matrices of ``basis`` (the vehicle's
        modes) at ``mach``, on the mesh and factorisation of the station loads; refused
        naming ``field`` by a method that cannot give them."""
        self.check_panel_coupling(mach, field)
        assert self.modal_function is not None
        return self.modal_function()(vehicle, basis, mach=mach, resolution=resolution)

    def mesh(self, vehicle: Vehicle, resolution: str = "default") -> PanelMesh:
        """The panel mesh this method solves on for ``vehicle`` (cached by geometry, resolution
        and the structure's segment edges, each of which has a ring)."""
        return self.mesh_function()(vehicle, resolution)


def _subsonic_panel() -> StationLoadsFunction:
    from launchdiv_ros.core.aero.sections import station_loads

    return station_loads


def _subsonic_surface() -> SurfaceFunction:
    from launchdiv_ros.core.aero.sections import surface_flow

    return surface_flow


def _subsonic_mesh() -> MeshFunction:
    from launchdiv_ros.core.aero.sections import loads_mesh

    return loads_mesh


def _subsonic_modal() -> ModalFunction:
    from launchdiv_ros.core.aero.coupling import modal_matrices

    return modal_matrices


# Göthert's rule maps the compressible problem onto an incompressible one stretched by 1/β;
# at M = 0.9 (β = 0.44) the fins' leading edges are still far from sonic, beyond it the mapping
# stretches the body past where linear theory describes the flow.
SUBSONIC_PANEL = AeroMethod(
    "subsonic_panel", 0.0, 0.9,
    "source + doublet panels, Dirichlet condition, Göthert compressibility rule", _subsonic_panel,
    _subsonic_surface, _subsonic_mesh, _subsonic_modal)


def _supersonic_panel() -> StationLoadsFunction:
    from launchdiv_ros.core.aero.supersonic_loads import station_loads

    return station_loads


def _supersonic_surface() -> SurfaceFunction:
    from launchdiv_ros.core.aero.supersonic_loads import surface_flow

    return surface_flow


def _supersonic_mesh() -> MeshFunction:
    from launchdiv_ros.core.aero.supersonic_loads import supersonic_mesh

    return supersonic_mesh


# Linear supersonic theory needs the Mach cone clear of the body and the flow deflections small
# against the Mach angle. Below M = 1.2 (Mach angle 56°) the fin leading edges of the study's
# vehicle (sweep 37°) are near sonic and the flow about the nose shoulder is transonic; above
# M = 3.5 the hypersonic similarity parameter of its 14° nose tip, M·δ, passes 0.87 and the tip
# panels come within 10 % of the Mach angle (docs/supersonic.md §5).
SUPERSONIC_PANEL = AeroMethod(
    "supersonic_panel", 1.2, 3.5,
    "source + continuous linear-doublet panels (vertex unknowns) in the upstream Mach cone, "
    "Dirichlet condition, marched along the stream", _supersonic_panel, _supersonic_surface,
    _supersonic_mesh, None,
    # The march never forms or factorises the matrix: each more right-hand side would be a whole
    # march again (one per mode and per distribution), not a back-substitution.
    "the supersonic march keeps no factorisation to solve the modes' normal wash with; use "
    "aero_coupling strip")

METHODS: tuple[AeroMethod, ...] = (SUBSONIC_PANEL, SUPERSONIC_PANEL)


def mach_ranges() -> list[tuple[float, float]]:
    """The covered Mach intervals, sorted."""
    return sorted((m.mach_low, m.mach_high) for m in METHODS)


def method_for_mach(mach: float, field: str = "mach") -> AeroMethod:
    """The method that covers ``mach``; UnsupportedError naming ``field``, the value and the
    nearest valid Mach numbers when none does."""
    if isinstance(mach, bool) or not isinstance(mach, int | float) or not math.isfinite(mach):
        raise UnsupportedError(f"{field} = {mach!r}: must be a finite number")
    if not MACH.contains(float(mach)):
        raise UnsupportedError(f"{field} = {mach:g}: {MACH.rule}")
    for method in METHODS:
        if method.covers(mach):
            return method
    ranges = mach_ranges()
    below = [high for _, high in ranges if high < mach]
    above = [low for low, _ in ranges if low > mach]
    if below and above:
        where = (f"in the band {max(below):g} < M < {min(above):g} that no method covers "
                 f"(linear theory fails in transonic flow); nearest valid: {max(below):g} or "
                 f"{min(above):g}")
    elif below:
        where = f"above the highest valid Mach number {max(below):g}"
    else:
        where = f"below the lowest valid Mach number {min(above):g}"
    raise UnsupportedError(f"{field} = {mach:g}: not supported, {where}")


def check_mach(mach: float, field: str = "mach") -> float:
    """``mach`` when some method covers it (see :func:`method_for_mach`)."""
    method_for_mach(mach, field)
    return float(mach)


def highest_mach() -> float:
    """The largest Mach number any method accepts (a parameter descriptor's upper bound)."""
    return max(high for _, high in mach_ranges())


def station_loads(vehicle: Vehicle, mach: float | None = None, resolution: str = "default",
                  progress: Callable[[int, int], None] | None = None) -> StationLoads:
    """Station loads of ``vehicle`` at ``mach`` (default its flight Mach) by the method whose
    range covers it."""
    m = float(vehicle.flight.mach if mach is None else mach)
    return method_for_mach(m).station_loads(vehicle, m, resolution, progress)


def surface_flow(vehicle: Vehicle, mach: float | None = None, resolution: str = "default",
                 alpha_rad: float = 0.0) -> FlowSolution:
    """The panel solution of ``vehicle`` at ``mach`` (default its flight Mach) and incidence
    ``alpha_rad`` by the method whose range covers it (``flow.mesh``, ``flow.cp``)."""
    m = float(vehicle.flight.mach if mach is None else mach)
    return method_for_mach(m).surface(vehicle, m, resolution, alpha_rad)


def modal_matrices(vehicle: Vehicle, basis: ModeShapesLike, mach: float | None = None,
                   resolution: str = "default", field: str = "analysis.aero_coupling"
                   ) -> ModalAeroMatrices:
    """The panel coupling's generalised aerodynamic matrices of ``vehicle``'s modes ``basis``
    at ``mach`` (default its flight Mach) by the method whose range covers it; UnsupportedError
    naming ``field`` when that method cannot give them."""
    m = float(vehicle.flight.mach if mach is None else mach)
    return method_for_mach(m).modal_matrices(vehicle, basis, m, resolution, field)


def check_panel_coupling(mach: float, field: str = "analysis.aero_coupling") -> None:
    """UnsupportedError naming ``field`` unless the method covering ``mach`` gives the panel
    coupling (the rule ``analysis.aero_coupling: panel`` must meet)."""
    method_for_mach(mach, "flight.mach").check_panel_coupling(mach, field)
