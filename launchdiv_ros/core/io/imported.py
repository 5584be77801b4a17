"""An imported vehicle: the validated Vehicle, its file's text and what was assumed to make it.

Every importer ends here (:func:`finish`): the airframe becomes a vehicle mapping, the mapping a
:class:`~launchdiv_ros.core.vehicle.Vehicle` through the same path as a YAML file (so every
field's rule applies), the rules ``launchdiv validate`` applies beyond the fields are checked
(the Mach number within an aerodynamic method, the modes, the panel meshes), the λ sweep is
chosen, and the file's text is read back and compared with the vehicle before anything is
written (:meth:`ImportedVehicle.write`: whole or not at all).

The λ sweep (``lambda_sweep="auto"``, the default): the exact stability boundary of the vehicle
on the coarse panel mesh (core.stability), and nine λ from 0.8 to 1.2 times it, so that the
slope criterion of ``launchdiv divergence`` and ``launchdiv run`` brackets its change of sign
(it lies within 5 % of the boundary with the compare time ``auto``, docs/method.md §4, and the
coarse mesh within a few percent of the default one). Without a boundary (none up to
:data:`BOUNDARY_SEARCH_FACTOR` × λ_ref, or a statically unstable vehicle) the sweep is 0.5 to
1.5 times λ_ref, and a note says why.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import ConfigError, InputError
from launchdiv_ros.core.io.airframe import (
    Airframe,
    FlightChoice,
    Mapped,
    Shell,
    resolve_flight,
    vehicle_mapping,
)
from launchdiv_ros.core.io.lumping import MassCheck
from launchdiv_ros.core.io.writer import vehicle_differences, vehicle_yaml, write_text_atomically
from launchdiv_ros.core.io.yaml_vehicle import parse_yaml_text, vehicle_from_mapping
from launchdiv_ros.core.vehicle import ConfigWarning, Vehicle

#: The boundary is searched up to this many times λ_ref (N), within limits.LAMBDA_N.
BOUNDARY_SEARCH_FACTOR = 1000.0
#: The auto sweep, as factors of the boundary λ.
SWEEP_FACTORS = (0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2)
FALLBACK_FACTORS = (0.5, 0.75, 1.0, 1.25, 1.5)
#: The mesh the auto sweep solves the loads on (the fastest preset).
SWEEP_RESOLUTION = "coarse"
#: The station table gets one comment line per station up to this many stations.
MAX_STATION_COMMENTS = 100


#: The time step of an imported vehicle: at most this fraction of its first elastic period
#: (docs/vehicle-config.md asks for less than a tenth; a twentieth keeps the averaged stepping's
#: second-order error well below the criterion's own spread).
STEP_FRACTION = 1.0 / 20.0


def step_for(structure: Any) -> tuple[float, float]:
    """(Δt, T1): the largest of 1, 2 or 5 × 10^k s at most STEP_FRACTION of the first
    elastic period T1 (s) of ``structure``, and T1; capped at the vehicle file's default 1 ms."""
    from launchdiv_ros.core.timing import first_elastic_frequency

    period = 2.0 * math.pi / first_elastic_frequency(structure)
    wanted = min(STEP_FRACTION * period, 1e-3)
    exponent = math.floor(math.log10(wanted))
    step = max(m * 10.0**exponent for m in (1.0, 2.0, 5.0) if m * 10.0**exponent <= wanted)
    return float(f"{step:.1e}"), period


def _rounded(value: float, digits: int = 4) -> float:
    """``value`` to ``digits`` significant digits (a sweep a person can read)."""
    if value == 0.0:
        return 0.0
    return float(f"{value:.{digits - 1}e}")


