"""Reading an OpenRocket design (``.ork``) into an :class:`~.airframe.Airframe`.

An ``.ork`` file is a zip archive holding the design as XML in ``rocket.ork`` (older versions
wrote the XML gzip-compressed or plain; all three are read). Lengths are metres, masses
kilograms, densities kg/m³ (kg/m² for a surface material, kg/m for a line), angles degrees.
The design is a tree: the rocket holds stages, a stage the body components end to end, a body
component its fins and internal components. Each component's position is relative to its
parent's fore end (``after`` the previous sibling, from the parent's ``top``, ``middle`` or
``bottom``, or ``absolute`` from the nose tip).

What is mapped, what is refused by name (exit 2) and why: docs/vehicle-config.md, "Importing
from OpenRocket / RocketPy". In short: the nose cone's shape exactly when the vehicle file has
it (conical, tangent ogive, ellipsoid, Von Kármán, and the power and parabolic series and
ogive parameters that are a cone); body tubes; conical transitions; one trapezoidal fin set (a
free-form one whose points make a trapezoid); every mass from the component's geometry and
material density, mass components, recovery devices, overrides of mass and centre of mass.
Elliptical fins, other free-form fins, tube fins, pods, parallel stages, canted fins and nose
shapes the vehicle file cannot hold are refused, naming the component.

The XML is read with the standard library (zipfile, gzip, xml.etree); a document type or
entity declaration is refused (no design has one, and entity expansion is how a small XML file
becomes a huge one).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io.airframe import DEFAULT_STATIONS, Airframe, FlightChoice, Shell
from launchdiv_ros.core.io.imported import ImportedVehicle, finish
from launchdiv_ros.core.io.lumping import moments
from launchdiv_ros.core.io.materials import MaterialTable, load_materials
from launchdiv_ros.core.io.ork.archive import read_ork_xml
from launchdiv_ros.core.io.ork.masses import masses_of
from launchdiv_ros.core.io.ork.outline import fin_spec, shells_of
from launchdiv_ros.core.io.ork.tree import (
    ACCEPTED,
    REFUSED,
    SHELLS,
    Node,
    build_tree,
    float_of,
    place,
    text_of,
)

__all__ = ["ACCEPTED", "REFUSED", "airframe_from_ork", "read_openrocket", "read_ork_xml"]

# --- the design ---------------------------------------------------------------------------------


def _vehicle_name(raw: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", raw.strip()).strip("_.-")
    return (name or "openrocket_design")[: limits.MAX_NAME_CHARS]


def _highest_mach(root: ET.Element) -> tuple[float | None, str]:
    found: list[tuple[float, str]] = []
    for simulation in root.iter("simulation"):
        data = simulation.find("flightdata")
        if data is None:
            continue
        try:
            mach = float(data.get("maxmach", "nan"))
        except ValueError:
            continue
        if math.isfinite(mach) and mach > 0.0:
            found.append((mach, text_of(simulation, "name") or "simulation"))
    if not found:
        return None, ""
    mach, name = max(found)
    return mach, (f"the highest Mach number of the design's saved simulations "
                  f"({name!r}: {mach:g})")


def _motor_notes(tree: Node) -> list[str]:
    notes = []
    for node in tree.walk():
        mount = node.elem.find("motormount")
        if mount is None:
            continue
        for motor in mount.findall("motor"):
            designation = text_of(motor, "designation") or "?"
            notes.append(f"left out: motor {designation} in {node.where}: an OpenRocket file "
                         "names its motors but not their masses; add a mass component for "
                         "the motor at the flight time studied")
            break
    return notes


def airframe_from_ork(root: ET.Element, materials: MaterialTable, source: str
                      ) -> tuple[Airframe, float | None, str]:
    """The airframe of the ``<openrocket>`` element ``root``, the highest simulated Mach number
    (None when the design has no saved simulation) and where it comes from."""
    rocket = root.find("rocket")
    assert rocket is not None
    tree = build_tree(rocket, None, 0, [0])
    place(tree)
    for node in tree.walk():
        if node.tag in SHELLS or node.tag == "rocket" or node.tag == "stage":
            continue
        if node.parent is not None and node.parent.tag in ("rocket", "stage"):
            raise InputError(f"{node.where}: must be inside a body component, not directly in "
                             f"{node.parent.where}")
    notes: list[str] = []
    pairs = shells_of(tree, materials, notes)
    shell_list = [shell for _, shell in pairs]
    shells = {id(node): shell for node, shell in pairs}
    fins_done: list[Node] = []
    pieces = masses_of(tree, shells, fins_done, notes)
    if len(fins_done) > 1:
        raise InputError(f"{fins_done[1].where}: a second fin set ({fins_done[0].where} is the "
                         "first); the vehicle file holds one fin set")
    fins = fin_spec(fins_done[0]) if fins_done else None
    if fins is not None:
        node = fins_done[0]
        cross = text_of(node.elem, "crosssection") or "square"
        notes.append(f"mapped: {node.where}: its {cross} cross-section modelled as the panel "
                     f"method's symmetric section of the same thickness")
        notes.append(f"mapped: {node.where}: OpenRocket's fin rotation read as roll_deg, the "
                     "roll of the first fin from the pitch plane's +z")
    notes.extend(_motor_notes(tree))
    stages = [n for n in tree.children if n.tag == "stage"]
    if len(stages) > 1:
        notes.append(f"mapped: the {len(stages)} stages stacked as at lift-off, one body")
    pieces = [p for p in pieces if moments(p).mass > 0.0]
    reference = _reference_diameter(tree, shell_list)
    name = _vehicle_name(text_of(rocket, "name") or Path(source).stem)
    airframe = Airframe(name, source, tuple(shell_list), tuple(pieces), reference, fins,
                        tuple(notes))
    mach, origin = _highest_mach(root)
    return airframe, mach, origin


def _reference_diameter(tree: Node, shells: list[Shell]) -> float:
    kind = (text_of(tree.elem, "referencetype") or "maximum").lower()
    if kind == "custom":
        value = float_of(tree, "customreference")
        if value <= 0.0:
            raise InputError("rocket: <customreference> must be > 0")
        return value
    if kind == "nosecone":
        return 2.0 * shells[0].aft_radius
    return 2.0 * max(max(s.fore_radius, s.aft_radius) for s in shells)


def read_openrocket(path: str | Path, *, stations: int = DEFAULT_STATIONS,
                    materials: MaterialTable | str | Path | None = None,
                    flight: FlightChoice | None = None,
                    lambda_sweep: str | list[float] = "auto",
                    name: str | None = None) -> ImportedVehicle:
    """Import the OpenRocket design ``path`` (``.ork``: zip, gzip or plain XML) as a vehicle
    on ``stations`` lumped stations. ``materials``: a table, or a table file whose entries add
    to the default one (data/materials.yaml), for the shells' elastic moduli; ``flight``: the
    Mach number, α0 (deg) and λ_ref (N) (the Mach number defaults to the highest the design's
    saved simulations reach); ``lambda_sweep`` "auto" or λ values (N); ``name`` the vehicle
    name (default: the design's, made a valid name). InputError on anything that cannot be
    mapped, naming the component."""
    from launchdiv_ros.core.aero.methods import method_for_mach
    from launchdiv_ros.core.errors import UnsupportedError

    table = (materials if isinstance(materials, MaterialTable)
             else load_materials(materials))
    root = read_ork_xml(path)
    source = Path(path).name
    airframe, mach, origin = airframe_from_ork(root, table, source)
    given = flight or FlightChoice()
    if given.mach is None and mach is not None:
        try:
            method_for_mach(mach, "mach")
        except UnsupportedError as err:  # beyond every method, or in the transonic band
            raise InputError(f"{origin[0].upper()}{origin[1:]} is outside the aerodynamic "
                             f"methods' ranges ({err}): give --mach") from None
    if name is not None:
        from dataclasses import replace

        airframe = replace(airframe, name=name)
    return finish(airframe, stations=stations, flight=given,
                  mach_default=mach, mach_origin=origin, lambda_sweep=lambda_sweep)
