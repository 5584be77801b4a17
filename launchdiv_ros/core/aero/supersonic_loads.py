"""Station loads of a vehicle from the supersonic panel method (the same hand-off as subsonic).

Units and signs as :mod:`launchdiv_ros.core.aero.sections`: C_Nα,j per rad on λ = q∞·A_ref
(normal force +z, up), C_mα,j per rad on λ·d_ref about x_j, nose-up positive. The vehicle is
meshed with sharp-edged (biconvex) fins of the same thickness: a round fin leading edge faces a
supersonic stream more steeply than the Mach angle (mesh.FIN_SECTIONS).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from launchdiv_ros.core.aero.sections import integrate_slopes, loads_mesh
from launchdiv_ros.core.aero.supersonic_solver import PRESSURE_RULES, SupersonicFlow, solve_flow
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import StationLoads

#: The fin section the supersonic method meshes (see the module docstring).
SUPERSONIC_FIN_SECTION = "biconvex"


def supersonic_mesh(vehicle: Any, resolution: str = "default") -> Any:
    """The vehicle's panel mesh for the supersonic method (cached; sharp-edged fins, a ring on
    every structural segment edge)."""
    return loads_mesh(vehicle, resolution, fin_section=SUPERSONIC_FIN_SECTION)


def station_loads(vehicle: Any, mach: float | None = None, resolution: str = "default",
                  progress: Callable[[int, int], None] | None = None, *,
                  pressure_rule: str = "isentropic") -> StationLoads:
    """Per-station load slopes of ``vehicle`` at a supersonic Mach number (default its flight
    Mach), ``resolution`` a mesh preset, ``pressure_rule`` one of PRESSURE_RULES (isentropic:
    the paper's Eq. 2, exact α-derivative at α = 0). Cached by mesh and Mach."""
    if pressure_rule not in PRESSURE_RULES:
        raise InputError(f"pressure_rule = {pressure_rule!r}: must be one of "
                         f"{', '.join(PRESSURE_RULES)}")
    m = float(vehicle.flight.mach if mach is None else mach)
    mesh = supersonic_mesh(vehicle, resolution)
    flow = solve_flow(mesh, m, 0.0, progress=progress)
    loads, _ = integrate_slopes(mesh, flow.dcp_for(pressure_rule), vehicle.structure.x,
                                vehicle.geometry.length, m, float(vehicle.reference.area),
                                float(vehicle.reference.diameter))
    return loads


def surface_flow(vehicle: Any, mach: float, resolution: str = "default",
                 alpha_rad: float = 0.0) -> SupersonicFlow:
    """The supersonic panel solution of ``vehicle`` at ``mach`` and incidence ``alpha_rad``
    (rad) on its sharp-finned mesh (``flow.mesh``; ``flow.cp`` per panel, Eq. 2; 0 on the flat
    base, which the method does not panel)."""
    return solve_flow(supersonic_mesh(vehicle, resolution), float(mach),
                      float(alpha_rad))
