"""The outer airframe of an OpenRocket design: the nose cone's shape, the body tubes and the
conical transitions as :class:`~launchdiv_ros.core.io.airframe.Shell` objects, and the fin set
as a :class:`~launchdiv_ros.core.io.airframe.FinSpec`; what cannot be mapped is refused,
naming the component."""

from __future__ import annotations

import math
from dataclasses import dataclass

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io.airframe import FinSpec, Shell
from launchdiv_ros.core.io.lumping import POSITION_TOLERANCE_M
from launchdiv_ros.core.io.materials import Material, MaterialTable
from launchdiv_ros.core.io.ork.tree import (
    AUTO,
    SHELLS,
    Node,
    density_of,
    fin_points,
    flag_of,
    float_of,
    number_of,
    text_of,
)

# A shape parameter within this of a special value is that value (OpenRocket's own feature
# size).
PARAMETER_TOLERANCE = 1e-6
# OpenRocket's defaults of the shape parameter, where the file leaves it out.
DEFAULT_SHAPE_PARAMETER = {"ogive": 1.0, "power": 0.5, "parabolic": 1.0, "haack": 0.0}


# --- the outer airframe -------------------------------------------------------------------------


def _nose_shape(node: Node, length: float, radius: float) -> str:
    shape = (text_of(node.elem, "shape") or "").lower()
    parameter = number_of(node, "shapeparameter", DEFAULT_SHAPE_PARAMETER.get(shape, 0.0))
    assert isinstance(parameter, float)

    def near(value: float) -> bool:
        return abs(parameter - value) <= PARAMETER_TOLERANCE

    why = ""
    if shape == "conical" or (shape in ("ogive", "parabolic") and near(0.0)) or \
            (shape == "power" and near(1.0)):
        return "cone"
    if shape == "ogive" and near(1.0):
        if length < radius:
            why = (f"a tangent ogive shorter ({length:g} m) than its base radius ({radius:g} m) "
                   "is not an ogive OpenRocket and the vehicle file agree on")
        else:
            return "tangent_ogive"
    elif shape == "ellipsoid":
        return "ellipsoid"
    elif shape == "haack" and near(0.0):
        return "von_karman"
    elif shape == "ogive":
        why = f"a secant ogive (shape parameter {parameter:g}; only 1, tangent, or 0, a cone)"
    elif shape == "haack":
        why = (f"a Haack series with parameter {parameter:g} (LV-Haack at 1/3); only 0, the "
               "Von Kármán (LD-Haack) nose")
    elif shape == "power":
        why = f"a power series with exponent {parameter:g} (only 1, a cone)"
    elif shape == "parabolic":
        why = f"a parabolic series with parameter {parameter:g} (only 0, a cone)"
    else:
        why = f"shape {shape!r} is unknown"
    raise InputError(f"{node.where}: nose shape cannot be mapped: {why}; the vehicle file has "
                     "cone, tangent_ogive, ellipsoid and von_karman")


def _is_linear_transition(node: Node, fore: float, aft: float) -> tuple[bool, str]:
    shape = (text_of(node.elem, "shape") or "conical").lower()
    parameter = number_of(node, "shapeparameter", DEFAULT_SHAPE_PARAMETER.get(shape, 0.0))
    assert isinstance(parameter, float)
    if abs(fore - aft) <= POSITION_TOLERANCE_M or shape == "conical":
        return True, shape
    if shape in ("ogive", "parabolic") and abs(parameter) <= PARAMETER_TOLERANCE:
        return True, shape
    if shape == "power" and abs(parameter - 1.0) <= PARAMETER_TOLERANCE:
        return True, shape
    return False, f"{shape} (shape parameter {parameter:g})"


@dataclass
class _ShellDraft:
    node: Node
    fore: float | str
    aft: float | str


def _radii(drafts: list[_ShellDraft]) -> None:
    """Resolve bare ``auto`` radii from the neighbours (a tube takes the previous component's
    aft radius, else the next one's fore radius)."""
    for _ in range(len(drafts) + 1):
        for i, d in enumerate(drafts):
            before = drafts[i - 1].aft if i else None
            after = drafts[i + 1].fore if i + 1 < len(drafts) else None
            if d.node.tag == "bodytube" and d.fore == AUTO:
                known = before if isinstance(before, float) else after
                if isinstance(known, float):
                    d.fore = d.aft = known
            else:
                if d.fore == AUTO and isinstance(before, float):
                    d.fore = before
                if d.aft == AUTO and isinstance(after, float):
                    d.aft = after
    for d in drafts:
        if not (isinstance(d.fore, float) and isinstance(d.aft, float)):
            raise InputError(f"{d.node.where}: an automatic radius no neighbour defines")


