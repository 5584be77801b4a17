"""The aerodynamics of the deformed shape: generalised aerodynamic matrices from the panel method.

The strip coupling (the paper's) gives each station the load slopes of the rigid vehicle times its
own local incidence. Here the panel problem is solved again for each retained mode, with the
mode's own incidence distribution along the body as the normal-wash boundary condition, and the
resulting pressures are worked through the modes (docs/method.md §8):

- a mode l deflects the axis by y_l(x) with slope ψ_l(x) (the lumped beam's exact shape between
  the stations, core.modal.shapes_along). A surface element displaced with its cross-section
  sees the stream at the local incidence α_l(x) = −ψ_l(x) per unit modal coordinate (linearised
  on the undeformed surface: the normal wash σ = −U α_l(x) n_z, as for the rigid incidence with
  α varying along x); the plunge velocity ẏ_l adds α = −ẏ_l(x)/U∞;
- the system is the one the station loads were solved with (the factorisation is kept,
  core.aero.solver.factored_system): each distribution is one more right-hand side. The base's
  stream tube, the dead-air continuation of the tail, carries the incidence at the base;
- the pressure slope on each panel is the exact derivative of the pressure rule (Eq. 2) with the
  stream turned by the local α(x): ∂Cp = Cp′(|V₀|²)·2 V₀·(α(x) ẑ + ∂v), ∂v the perturbation
  velocity of the distribution's solution. A uniform α gives the rigid slopes ∂Cp/∂α exactly;
- the panel loads are integrated exactly over each structural segment and reach the lumped
  structure at its stations as the strip model's do (core.aero.segments): the couplings differ in
  the aerodynamics only. In slender-body terms the difference is the curvature term: the strip
  loads carry dN/dx = 2q S′ α, the panel solution 2q (S α)′ = 2q (S′ α + S α′).

Units: x in m from the nose tip; λ = q∞·A_ref in N; the matrices per unit λ as
:class:`~launchdiv_ros.core.loads.ModalAeroMatrices` states.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core.aero.segments import segment_transfer
from launchdiv_ros.core.aero.solver import (
    BASE_STREAM_TUBE,
    factored_system,
    isentropic_slope,
    unit_solution,
)
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.loads import ModalAeroMatrices, generalised_forces
from launchdiv_ros.core.modal import shapes_along

if TYPE_CHECKING:
    from launchdiv_ros.core.aero.mesh import PanelMesh
    from launchdiv_ros.core.modal import ModeShapesLike
    from launchdiv_ros.core.vehicle import Vehicle

FloatArray = NDArray[np.float64]

#: The pressure rules the deformed-shape slopes can use (as the station loads': solver docs).
PRESSURE_RULES = ("isentropic", "linear")


def incidence_pressure_slopes(mesh: PanelMesh, mach: float, incidence: FloatArray,
                              tail_incidence: FloatArray, *, pressure_rule: str = "isentropic"
                              ) -> FloatArray:
    """∂Cp per panel (P, L) of L incidence distributions along the body at Mach ``mach``.

    ``incidence`` (P, L): α per panel (rad, nose-up +, at each panel's centroid x); it drives
    the normal wash σ = −α n_z. ``tail_incidence`` (L,): α at the base, the incidence of the
    base's stream tube. A column of ones gives the rigid slopes ∂Cp/∂α (FlowSolution.dcp_dalpha)
    to round-off. ``pressure_rule``: ``isentropic`` (Eq. 2, exact derivative) or ``linear``
    (−2 ∂u)."""
    if pressure_rule not in PRESSURE_RULES:
        raise InputError(f"pressure_rule = {pressure_rule!r}: must be one of "
                         f"{', '.join(PRESSURE_RULES)}")
    system = factored_system(mesh, mach)
    unit = unit_solution(mesh, mach)
    alpha = np.asarray(incidence, dtype=float).reshape(mesh.panel_count, -1)
    tail = np.asarray(tail_incidence, dtype=float).reshape(-1)
    if tail.size != alpha.shape[1]:
        raise InputError(f"tail_incidence has {tail.size} values: must be one per column of "
                         f"incidence ({alpha.shape[1]})")
    solved = system.solved_mesh
    # The stretched cross-flow problem is driven by β·U_z: solved per unit U_z, scaled by β
    # below, as the normal unit problem (solver module docstring).
    sigma = -alpha * solved.normals[:, 2, None]
    tube_sigma = np.zeros((system.tube_normals.shape[0], tail.size))
    if system.base_model == BASE_STREAM_TUBE and system.tube_normals.shape[0]:
        tube_sigma = -system.tube_normals[:, 2, None] * tail[None, :]
    mu = system.solve_sources(sigma, tube_sigma)
    beta = system.beta
    to_physical = np.array([1.0 / beta**2, 1.0 / beta, 1.0 / beta])
    perturbation = beta * system.perturbation(mu, sigma) * to_physical[None, :, None]
    if pressure_rule == "linear":
        return -2.0 * perturbation[:, 0, :]
    v0 = unit.total_velocity(0.0)
    change = perturbation.copy()
    change[:, 2, :] += alpha  # the stream turned by the local incidence
    along = np.einsum("pk,pkl->pl", v0, change)
    return isentropic_slope(np.einsum("pk,pk->p", v0, v0), unit.mach)[:, None] * 2.0 * along


def panel_matrices(mesh: PanelMesh, basis: ModeShapesLike, length: float, mach: float,
                   reference_area: float, reference_length: float, *,
                   pressure_rule: str = "isentropic") -> ModalAeroMatrices:
    """The panel-coupled generalised aerodynamic matrices of ``basis`` on ``mesh`` (module
    docstring): the stiffness from each mode's slope distribution, the plunge matrix from each
    mode's deflection distribution. ``length`` (m) is the body length, A_ref (m²) and d_ref (m)
    normalise as the station loads."""
    forces = generalised_incidence_forces(mesh, basis, length, mach, reference_area,
                                          reference_length, pressure_rule=pressure_rule)
    modes = forces.shape[0]
    return ModalAeroMatrices(stations_x=np.asarray(basis.stations_x, dtype=float),
                             stiffness=forces[:, :modes], plunge=forces[:, modes:],
                             coupling="panel")


def generalised_incidence_forces(mesh: PanelMesh, basis: ModeShapesLike, length: float,
                                 mach: float, reference_area: float, reference_length: float, *,
                                 pressure_rule: str = "isentropic",
                                 extra: FloatArray | None = None,
                                 extra_tail: FloatArray | None = None) -> FloatArray:
    """Generalised forces per unit λ (K, 2K + E) of the incidence distributions ψ_1 … ψ_K,
    y_1 … y_K of ``basis`` along the body, then of the E columns of ``extra`` (P, E: rad per
    panel, with ``extra_tail`` (E,) their incidence at the base); the panel solution of each,
    integrated over the structural segments and worked through the modes at the stations
    (module docstring)."""
    stations = np.asarray(basis.stations_x, dtype=float)
    deflection = np.asarray(basis.deflection, dtype=float)
    slope = np.asarray(basis.slope, dtype=float)
    y_panels, psi_panels = shapes_along(basis, mesh.centroids[:, 0])
    y_tail, psi_tail = shapes_along(basis, [length])
    columns = [psi_panels.T, y_panels.T]
    tails = [psi_tail[:, 0], y_tail[:, 0]]
    if extra is not None:
        more = np.asarray(extra, dtype=float).reshape(mesh.panel_count, -1)
        columns.append(more)
        tails.append(np.asarray(extra_tail, dtype=float).reshape(more.shape[1]))
    dcp = incidence_pressure_slopes(mesh, mach, np.concatenate(columns, axis=1),
                                    np.concatenate(tails), pressure_rule=pressure_rule)
    transfer = segment_transfer(mesh, stations, length)
    normal = transfer.normal_force(dcp) / reference_area
    moment = transfer.pitching_moment(dcp) / (reference_area * reference_length)
    return generalised_forces(deflection, slope, normal, moment, reference_length)


def modal_matrices(vehicle: Vehicle, basis: ModeShapesLike, mach: float | None = None,
                   resolution: str = "default") -> ModalAeroMatrices:
    """The panel-coupled matrices of ``vehicle``'s ``basis`` at ``mach`` (default its flight
    Mach, subsonic) on the mesh its station loads are solved on (the same factorisation)."""
    from launchdiv_ros.core.aero.sections import loads_mesh

    stations = np.asarray(basis.stations_x, dtype=float)
    x = np.asarray(vehicle.structure.x, dtype=float)
    if stations.shape != x.shape or np.max(np.abs(stations - x)) > 1e-9 * max(
            vehicle.geometry.length, 1.0):
        raise InputError("basis.stations_x: must equal structure.stations.x (the modes of this "
                         "vehicle's structure)")
    m = float(vehicle.flight.mach if mach is None else mach)
    return panel_matrices(loads_mesh(vehicle, resolution), basis, vehicle.geometry.length, m,
                          float(vehicle.reference.area), float(vehicle.reference.diameter))