def auto_sweep(vehicle: Vehicle) -> tuple[list[float], str]:
    """The auto λ sweep of ``vehicle`` (N, see the module docstring) and a note on its origin."""
    from launchdiv_ros.core.pipeline import prepare
    from launchdiv_ros.core.stability import stability_boundary

    reference = float(vehicle.flight.reference_lambda)
    prepared = prepare(vehicle, SWEEP_RESOLUTION)
    lambda_max = min(BOUNDARY_SEARCH_FACTOR * reference, limits.LAMBDA_N.high)
    boundary = stability_boundary(prepared.basis, prepared.loads, lambda_max)
    if boundary.lambda_N is not None and boundary.lambda_N > 0.0:
        values = [_rounded(f * boundary.lambda_N) for f in SWEEP_FACTORS]
        values = [v for v in values if limits.LAMBDA_N.contains(v)]
        return values, (f"analysis.lambda_sweep: 0.8 to 1.2 times the exact {boundary.kind} "
                        f"boundary λ = {boundary.lambda_N:.5g} N found on the "
                        f"{SWEEP_RESOLUTION} panel mesh")
    why = ("the vehicle is statically unstable (every λ > 0 diverges)"
           if boundary.lambda_N == 0.0 else
           f"the exact boundary finds no instability up to {lambda_max:.4g} N")
    values = [_rounded(f * reference) for f in FALLBACK_FACTORS]
    return ([v for v in values if limits.LAMBDA_N.contains(v)],
            f"analysis.lambda_sweep: 0.5 to 1.5 times λ_ref, because {why}")


