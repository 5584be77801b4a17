"""The few functions a notebook needs: ``from launchdiv_ros import api`` (docs/api.md).

Everything here is what the command line runs, called directly, ROS-free (a bag is read with
the mcap library, no ROS runtime). SI units throughout: lengths m, masses kg, λ = q∞·A_ref in N,
angles in rad except where a name ends in ``_deg``, times s, frequencies rad/s.

- :func:`load_vehicle` a vehicle file; :func:`import_openrocket`, :func:`vehicle_from_rocketpy`
  a vehicle from another tool;
- :func:`modes` the free-free modes (TMM); :func:`loads` the station load slopes at a Mach
  number (panel method);
- :func:`divergence` the λ sweep, λ_div, the exact boundary and the verdict, and
  :func:`divergence_document` its JSON document (the one of ``launchdiv divergence --json``);
- :func:`read_bag` a recorded bag as pandas DataFrames (the response histories, the verdicts,
  the sweeps), :func:`bag_tables` the same as numpy columns without pandas.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from launchdiv_ros.bag.tables import BagTables
from launchdiv_ros.bag.tables import bag_tables as _bag_tables
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle as _load_vehicle
from launchdiv_ros.core.io.airframe import DEFAULT_STATIONS, FlightChoice
from launchdiv_ros.core.io.imported import ImportedVehicle
from launchdiv_ros.core.loads import StationLoads
from launchdiv_ros.core.modal import ModalBasis
from launchdiv_ros.core.pipeline import DivergenceReport
from launchdiv_ros.core.response import DEFAULT_METHOD, Method
from launchdiv_ros.core.vehicle import Vehicle

__all__ = ["BagFrames", "DivergenceReport", "ImportedVehicle", "InputError", "ModalBasis",
           "StationLoads", "Vehicle", "bag_tables", "divergence", "divergence_document",
           "import_openrocket", "load_vehicle", "loads", "modes", "read_bag",
           "vehicle_from_rocketpy"]

#: What to install for :func:`read_bag`'s DataFrames.
PANDAS_HINT = 'pip install -e ".[export]"'


def load_vehicle(path: str | Path) -> Vehicle:
    """A validated vehicle from its YAML file (docs/vehicle-config.md); InputError (one line
    naming the field, the value and the rule) on any broken rule."""
    return _load_vehicle(str(path))


def import_openrocket(path: str | Path, *, stations: int = DEFAULT_STATIONS,
                      mach: float | None = None, alpha_deg: float | None = None,
                      reference_lambda: float | None = None,
                      lambda_sweep: str | Sequence[float] = "auto",
                      materials: str | Path | None = None,
                      name: str | None = None) -> ImportedVehicle:
    """An OpenRocket design (.ork) as a vehicle on ``stations`` stations, as ``launchdiv
    import`` makes it: ``.vehicle`` the Vehicle, ``.notes`` what was assumed or left out,
    ``.check`` the masses kept, ``.write(path)`` the vehicle file. ``mach`` (default: the highest
    of the design's saved simulations), ``alpha_deg`` α0 (deg, default 5), ``reference_lambda``
    λ_ref (N, default q∞·A_ref at sea level), ``lambda_sweep`` "auto" or λ values (N),
    ``materials`` a table file adding to the default elastic moduli."""
    from launchdiv_ros.core.io.openrocket import read_openrocket

    return read_openrocket(path, stations=stations, materials=materials,
                           flight=FlightChoice(mach, alpha_deg, reference_lambda),
                           lambda_sweep=list(lambda_sweep) if not isinstance(lambda_sweep, str)
                           else lambda_sweep, name=name)


def vehicle_from_rocketpy(rocket: Any, *, stations: int = DEFAULT_STATIONS,
                          **options: Any) -> Vehicle:
    """A RocketPy ``Rocket`` as a validated Vehicle (RocketPy itself is not imported). Give
    ``mach``, the airframe's stiffness (``wall_thickness`` m with ``material`` or
    ``elastic_modulus`` Pa, or ``flexural_rigidity`` N·m²) and ``fin_thickness`` (m) when it has
    fins; the rest as :func:`launchdiv_ros.core.io.rocketpy_rocket.import_rocketpy`."""
    from launchdiv_ros.core.io.rocketpy_rocket import vehicle_from_rocketpy as convert

    return convert(rocket, stations=stations, **options)


def modes(vehicle: Vehicle, count: int | None = None) -> ModalBasis:
    """The ``count`` lowest free-free modes of the vehicle's lumped structure (default
    ``analysis.modes``), the two rigid ones first: ``.frequencies`` ω_k (rad/s), ``.deflection``
    y_jk and ``.slope`` ψ_jk (K × N, unit generalised mass), ``.stations_x`` (m)."""
    from launchdiv_ros.core.modal import modal_basis

    return modal_basis(vehicle.structure, vehicle.analysis.modes if count is None else count)


def loads(vehicle: Vehicle, mach: float | None = None,
          resolution: str = "default") -> StationLoads:
    """The station load slopes at ``mach`` (default ``flight.mach``) on the panel mesh preset
    ``resolution`` ("coarse", "default", "fine"): ``.cn_alpha`` C_Nα,j and ``.cm_alpha`` C_mα,j
    per rad on λ = q∞·A_ref (and λ·d_ref), ``.stations_x`` (m)."""
    from launchdiv_ros.core.aero.methods import station_loads

    return station_loads(vehicle, mach=mach, resolution=resolution)


def divergence(vehicle: Vehicle, lambda_values: Sequence[float] | None = None,
               alpha_deg: float | None = None, resolution: str = "default", *,
               method: Method = DEFAULT_METHOD, aero_damping: bool | None = None,
               with_alpha_study: bool = True) -> DivergenceReport:
    """What ``launchdiv divergence`` computes: the λ sweep at α0 (``lambda_values`` N, default
    ``analysis.lambda_sweep``; ``alpha_deg`` deg, default ``flight.alpha_deg``), each run's
    slope criterion, λ_div by interpolation, the exact stability boundary, the verdict (the
    boundary when it finds one) and the α study. ``.sweep``, ``.boundary``, ``.verdict``; the
    JSON document by :func:`divergence_document`."""
    from launchdiv_ros.core.pipeline import run_divergence

    return run_divergence(vehicle, lambda_values, alpha_deg, resolution, method=method,
                          aero_damping=aero_damping, with_alpha_study=with_alpha_study)


def divergence_document(report: DivergenceReport) -> dict[str, Any]:
    """The JSON document of ``launchdiv divergence --json`` (keys exact, SI units)."""
    from launchdiv_ros.core.pipeline import divergence_document as document

    return document(report)


def bag_tables(bag: str | Path) -> BagTables:
    """A recorded bag's tables as numpy columns (``.samples``, ``.verdicts``, ``.sweeps``,
    ``.notes``; docs/api.md lists the columns), read through the trust rule. No pandas needed."""
    return _bag_tables(bag)


@dataclass(frozen=True, eq=False)
class BagFrames:
    """A bag as pandas DataFrames: ``samples`` (one row per run, time and station),
    ``verdicts`` (one row per judged run), ``sweeps`` (one row per sweep), and ``notes`` on what
    was not read and why (the same tables as ``launchdiv export``)."""

    samples: Any
    verdicts: Any
    sweeps: Any
    notes: tuple[str, ...] = field(default=())


def read_bag(bag: str | Path) -> BagFrames:
    """A recorded bag (a folder or an .mcap file) as DataFrames (see :class:`BagFrames`); needs
    pandas, the ``export`` extra (InputError saying what to install when it is missing)."""
    try:
        import pandas
    except ImportError:
        raise InputError(f"read_bag needs pandas, an optional extra: {PANDAS_HINT}") from None
    tables = _bag_tables(bag)

    def frame(table: Any) -> Any:
        return pandas.DataFrame({name: values for name, values in table.columns.items()})

    return BagFrames(frame(tables.samples), frame(tables.verdicts), frame(tables.sweeps),
                     tables.notes)