def shells_of(tree: Node, materials: MaterialTable, notes: list[str]
            ) -> list[tuple[Node, Shell]]:
    bodies = sorted((n for n in tree.walk() if n.tag in SHELLS), key=lambda n: n.x)
    if not bodies:
        raise InputError("the design has no body component (nose cone, body tube, transition)")
    drafts = []
    for node in bodies:
        if node.tag == "nosecone":
            drafts.append(_ShellDraft(node, 0.0, number_of(node, "aftradius", auto=True)))
        elif node.tag == "bodytube":
            radius = number_of(node, "radius", auto=True)
            drafts.append(_ShellDraft(node, radius, radius))
        else:
            drafts.append(_ShellDraft(node, number_of(node, "foreradius", auto=True),
                                      number_of(node, "aftradius", auto=True)))
    _radii(drafts)
    shells = []
    used: dict[str, tuple[Material, list[str]]] = {}
    for d in drafts:
        node, fore, aft = d.node, float(d.fore), float(d.aft)
        if node.length <= 0.0:
            raise InputError(f"{node.where}: <length> = {node.length:g}: must be > 0")
        thickness_text = (text_of(node.elem, "thickness") or "").lower()
        wall: float | None = None if thickness_text == "filled" else float_of(node, "thickness")
        if wall is not None and wall <= 0.0:
            raise InputError(f"{node.where}: wall thickness 0: a shell without a wall carries "
                             "no bending")
        density, material = density_of(node)
        found = materials.modulus(material, node.where)
        if node.tag == "nosecone":
            if flag_of(node, "isflipped"):
                raise InputError(f"{node.where}: a flipped nose cone (a tail cone) cannot be "
                                 "mapped; use a conical transition")
            kind, shape = "nose", _nose_shape(node, node.length, aft)
        else:
            linear, shape_name = _is_linear_transition(node, fore, aft)
            if not linear:
                raise InputError(f"{node.where}: transition shape {shape_name} cannot be "
                                 "mapped: the vehicle file's sections are conical frustums")
            kind, shape = "section", "cone"
        shells.append((node, Shell(node.name, kind, node.x, node.length, fore, aft, wall,
                                   density, material, found.elastic_modulus_Pa, found.source,
                                   shape)))
        used.setdefault(found.name, (found, []))[1].append(node.where)
    for found, where in used.values():
        notes.append(f"assumed: E = {found.elastic_modulus_Pa:.4g} Pa for {found.name} "
                     f"({', '.join(where)}): {found.source}")
    return shells


# --- fins --------------------------------------------------------------------------------------


def fin_spec(node: Node) -> FinSpec:
    count = int(float_of(node, "fincount", float_of(node, "instancecount", 1.0)))
    if not limits.FIN_COUNT.contains(count):
        raise InputError(f"{node.where}: {count} fins; the vehicle file takes 1 to "
                         f"{int(limits.FIN_COUNT.high)}")
    cant = float_of(node, "cant", 0.0, minimum=-math.inf)
    if abs(cant) > 1e-9:
        raise InputError(f"{node.where}: canted fins ({cant:g}°) cannot be mapped: the fin set "
                         "of the vehicle file is uncanted (a cant rolls the vehicle, outside "
                         "the pitch-plane model)")
    roll_tag = "angleoffset" if node.elem.find("angleoffset") is not None else "rotation"
    roll = number_of(node, roll_tag, 0.0)
    assert isinstance(roll, float)
    roll = math.fmod(roll, 360.0)
    thickness = float_of(node, "thickness")
    if node.tag == "trapezoidfinset":
        return FinSpec(node.name, count, float_of(node, "rootchord"), float_of(node, "tipchord"),
                       float_of(node, "height"), float_of(node, "sweeplength", 0.0,
                                                      minimum=-math.inf),
                       node.x, thickness, roll)
    points = fin_points(node)
    tol = POSITION_TOLERANCE_M
    (x0, y0), (xe, ye) = points[0], points[-1]
    inner = points[1:-1]
    why = ""
    if abs(y0) > tol or abs(ye) > tol or xe <= x0:
        why = "its first and last points are not the root's leading and trailing edges"
    elif len(inner) not in (1, 2) or any(abs(p[1] - inner[0][1]) > tol for p in inner):
        why = (f"its {len(points)} points do not make a trapezoid (root, a tip parallel to it, "
               "straight edges)")
    elif inner[0][1] <= 0.0 or (len(inner) == 2 and inner[1][0] < inner[0][0]):
        why = "its tip is not outboard of its root, leading edge first"
    if why:
        raise InputError(f"{node.where}: a free-form fin set cannot be mapped: {why}")
    height = inner[0][1]
    tip = 0.0 if len(inner) == 1 else inner[1][0] - inner[0][0]
    return FinSpec(node.name, count, xe - x0, tip, height, inner[0][0] - x0, node.x + x0,
                   thickness, roll)


def fin_tab(node: Node, spec: FinSpec) -> tuple[float, float, float] | None:
    """(fore end m, length m, height m) of the fin tab, None without one."""
    height = float_of(node, "tabheight", 0.0)
    length = float_of(node, "tablength", 0.0)
    if height <= 0.0 or length <= 0.0:
        return None
    offset, relative = 0.0, "center"
    for elem in node.elem.findall("tabposition"):  # the newer names come last
        relative = (elem.get("relativeto") or relative).lower()
        try:
            offset = float((elem.text or "0").strip())
        except ValueError:
            raise InputError(f"{node.where}: <tabposition> must be a number") from None
    if relative in ("front", "top"):
        start = spec.root_leading_edge_x + offset
    elif relative in ("end", "bottom"):
        start = spec.root_leading_edge_x + spec.root_chord - length + offset
    else:
        start = spec.root_leading_edge_x + (spec.root_chord - length) / 2.0 + offset
    return start, length, height