@dataclass(frozen=True, eq=False)
class ImportedVehicle:
    """An imported, validated vehicle and everything needed to write its file.

    ``vehicle`` the Vehicle; ``mapping`` its file's content (the vehicle schema); ``notes`` one
    line each on what was assumed or left out; ``check`` the lumped masses against the
    continuous ones; ``source`` the design it came from; ``segments`` the components in each
    station's segment; ``warnings`` what ``launchdiv validate`` would warn about.
    """

    vehicle: Vehicle
    mapping: dict[str, Any]
    notes: tuple[str, ...]
    check: MassCheck
    source: str
    segments: tuple[tuple[str, ...], ...] = ()
    warnings: tuple[str, ...] = ()
    shell_notes: tuple[str, ...] = ()  # the nose's, then each section's: component, wall, E

    def header(self) -> list[str]:
        c = self.check
        lines = [f"Vehicle imported by `launchdiv import` from {self.source}.",
                 "Every number comes from the design except the ones listed as assumed below;",
                 "docs/vehicle-config.md (Importing from OpenRocket / RocketPy) says how each",
                 "was mapped.", ""]
        groups = {"assumed": "Assumed:", "left out": "Left out (not in the numbers below):",
                  "mapped": "Mapped:"}
        for prefix, title in groups.items():
            found = [n.split(": ", 1)[1] for n in self.notes if n.startswith(prefix + ": ")]
            if found:
                lines.append(title)
                lines.extend(f"  - {text}" for text in found)
        other = [n for n in self.notes if not any(n.startswith(p + ": ") for p in groups)]
        if other:
            lines.append("Notes:")
            lines.extend(f"  - {text}" for text in other)
        lines += ["",
                  "Masses: each component's mass and rotary inertia are split between the "
                  "stations",
                  "exactly, by the overlap of its length with each station's segment (N equal "
                  "segments",
                  "of the body); a station sits at the centre of mass of its segment. Totals "
                  "kept:",
                  f"  mass {c.mass_kg:.9g} kg (lumped {c.lumped_mass_kg:.9g}), centre of mass "
                  f"{c.centre_of_mass_m:.9g} m (lumped {c.lumped_centre_of_mass_m:.9g}),",
                  f"  pitch inertia about it {c.pitch_inertia_kg_m2:.9g} kg·m² (lumped "
                  f"{c.lumped_pitch_inertia_kg_m2:.9g}).",
                  "Spans: EI of the outer shell (E × second moment of area of its wall), the "
                  "harmonic",
                  "mean over each span between two stations (the parts in series)."]
        return lines

    def yaml_text(self) -> str:
        """The vehicle file's text (comments included)."""
        x = self.mapping["structure"]["stations"]["x"]
        blocks: dict[str, list[str]] = {}
        if len(x) <= MAX_STATION_COMMENTS and self.segments:
            blocks["structure"] = [f"station {j:2d} at x = {x[j]:.5g} m: "
                                   + (", ".join(names) or "-")
                                   for j, names in enumerate(self.segments)]
        comments = {}
        if self.shell_notes:
            comments["geometry.nose"] = self.shell_notes[0]
            for i, note in enumerate(self.shell_notes[1:]):
                comments[f"geometry.sections[{i}]"] = note
        return vehicle_yaml(self.mapping, self.header(), comments, blocks)

    def write(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the vehicle file (atomically: whole or not at all); the text is read back and
        must give this very vehicle first."""
        text = self.yaml_text()
        check_round_trip(text, self.vehicle, str(path))
        return write_text_atomically(path, text, overwrite=overwrite)


def check_round_trip(text: str, vehicle: Vehicle, source: str) -> None:
    """The vehicle file ``text`` must read back to ``vehicle`` (a bug otherwise)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        again = vehicle_from_mapping(parse_yaml_text(text, source), source=source)
    differences = vehicle_differences(vehicle, again)
    if differences:
        raise AssertionError(f"the written vehicle file does not read back to the same vehicle: "
                             f"{', '.join(differences)} differ")


def _build(mapped: Mapped, source: str, check: bool = False) -> tuple[Vehicle, list[str]]:
    """The Vehicle of ``mapped`` (and, with ``check``, validate's further warnings); a broken
    rule is an InputError saying it is the imported vehicle's, with a hint for the stations."""
    from launchdiv_ros.core.preflight import check_vehicle

    try:
        vehicle = vehicle_from_mapping(mapped.mapping, source=source)
        return vehicle, (check_vehicle(vehicle) if check else [])
    except ConfigError as err:
        hint = ("; fewer --stations may help (each station's segment is shorter and lighter)"
                if err.field.startswith("structure") else "")
        raise InputError(f"the vehicle imported from {source}: {err}{hint}") from None


def shell_note(shell: Shell) -> str:
    """One line on a shell: its component, material, wall and the E its spans use."""
    if shell.rigidity is not None:
        return f"{shell.name}: EI = {shell.rigidity:.6g} N·m² (given)"
    wall = "solid" if shell.wall is None else f"wall {shell.wall:.4g} m"
    density = f", {shell.density:g} kg/m³" if shell.density > 0.0 else ""
    return f"{shell.name}: {shell.material}{density}, {wall}, E = {shell.modulus:.4g} Pa"


def finish(airframe: Airframe, *, stations: int, flight: FlightChoice,
           mach_default: float | None = None, mach_origin: str = "",
           lambda_sweep: str | Sequence[float] = "auto") -> ImportedVehicle:
    """The imported vehicle of ``airframe`` on ``stations`` stations (see the module docstring):
    ``flight`` what was given of the flight condition (the rest from ``mach_default``, whose
    origin ``mach_origin`` says, and the defaults of :func:`.airframe.resolve_flight`);
    ``lambda_sweep`` "auto" or the λ values (N). InputError on any rule broken."""

    area = math.pi * airframe.reference_diameter**2 / 4.0
    flight_mapping, flight_notes = resolve_flight(flight, area, mach_default, mach_origin)
    notes = [f"assumed: {n}" for n in flight_notes]
    given = None if isinstance(lambda_sweep, str) else [float(v) for v in lambda_sweep]
    if isinstance(lambda_sweep, str) and lambda_sweep != "auto":
        raise InputError(f"lambda_sweep = {lambda_sweep!r}: must be 'auto' or a list of λ (N)")
    first = given or [flight_mapping["reference_lambda"]]
    mapped = vehicle_mapping(airframe, stations, flight_mapping, first, notes)
    step, period = step_for(_build(mapped, airframe.source)[0].structure)
    notes.append(f"assumed: analysis.time_step = {step:g} s: at most 1/20 of the first elastic "
                 f"period T1 = {period:.4g} s (and at most the default 1 ms)")
    mapped = vehicle_mapping(airframe, stations, flight_mapping, first, notes, step)
    vehicle, found = _build(mapped, airframe.source, check=True)
    if given is None:
        values, note = auto_sweep(vehicle)
        mapped = vehicle_mapping(airframe, stations, flight_mapping, values,
                                 [*notes, f"assumed: {note}"], step)
        vehicle, found = _build(mapped, airframe.source, check=True)
    return ImportedVehicle(vehicle, mapped.mapping, mapped.notes, mapped.check, airframe.source,
                           mapped.segments, tuple(found),
                           tuple(shell_note(s) for s in airframe.shells))
