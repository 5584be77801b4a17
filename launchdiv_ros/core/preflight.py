"""The rules the graph's nodes apply to a vehicle later, applied to a loaded vehicle now.

A :class:`~launchdiv_ros.core.vehicle.Vehicle` checks every field on its own when it is built.
Some rules need more than one field or the solvers themselves: the Mach number must be covered
by an aerodynamic method, the sweep the vehicle describes must fit the graph's stream, the panel
mesh must build and the TMM must find the modes. ``launchdiv validate`` calls
:func:`check_vehicle` so that a file it accepts is never refused later by a node (a graph must
not start and then fail, or wait for its timeout).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import ConfigError, InputError

if TYPE_CHECKING:
    from launchdiv_ros.core.vehicle import Vehicle

#: The vehicle field behind each parameter of limits.check_sweep, for the one-line message.
SWEEP_FIELDS = {"lambda_values": "analysis.lambda_sweep", "alpha_deg": "flight.alpha_deg",
                "time_step": "analysis.time_step", "end_time": "analysis.end_time",
                "compare_time": "analysis.compare_time",
                "reference_lambda": "flight.reference_lambda"}

#: The mesh preset every command and node uses unless told otherwise.
DEFAULT_RESOLUTION = "default"


def sweep_values(vehicle: Vehicle, lambda_values: object = None, alpha_deg: object = None,
                 method: str = "averaged") -> dict[str, object]:
    """The parameters of limits.check_sweep for ``vehicle``'s own sweep (λ in N, α in deg, times
    in s), or with the λ values and the gust angle given instead."""
    analysis = vehicle.analysis
    return {
        "lambda_values": list(analysis.lambda_values) if lambda_values is None else lambda_values,
        "alpha_deg": vehicle.flight.alpha_deg if alpha_deg is None else alpha_deg,
        "time_step": analysis.time_step, "end_time": analysis.end_time,
        "compare_time": analysis.compare_time, "method": method,
        "reference_lambda": vehicle.flight.reference_lambda, "real_time_factor": 0.0,
    }


def check_vehicle_sweep(vehicle: Vehicle) -> None:
    """limits.check_sweep on the vehicle's own sweep and station count (the size of the stream
    included), as a ConfigError naming the vehicle field."""
    try:
        limits.check_sweep(sweep_values(vehicle), vehicle.structure.station_count)
    except ConfigError as err:
        name, _, index = err.field.partition("[")
        field = SWEEP_FIELDS.get(name, name) + (f"[{index}" if index else "")
        raise ConfigError(field, err.value, err.rule) from None


def check_modes(vehicle: Vehicle) -> None:
    """The modal basis node's solve: the TMM must find ``analysis.modes`` modes (ConfigError
    naming ``structure`` when the spectrum is beyond floating-point resolution)."""
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.tmm import RootCountError

    try:
        modal_basis(vehicle.structure, vehicle.analysis.modes)
    except RootCountError as err:
        modes = vehicle.analysis.modes
        raise ConfigError("structure", "<lumped model>",
                          f"the TMM cannot find its {modes} modes: {err}") from None


def check_burnt_out(vehicle: Vehicle) -> None:
    """The burnt-out structure of a burning vehicle (structure.stations.propellant_mass) must
    have its ``analysis.modes`` modes (TMM) and, with compare_time auto, times inside their
    bounds: an envelope walks every state from full to burnt out. ConfigError naming the
    propellant field."""
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.tmm import RootCountError

    structure = vehicle.structure
    if not structure.has_propellant:
        return
    burnt = structure.burnt_out
    field = "structure.stations.propellant_mass"
    modes = vehicle.analysis.modes
    try:
        modal_basis(burnt, modes)
    except RootCountError as err:
        raise ConfigError(field, "<burnt out>", f"the TMM cannot find the {modes} modes of the "
                                                f"burnt-out structure: {err}") from None
    try:
        vehicle.analysis.settings().resolve(burnt)
    except ConfigError as err:
        raise ConfigError(field, "<burnt out>",
                          f"the burnt-out structure breaks {err.field}: {err.rule}") from None


def check_meshes(vehicle: Vehicle) -> list[str]:
    """Build the panel mesh at every resolution preset. A mesh the default preset cannot build
    is an InputError (MeshError or UnsupportedError, e.g. fins not symmetric about the pitch
    plane); one another preset cannot build is returned as a warning naming that preset."""
    from launchdiv_ros.core.aero import vehicle_mesh
    from launchdiv_ros.core.aero.mesh import RESOLUTION_PRESETS

    warnings = []
    for preset in (DEFAULT_RESOLUTION, *(p for p in RESOLUTION_PRESETS
                                         if p != DEFAULT_RESOLUTION)):
        try:
            vehicle_mesh(vehicle.geometry, preset)
        except InputError as err:
            if preset == DEFAULT_RESOLUTION:
                raise
            warnings.append(f"resolution {preset}: {err}")
    return warnings


def check_vehicle(vehicle: Vehicle) -> list[str]:
    """Every rule a node applies to ``vehicle`` beyond its own construction: the flight Mach
    number within an aerodynamic method's range (and one that gives the panel coupling when the
    file asks for it), the sweep and stream limits, the modes (of the burnt-out structure too)
    and the panel meshes. Raises the first broken rule (InputError); returns warnings (one line
    each)."""
    from launchdiv_ros.core.aero.methods import check_mach, method_for_mach

    check_mach(vehicle.flight.mach, "flight.mach")
    if vehicle.analysis.aero_coupling == "panel":
        refusal = method_for_mach(vehicle.flight.mach).panel_coupling_refusal(
            vehicle.flight.mach)
        if refusal is not None:
            raise ConfigError("analysis.aero_coupling", "panel", refusal)
    check_vehicle_sweep(vehicle)
    check_modes(vehicle)
    check_burnt_out(vehicle)
    return check_meshes(vehicle)
